#!/usr/bin/env python3
"""`make mutants`: mutation testing of the firmware (firmware/lib, C++) and
the host tools' package (host_tools/perseus, Python). Runs on the developer's
machine, not on the Due; not part of `make test` (too slow).

    scripts/mutants.py [--lib DIR ...] [--base COMMIT] [--seed S] [-n N]
                       [--timeout-factor F] [--out build/mutants] [--list]
    scripts/mutants.py --rejudge OLD/report.json [--out DIR] [--list]

Mutants are made by maintained tools: PyPI's universalmutator (`mutate`,
regular-expression rules for C and C++) for firmware/lib/**/*.cpp and
cosmic-ray (`cosmic-ray init` / `apply`, AST operators) for
host_tools/perseus/**/*.py. Which mutants: every one of the files under
--lib (default both libraries), or with --base only those on lines changed
since that commit; then a seeded sample of N per library (-n, 0 = all;
random.Random(SEED) orders them, and the first N that compile to new code
are judged, so the same seed, tree and tool versions give the same mutants).

Each mutant is applied to a copy of the tree (OUT/src: firmware/,
host_tools/ and tests_native/ copied, the rest linked), never to the work tree:

  C++     the copy has its own build directory (OUT/native, RelWithDebInfo
          as make native); a mutant recompiles its one object, and the
          GoogleTest programs that include the file's header (or its
          library's test_<lib>) are relinked and run. A mutant that does not
          compile is `invalid`; one whose object code (debug info stripped)
          is the original's is `equivalent` (the compiler proves it).
  Python  the host_tools/tests files that import the module, or that run a
          host tool (host_tools/NAME.py) importing it, run under pytest (-x),
          no bytecode written.

A mutant is `killed` when a test fails, `timeout` when the tests take longer
than F x their unmutated time + 10 s (a hang counts as detected), `survived`
otherwise, unless tests_native/mutants_equivalent.txt names it: `path[:line] |
mutated line, stripped | why it changes no behaviour`, kept by hand. The
score is (killed + timeout) / (killed + timeout + survived) per library.
The report (OUT/report.md, OUT/report.json) lists every survivor with its diff.

--rejudge judges again only the survivors of an earlier report.json, each
mutated line found again in today's tree (at its line, or the nearest line
of the same text when the file moved; a line no longer there counts as
survived): the score of that earlier sample with today's tests and kept
list, (killed + timeout before + killed + timeout now) / (judged before -
equivalent now), written to OUT/rejudge.md and OUT/rejudge.json.
"""
import argparse
import difflib
import hashlib
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIBS = ("firmware/lib", "host_tools/perseus")
EQUIV_FILE = os.path.join(TOP, "tests_native", "mutants_equivalent.txt")
VENV_BIN = os.path.dirname(os.path.abspath(sys.executable))


def log(msg):
    print("mutants: " + msg, flush=True)


def fail(msg):
    print("mutants: error: " + msg, file=sys.stderr, flush=True)
    sys.exit(2)


def run(cmd, timeout=None, cwd=None, env=None):
    """(returncode or 'timeout', output); the whole process group is ended on a time-out."""
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    try:
        out, _ = p.communicate(timeout=timeout)
        return p.returncode, out
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        return "timeout", out


def tool(name):
    p = os.path.join(VENV_BIN, name)
    if os.path.exists(p):
        return p
    found = shutil.which(name)
    if not found:
        fail("%s is not installed (requirements.txt names its package; make deps installs it)" % name)
    return found


# --- which files, which lines -----------------------------------------------------------

def lib_of(path):
    for lib in LIBS:
        if path.startswith(lib + "/"):
            return lib
    return None


def source_files(libs):
    out = []
    for d in libs:
        full = os.path.join(TOP, d)
        if not os.path.isdir(full):
            fail("--lib %s: no such folder (expected one of %s or a folder under them)" % (d, ", ".join(LIBS)))
        if lib_of(d.rstrip("/") + "/x") is None:
            fail("--lib %s is neither under firmware/lib nor host_tools/perseus" % d)
        for root, dirs, files in os.walk(full):
            dirs[:] = sorted(x for x in dirs if x != "__pycache__")
            for f in sorted(files):
                rel = os.path.relpath(os.path.join(root, f), TOP)
                if (rel.startswith("firmware/lib/") and f.endswith(".cpp")) or \
                        (rel.startswith("host_tools/perseus/") and f.endswith(".py") and f != "__init__.py"):
                    out.append(rel)
    return sorted(set(out))


def changed_lines(base, files):
    """{path: set of line numbers} changed (added or modified) since commit base."""
    r = subprocess.run(["git", "-C", TOP, "rev-parse", "--verify", base + "^{commit}"], capture_output=True,
                       text=True)
    if r.returncode != 0:
        fail("--base %s is not a commit: %s" % (base, r.stderr.strip()))
    r = subprocess.run(["git", "-C", TOP, "diff", "-U0", base, "--"] + files, capture_output=True, text=True)
    out, cur = {}, None
    for line in r.stdout.splitlines():
        if line.startswith("+++ "):
            cur = line[6:] if line.startswith("+++ b/") else None
        elif line.startswith("@@") and cur:
            m = re.match(r"@@ -\S+ \+(\d+)(?:,(\d+))? @@", line)
            start, n = int(m.group(1)), int(m.group(2) or 1)
            out.setdefault(cur, set()).update(range(start, start + n))
    return out


# --- the copy of the tree ------------------------------------------------------------------

def sync_tree(a, b):
    """Makes folder b hold what a holds. A file whose content differs is copied
    with a new time stamp (so that the copy's build recompiles it: an object
    built from a mutant is older than its restored source); the same content
    is left alone, extra files are removed."""
    keep = set()
    for root, dirs, files in os.walk(a):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        rel = os.path.relpath(root, a)
        os.makedirs(os.path.join(b, rel), exist_ok=True)
        for f in files:
            if f.endswith(".pyc"):
                continue
            x, y = os.path.join(root, f), os.path.normpath(os.path.join(b, rel, f))
            keep.add(y)
            if not os.path.exists(y) or open(x, "rb").read() != open(y, "rb").read():
                shutil.copyfile(x, y)
    for root, dirs, files in os.walk(b):
        for f in files:
            y = os.path.normpath(os.path.join(root, f))
            if y not in keep and "__pycache__" not in y:
                os.remove(y)


def prepare_copy(out):
    """OUT/src: firmware/ and host_tools/ copied (mutants go there), tests_native/ too (a test
    edited while mutants run must not reach their builds half-written), the rest linked."""
    src = os.path.join(out, "src")
    os.makedirs(src, exist_ok=True)
    for name in ("firmware", "host_tools", "tests_native"):
        link = os.path.join(src, name)
        if os.path.islink(link):      # an OUT/ made when tests_native/ was linked
            os.remove(link)
        sync_tree(os.path.join(TOP, name), link)
    for name in ("CMakeLists.txt", "Makefile", "README.md", "platformio.ini", "tests_hil_sim",
                 "scripts", "pytest.ini", "requirements.txt", "docs", "tools", "pyproject.toml", ".gitignore",
                 ".ci"):
        link = os.path.join(src, name)
        if not os.path.lexists(link) and os.path.exists(os.path.join(TOP, name)):
            os.symlink(os.path.join(TOP, name), link)
    # the Python tests reach the native build through ROOT/build
    # (checked every run: an OUT/ made before build/native existed has none)
    link = os.path.join(src, "build")
    os.makedirs(os.path.join(out, "build-link"), exist_ok=True)
    native = os.path.join(TOP, "build", "native")
    if os.path.isdir(native) and not os.path.lexists(os.path.join(out, "build-link", "native")):
        os.symlink(native, os.path.join(out, "build-link", "native"))
    if not os.path.lexists(link):
        os.symlink(os.path.join(out, "build-link"), link)
    git_view(out, src)
    return src


def git_view(out, src):
    """Tests that ask git what is tracked (git ls-files, describe) see this tree's
    repository from the copy: a .git file naming its git directory, and a private
    copy of the index (OUT/git-index, GIT_INDEX_FILE in the tests' environment), so
    that nothing of the work tree's git state is written. None outside a checkout."""
    code, gitdir = run(["git", "-C", TOP, "rev-parse", "--absolute-git-dir"], timeout=60)
    code2, index = run(["git", "-C", TOP, "rev-parse", "--git-path", "index"], timeout=60)
    if code != 0 or code2 != 0:
        return None
    index = os.path.join(TOP, index.strip())
    with open(os.path.join(src, ".git"), "w") as f:
        f.write("gitdir: %s\n" % gitdir.strip())
    mine = os.path.join(out, "git-index")
    if os.path.exists(index):
        shutil.copyfile(index, mine)
    return mine


# --- making mutants -------------------------------------------------------------------------

class Mutant(object):
    __slots__ = ("path", "key", "line", "before", "after", "text", "op", "occurrence", "status", "detail",
                 "seconds", "equiv_reason")

    def __init__(self, path, key, line, before, after, text=None, op=None, occurrence=None):
        self.path, self.key, self.line, self.before, self.after = path, key, line, before, after
        self.text, self.op, self.occurrence = text, op, occurrence
        self.status, self.detail, self.seconds, self.equiv_reason = None, "", 0.0, None

    def diff(self):
        return "--- %s\n+++ %s (mutant)\n@@ line %d @@\n-%s\n+%s" % (self.path, self.path, self.line,
                                                                   self.before.rstrip("\n"), self.after.rstrip("\n"))


def sha1(path):
    with open(path, "rb") as f:
        return hashlib.sha1(f.read()).hexdigest()


def cpp_mutants(path, gen_dir):
    """universalmutator's mutants of one C++ file, kept as (line, new text) in
    mutants.json beside the file's content hash (its mutant files removed)."""
    full = os.path.join(TOP, path)
    d = os.path.join(gen_dir, path.replace("/", "_") + "." + sha1(full)[:12])
    table = os.path.join(d, "mutants.json")
    with open(full) as f:
        orig = f.readlines()
    if not os.path.exists(table):
        if os.path.isdir(d):
            shutil.rmtree(d)
        os.makedirs(d)
        tmp = os.path.join(d, os.path.basename(path))
        shutil.copy(full, tmp)
        code, out = run([tool("mutate"), tmp, "--noCheck", "--mutantDir", d], timeout=1200, cwd=d)
        if code != 0:
            fail("universalmutator on %s failed: %s" % (path, out[-600:]))
        os.remove(tmp)
        stem = os.path.splitext(os.path.basename(path))[0]
        rx = re.compile(re.escape(stem) + r"\.mutant\.(\d+)\.cpp$")
        rows = []
        for name in os.listdir(d):
            m = rx.match(name)
            if not m:
                continue
            with open(os.path.join(d, name)) as f:
                new = f.readlines()
            os.remove(os.path.join(d, name))
            sm = difflib.SequenceMatcher(None, orig, new, autojunk=False)
            ops = [o for o in sm.get_opcodes() if o[0] != "equal"]
            if not ops:
                continue
            _, i1, i2, j1, j2 = ops[0]
            rows.append([int(m.group(1)), i1, i2, "".join(new[j1:j2])])
        rows.sort()
        with open(table + ".tmp", "w") as f:
            json.dump(rows, f)
        os.replace(table + ".tmp", table)
    with open(table) as f:
        rows = json.load(f)
    out = []
    for k, i1, i2, repl in rows:
        before = "".join(orig[i1:i2]) or "\n"
        out.append(Mutant(path, "%s#u%d" % (path, k), i1 + 1, before, repl or "(line removed)\n",
                          text="".join(orig[:i1]) + repl + "".join(orig[i2:])))
    return out


def first_change(orig, new):
    """(line number, old line, new line) of the one line a mutant changes."""
    sm = difflib.SequenceMatcher(None, orig, new, autojunk=False)
    for tag, i1, i2, j1, j2 in sm.get_opcodes():
        if tag != "equal":
            before = "".join(orig[i1:i2]) or "\n"
            after = "".join(new[j1:j2]) or "(line removed)\n"
            return i1 + 1, before, after
    return None, None, None


def py_mutants(path, gen_dir):
    """cosmic-ray's mutants of one module: (operator, occurrence) and the line they change."""
    full = os.path.join(TOP, path)
    d = os.path.join(gen_dir, path.replace("/", "_") + "." + sha1(full)[:12])
    db = os.path.join(d, "session.sqlite")
    if not os.path.exists(os.path.join(d, ".done")):
        if os.path.isdir(d):
            shutil.rmtree(d)
        os.makedirs(d)
        cfg = os.path.join(d, "cosmic-ray.toml")
        with open(cfg, "w") as f:
            f.write('[cosmic-ray]\nmodule-path = "%s"\ntimeout = 60.0\nexcluded-modules = []\n'
                    'test-command = "true"\n[cosmic-ray.distributor]\nname = "local"\n' % full)
        code, out = run([tool("cosmic-ray"), "init", cfg, db], timeout=600, cwd=d)
        if code != 0:
            fail("cosmic-ray init on %s failed: %s" % (path, out[-600:]))
        open(os.path.join(d, ".done"), "w").close()
    code, out = run([tool("cosmic-ray"), "dump", db], timeout=600, cwd=d)
    if code != 0:
        fail("cosmic-ray dump on %s failed: %s" % (path, out[-600:]))
    with open(full) as f:
        orig = f.readlines()
    items = []
    for line in out.splitlines():
        if not line.startswith("["):
            continue
        job = json.loads(line)[0]
        for m in job["mutations"]:
            items.append((m["operator_name"], int(m["occurrence"]), int(m["start_pos"][0])))
    items.sort()
    res = []
    for op, occ, ln in items:
        before = orig[ln - 1] if 0 < ln <= len(orig) else "\n"
        res.append(Mutant(path, "%s#%s#%d" % (path, op, occ), ln, before, "(cosmic-ray %s #%d)\n" % (op, occ),
                          op=op, occurrence=occ))
    return res


# --- the kept list of equivalent mutants --------------------------------------------------------

def read_equivalents():
    """{(path, mutated line stripped): reason} from tests_native/mutants_equivalent.txt."""
    out = {}
    if not os.path.exists(EQUIV_FILE):
        return out
    with open(EQUIV_FILE) as f:
        for n, line in enumerate(f, 1):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            # the mutated line may hold ' | ' itself (Python's or): the path ends at the first, the reason
            # starts after the last
            path, _, rest = line.rstrip("\n").partition(" | ")
            mutated, _, reason = rest.rpartition(" | ")
            if not path.strip() or not mutated.strip() or not reason.strip():
                fail("%s line %d: expected 'path | mutated line | reason', got %r" % (EQUIV_FILE, n, line.strip()))
            out[(path.strip(), mutated.strip())] = reason.strip()
    return out


def equivalent_reason(equiv, m):
    """The kept list's reason for mutant m: an entry 'path:line' (that line only) or 'path' (any line)."""
    after = m.after.strip()
    return equiv.get(("%s:%d" % (m.path, m.line), after)) or equiv.get((m.path, after))


# --- running: C++ -----------------------------------------------------------------------------

class CppRunner(object):
    def __init__(self, out, src, factor, jobs):
        self.out, self.src, self.factor, self.jobs = out, src, factor, jobs
        self.build = os.path.join(out, "native")
        self.base_time = {}
        self.orig_obj = {}

    def setup(self, files):
        if not os.path.exists(os.path.join(self.build, "build.ninja")):
            code, out = run(["cmake", "-S", self.src, "-B", self.build, "-G", "Ninja",
                             "-DCMAKE_BUILD_TYPE=RelWithDebInfo"], timeout=600)
            if code != 0:
                fail("cmake for the mutant build: %s" % out[-1500:])
        self.targets = {f: self.tests_for(f) for f in files}
        want = sorted(set(t for ts in self.targets.values() for t in ts))
        log("C++: building the mutant build's copy (%s): %s" % (self.build, " ".join(want)))
        code, out = run(["ninja", "-C", self.build, "-j", str(self.jobs)] + want, timeout=3600)
        if code != 0:
            fail("the unmutated copy does not build: %s" % out[-2000:])
        for t in want:   # the unmutated tests must pass, and how long they take sets the time-out
            t0 = time.monotonic()
            code, out = run([os.path.join(self.build, t), "--gtest_brief=1"], timeout=900, cwd=self.src)
            if code != 0:
                fail("%s fails before any mutant: %s" % (t, out[-1500:]))
            self.base_time[t] = time.monotonic() - t0
        for f in files:
            obj = self.obj(f)
            self.orig_obj[f] = self.stripped(obj)

    def tests_for(self, path):
        """The GoogleTest programs that include the file's header; else its library's test_<lib>."""
        header = os.path.splitext(os.path.basename(path))[0] + ".h"
        rx = re.compile(r'#\s*include\s*"%s"' % re.escape(header))
        out = []
        tdir = os.path.join(TOP, "tests_native")
        for d in sorted(os.listdir(tdir)):
            full = os.path.join(tdir, d)
            if not (d.startswith("test_") and os.path.isdir(full)):
                continue
            for root, _, names in os.walk(full):
                if any(n.endswith((".cpp", ".h")) and rx.search(open(os.path.join(root, n), errors="replace").read())
                       for n in names):
                    out.append(d)
                    break
        if not out:
            lib = path.split("/")[2]
            if os.path.isdir(os.path.join(tdir, "test_" + lib)):
                out = ["test_" + lib]
        return out

    def obj(self, path):
        return os.path.join(self.build, "CMakeFiles", "perseus_fw.dir", path + ".o")

    def stripped(self, obj):
        tmp = obj + ".stripped"
        code, out = run(["objcopy", "--strip-debug", obj, tmp], timeout=120)
        if code != 0:
            fail("objcopy --strip-debug %s: %s" % (obj, out))
        with open(tmp, "rb") as f:
            data = f.read()
        os.remove(tmp)
        return data

    def restore(self, path):
        shutil.copy2(os.path.join(TOP, path), os.path.join(self.src, path))
        os.utime(os.path.join(self.src, path))   # newer than the mutant's object: ninja rebuilds it

    def run_one(self, m):
        dst = os.path.join(self.src, m.path)
        with open(dst, "w") as f:
            f.write(m.text)
        obj = self.obj(m.path)
        rel_obj = os.path.relpath(obj, self.build)
        code, out = run(["ninja", "-C", self.build, rel_obj], timeout=600)
        if code != 0:
            return "invalid", "does not compile" if code != "timeout" else "compile timed out"
        if self.stripped(obj) == self.orig_obj[m.path]:
            return "equivalent", "same object code as the original (the compiler proves it)"
        targets = self.targets[m.path]
        if not targets:
            return "survived", "no test program covers it"
        code, out = run(["ninja", "-C", self.build, "-j", str(self.jobs)] + targets, timeout=900)
        if code != 0:
            return "invalid", "does not link: " + out.strip().splitlines()[-1][:200]
        for t in targets:
            limit = self.factor * self.base_time[t] + 10
            code, out = run([os.path.join(self.build, t), "--gtest_brief=1", "--gtest_fail_fast"], timeout=limit,
                            cwd=self.src)
            if code == "timeout":
                return "timeout", "%s over %.0f s" % (t, limit)
            if code != 0:
                failed = re.findall(r"\[  FAILED  \] (\S+)", out)
                return "killed", "%s: %s" % (t, failed[0] if failed else "exit %s" % code)
        return "survived", "tests passed: " + " ".join(targets)


# --- running: Python -----------------------------------------------------------------------------

class PyRunner(object):
    def __init__(self, out, src, factor):
        self.out, self.src, self.factor = out, src, factor
        self.base_time = {}
        self.env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", GIT_INDEX_FILE=os.path.join(out, "git-index"))

    def tests_for(self, path):
        """host_tools/tests files that import the module (perseus.X or from perseus(.pkg) import X),
        and those that run a host tool (host_tools/NAME.py) importing it: the files naming NAME."""
        mod = os.path.splitext(path[len("host_tools/"):])[0].replace("/", ".")   # perseus.x or perseus.pkg.x
        parent, name = mod.rsplit(".", 1)
        rx = re.compile(r"(\b%s\b)|(from\s+%s\s+import\s+[^\n]*\b%s\b)" % (re.escape(mod), re.escape(parent),
                                                                         re.escape(name)))
        tools = [n[:-3] for n in os.listdir(os.path.join(TOP, "host_tools"))
                 if n.endswith(".py") and rx.search(open(os.path.join(TOP, "host_tools", n)).read())]
        by_tool = re.compile(r"\b(%s)\b" % "|".join(re.escape(t) for t in tools)) if tools else None
        tdir = os.path.join(TOP, "host_tools", "tests")
        out = []
        for n in sorted(os.listdir(tdir)):
            if not (n.startswith("test_") and n.endswith(".py")):
                continue
            text = open(os.path.join(tdir, n)).read()
            if rx.search(text) or (by_tool and by_tool.search(text)):
                out.append("host_tools/tests/" + n)
        return out

    def pytest(self, tests, timeout):
        # -rfE: the summary names the failing test (pytest.ini's -rs alone would not)
        return run([sys.executable, "-m", "pytest", "-x", "-q", "-rfE", "-p", "no:cacheprovider"] + tests,
                   timeout=timeout, cwd=self.src, env=self.env)

    def setup(self, files):
        self.targets = {f: self.tests_for(f) for f in files}
        for f in files:
            tests = self.targets[f]
            if not tests:
                continue
            key = tuple(tests)
            if key in self.base_time:
                continue
            t0 = time.monotonic()
            code, out = self.pytest(tests, 1800)
            if code != 0:
                fail("%s fail before any mutant: %s" % (" ".join(tests), out[-1500:]))
            self.base_time[key] = time.monotonic() - t0

    def restore(self, path):
        shutil.copy2(os.path.join(TOP, path), os.path.join(self.src, path))

    def run_one(self, m):
        dst = os.path.join(self.src, m.path)
        if m.text is not None:           # a mutant given as its text (--rejudge)
            with open(dst, "w") as f:
                f.write(m.text)
        else:
            code, out = run([tool("cosmic-ray"), "apply", dst, m.op, str(m.occurrence)], timeout=120, cwd=self.src)
            if code != 0:
                return "invalid", "cosmic-ray apply failed: " + out.strip()[-200:]
            with open(dst) as f:
                new = f.readlines()
            with open(os.path.join(TOP, m.path)) as f:
                orig = f.readlines()
            line, before, after = first_change(orig, new)
            if line is not None:
                m.line, m.before, m.after = line, before, after
            else:
                return "equivalent", "the operator changed no source text"
        tests = self.targets[m.path]
        if not tests:
            return "survived", "no test imports it"
        limit = self.factor * self.base_time[tuple(tests)] + 10
        code, out = self.pytest(tests, limit)
        if code == "timeout":
            return "timeout", "over %.0f s" % limit
        if code != 0:
            failed = re.findall(r"^FAILED (\S+)", out, re.M) or re.findall(r"^ERROR (\S+)", out, re.M)
            return "killed", failed[0] if failed else "pytest exit %s" % code
        return "survived", "tests passed: " + " ".join(os.path.basename(t) for t in tests)


# --- the run ---------------------------------------------------------------------------------

def score(ms):
    k = sum(1 for m in ms if m.status == "killed")
    t = sum(1 for m in ms if m.status == "timeout")
    s = sum(1 for m in ms if m.status == "survived")
    e = sum(1 for m in ms if m.status == "equivalent")
    i = sum(1 for m in ms if m.status == "invalid")
    judged = k + t + s
    return {"mutants": len(ms), "killed": k, "timeout": t, "survived": s, "equivalent": e, "invalid": i,
            "score": (k + t) / float(judged) if judged else None}


def report(out, args, by_lib, started, command):
    lines = ["# Mutation testing report", "",
             "`%s` (seed %d, %s per library), %s, %.0f s." % (
                 command, args.seed, "all mutants" if args.n == 0 else "the first %d judged of a seeded order" % args.n,
                 time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), time.monotonic() - started), "",
             "| library | mutants | killed | timeout | survived | equivalent | invalid | score |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    data = {"command": command, "seed": args.seed, "n": args.n, "base": args.base, "libraries": {}}
    for lib, ms in by_lib.items():
        sc = score(ms)
        lines.append("| %s | %d | %d | %d | %d | %d | %d | %s |" % (
            lib, sc["mutants"], sc["killed"], sc["timeout"], sc["survived"], sc["equivalent"], sc["invalid"],
            "-" if sc["score"] is None else "%.1f %%" % (100 * sc["score"])))
        data["libraries"][lib] = dict(sc, mutants_list=[{
            "key": m.key, "path": m.path, "line": m.line, "status": m.status, "detail": m.detail,
            "before": m.before, "after": m.after, "seconds": round(m.seconds, 2)} for m in ms])
    lines += ["", "score: (killed + timeout) / (killed + timeout + survived); equivalent: the compiler "
              "made the same object code, or tests_native/mutants_equivalent.txt names it; invalid: does "
              "not compile", ""]
    for lib, ms in by_lib.items():
        surv = [m for m in ms if m.status == "survived"]
        if surv:
            lines += ["## Survivors in %s" % lib, ""]
            for m in surv:
                lines += ["`%s` (%s)" % (m.key, m.detail), "", "```diff", m.diff(), "```", ""]
        eq = [m for m in ms if m.status == "equivalent"]
        if eq:
            lines += ["## Equivalent in %s" % lib, ""]
            lines += ["- `%s:%d` %s: `%s`" % (m.path, m.line, m.detail, m.after.strip()[:100]) for m in eq]
            lines.append("")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(out, "report.json"), "w") as f:
        json.dump(data, f, indent=1)


# --- judging an earlier report's survivors again ---------------------------------------------

def relocate(orig, line, before):
    """Index in orig (lines) where the text `before` starts: at line (1-based) if it is there,
    else the nearest place it is; None if it is no longer in the file."""
    k = max(1, before.count("\n"))
    at = [i for i in range(len(orig) - k + 1) if "".join(orig[i:i + k]) == before]
    return min(at, key=lambda i: abs(i + 1 - line)) if at else None


def rejudge_mutants(report_path):
    """{lib: (the earlier figures, [Mutant of each survivor, .text = today's file mutated; None if gone])}."""
    try:
        with open(report_path) as f:
            data = json.load(f)
        libs = data["libraries"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail("--rejudge %s: not a report.json of scripts/mutants.py (%s)" % (report_path, e))
    out = {}
    for lib, d in sorted(libs.items()):
        ms = []
        for r in d["mutants_list"]:
            if r["status"] != "survived":
                continue
            m = Mutant(r["path"], r["key"], r["line"], r["before"], r["after"])
            full = os.path.join(TOP, r["path"])
            orig = open(full).readlines() if os.path.exists(full) else []
            k = max(1, r["before"].count("\n"))
            if r["before"] != "\n":
                i = relocate(orig, r["line"], r["before"])
            else:
                # a line inserted (or put where a line was blank: the same behaviour) has no
                # text to find again: inserted again before the same line
                i = r["line"] - 1 if 0 < r["line"] <= len(orig) + 1 else None
                k = 0
            if i is not None:
                after = "" if r["after"] == "(line removed)\n" else r["after"]
                m.line, m.text = i + 1, "".join(orig[:i]) + after + "".join(orig[i + k:])
            ms.append(m)
        out[lib] = (d, ms)
    return data, out


def rejudge_score(before, ms):
    """The earlier sample's score with today's verdicts of its survivors."""
    killed = sum(1 for m in ms if m.status in ("killed", "timeout"))
    dropped = sum(1 for m in ms if m.status in ("equivalent", "invalid"))
    detected = before["killed"] + before["timeout"] + killed
    judged = before["killed"] + before["timeout"] + before["survived"] - dropped
    return {"detected_before": before["killed"] + before["timeout"], "judged_before":
            before["killed"] + before["timeout"] + before["survived"], "killed_now": killed,
            "equivalent_now": dropped, "survived_now": sum(1 for m in ms if m.status == "survived"),
            "gone": sum(1 for m in ms if m.text is None), "detected": detected, "judged": judged,
            "score": detected / float(judged) if judged else None}


def rejudge_report(out, report_path, old, by_lib, started, command):
    lines = ["# Mutation testing: survivors judged again", "",
             "`%s`, %s, %.0f s: the survivors of `%s` (`%s`) with today's tests and kept list." % (
                 command, time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), time.monotonic() - started,
                 report_path, old.get("command", "?")), "",
             "| library | judged before | killed + timeout before | survivors | killed now | equivalent now "
             "| still survived | score before | score now |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    data = {"command": command, "rejudged": report_path, "earlier_command": old.get("command"), "libraries": {}}
    for lib, (before, ms) in by_lib.items():
        sc = rejudge_score(before, ms)
        lines.append("| %s | %d | %d | %d | %d | %d | %d | %s | %s |" % (
            lib, sc["judged_before"], sc["detected_before"], len(ms), sc["killed_now"], sc["equivalent_now"],
            sc["survived_now"], "-" if before.get("score") is None else "%.1f %%" % (100 * before["score"]),
            "-" if sc["score"] is None else "%.1f %%" % (100 * sc["score"])))
        data["libraries"][lib] = dict(sc, mutants_list=[{
            "key": m.key, "path": m.path, "line": m.line, "status": m.status, "detail": m.detail,
            "before": m.before, "after": m.after, "seconds": round(m.seconds, 2)} for m in ms])
    lines += ["", "score now: (killed + timeout before + killed + timeout now) / (judged before - equivalent "
              "now); equivalent now: named by tests_native/mutants_equivalent.txt (or no longer compiles); a "
              "mutated line no longer in the tree counts as survived", ""]
    for lib, (before, ms) in by_lib.items():
        lines += ["## %s" % lib, ""]
        for m in ms:
            lines.append("- `%s:%d` %s: %s" % (m.path, m.line, m.status, m.detail))
        lines.append("")
        surv = [m for m in ms if m.status == "survived"]
        if surv:
            lines += ["### Still surviving", ""]
            for m in surv:
                lines += ["`%s` (%s)" % (m.key, m.detail), "", "```diff", m.diff(), "```", ""]
    with open(os.path.join(out, "rejudge.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(out, "rejudge.json"), "w") as f:
        json.dump(data, f, indent=1)


def rejudge(args, command):
    started = time.monotonic()
    old, by_lib = rejudge_mutants(args.rejudge)
    if args.list:
        for lib, (_, ms) in by_lib.items():
            for m in ms:
                print("%s:%d %s -> %s%s" % (m.path, m.line, m.before.strip()[:80], m.after.strip()[:80],
                                            "" if m.text is not None else " (gone)"))
        return 0
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    equiv = read_equivalents()
    src = prepare_copy(out)
    runners = {}
    every = [m for _, ms in by_lib.values() for m in ms if m.text is not None]
    for kind, ext in (("cpp", ".cpp"), ("py", ".py")):
        files = sorted(set(m.path for m in every if m.path.endswith(ext)))
        if files:
            runners[kind] = (CppRunner(out, src, args.timeout_factor, args.jobs) if kind == "cpp"
                             else PyRunner(out, src, args.timeout_factor))
            runners[kind].setup(files)
    for lib, (_, ms) in by_lib.items():
        for n, m in enumerate(ms, 1):
            t0 = time.monotonic()
            if m.text is None:
                m.status, m.detail = "survived", "the mutated line is no longer in the tree"
            else:
                r = runners["cpp" if m.path.endswith(".cpp") else "py"]
                try:
                    m.status, m.detail = r.run_one(m)
                finally:
                    r.restore(m.path)
                reason = equivalent_reason(equiv, m)
                if m.status == "survived" and reason:
                    m.status, m.detail = "equivalent", "kept list: " + reason
            m.seconds = time.monotonic() - t0
            log("[%d/%d %s] %s %s:%d %s (%.0f s)" % (n, len(ms), lib, m.status, m.path, m.line, m.detail[:90],
                                                    m.seconds))
    rejudge_report(out, args.rejudge, old, by_lib, started, command)
    for lib, (before, ms) in by_lib.items():
        sc = rejudge_score(before, ms)
        log("%s: %d survivors judged again: %d killed, %d equivalent, %d still survive; score %s (was %s)" % (
            lib, len(ms), sc["killed_now"], sc["equivalent_now"], sc["survived_now"],
            "-" if sc["score"] is None else "%.1f %%" % (100 * sc["score"]),
            "-" if before.get("score") is None else "%.1f %%" % (100 * before["score"])))
    log("report: %s" % os.path.join(out, "rejudge.md"))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mutants.py", description="mutation testing of firmware/lib and host_tools/perseus")
    ap.add_argument("--lib", action="append", help="a folder under firmware/lib or host_tools/perseus (repeatable; "
                                                   "default: both libraries)")
    ap.add_argument("--base", help="only mutants on lines changed since this commit")
    ap.add_argument("--seed", type=int, default=1, help="the sample's seed (default 1)")
    ap.add_argument("-n", type=int, default=150, help="mutants judged per library (0: all; default 150); those "
                                                        "that do not compile or compile to the same code are not counted")
    ap.add_argument("--timeout-factor", type=float, default=5.0, help="a mutant's tests may take this many times "
                                                                      "their unmutated time + 10 s (default 5)")
    ap.add_argument("--jobs", type=int, default=2, help="ninja -j for relinking (default 2)")
    ap.add_argument("--out", default=os.path.join(TOP, "build", "mutants"))
    ap.add_argument("--list", action="store_true", help="print the sampled mutants and stop")
    ap.add_argument("--rejudge", metavar="REPORT_JSON", help="judge again only the survivors of this earlier "
                                                             "report.json (OUT/rejudge.md; --lib, --base, --seed, -n unused)")
    args = ap.parse_args(argv)
    if args.n < 0 or args.timeout_factor <= 0:
        ap.error("-n must be 0 or more and --timeout-factor above 0")
    if args.rejudge:
        return rejudge(args, "scripts/mutants.py " + " ".join(argv if argv is not None else sys.argv[1:]))
    libs = [l.rstrip("/") for l in (args.lib or LIBS)]
    files = source_files(libs)
    lines = changed_lines(args.base, files) if args.base else None
    if lines is not None:
        files = [f for f in files if f in lines]
    out = os.path.abspath(args.out)
    gen = os.path.join(out, "generated")
    os.makedirs(gen, exist_ok=True)
    started = time.monotonic()
    command = "scripts/mutants.py " + " ".join(argv if argv is not None else sys.argv[1:])

    by_lib = {}
    for f in files:
        ms = cpp_mutants(f, gen) if f.endswith(".cpp") else py_mutants(f, gen)
        if lines is not None:
            ms = [m for m in ms if m.line in lines[f]]
        by_lib.setdefault(lib_of(f), []).extend(ms)
    # the sample: each library's mutants in a seeded random order, taken until N
    # of them are judged (killed, timeout or survived): the mutants that do not
    # compile or compile to the original's code are reported beside, not counted
    rng = random.Random(args.seed)
    pool = {}
    for lib in sorted(by_lib):
        ms = sorted(by_lib[lib], key=lambda m: m.key)
        rng.shuffle(ms)
        pool[lib] = ms
        log("%s: %d mutants of %d files; %s" % (lib, len(ms), len(set(m.path for m in ms)),
                                              "all of them" if not args.n else "the first %d judged of a seeded order"
                                              % args.n))
    if args.list:
        for lib in sorted(pool):
            for m in pool[lib][:args.n or None]:
                print("%s:%d %s -> %s" % (m.path, m.line, m.before.strip()[:80], m.after.strip()[:80]))
        return 0
    if not any(pool.values()):
        log("no mutants (nothing under %s%s)" % (", ".join(libs), " changed since " + args.base if args.base else ""))
        return 0

    equiv = read_equivalents()
    src = prepare_copy(out)
    runners = {}
    if any(m.path.endswith(".cpp") for ms in pool.values() for m in ms):
        runners["cpp"] = CppRunner(out, src, args.timeout_factor, args.jobs)
        runners["cpp"].setup(sorted(set(m.path for ms in pool.values() for m in ms if m.path.endswith(".cpp"))))
    if any(m.path.endswith(".py") for ms in pool.values() for m in ms):
        runners["py"] = PyRunner(out, src, args.timeout_factor)
        runners["py"].setup(sorted(set(m.path for ms in pool.values() for m in ms if m.path.endswith(".py"))))
    done = 0
    by_lib = {lib: [] for lib in pool}
    for lib in sorted(pool):
        current = None
        judged = 0
        by_lib[lib] = []
        for m in pool[lib]:
            if args.n and judged >= args.n:
                break
            by_lib[lib].append(m)
            r = runners["cpp" if m.path.endswith(".cpp") else "py"]
            if current and current != m.path:
                r.restore(current)
            current = m.path
            t0 = time.monotonic()
            try:
                m.status, m.detail = r.run_one(m)
            finally:
                r.restore(m.path)
            m.seconds = time.monotonic() - t0
            reason = equivalent_reason(equiv, m)
            if m.status == "survived" and reason:
                m.status, m.detail = "equivalent", "kept list: " + reason
            done += 1
            judged += m.status in ("killed", "timeout", "survived")
            log("[%d, %s %d judged] %s %s:%d %s (%.0f s)%s" % (done, lib, judged, m.status, m.path, m.line,
                                                            m.detail[:90], m.seconds,
                                                    "" if m.status != "survived" else "\n    - %s\n    + %s" % (
                                                        m.before.strip()[:120], m.after.strip()[:120])))
        if current:
            runners["cpp" if current.endswith(".cpp") else "py"].restore(current)
        report(out, args, by_lib, started, command)
    for lib in sorted(by_lib):
        sc = score(by_lib[lib])
        log("%s: %d mutants: %d killed, %d timeout, %d survived, %d equivalent, %d invalid; score %s (seed %d)" % (
            lib, sc["mutants"], sc["killed"], sc["timeout"], sc["survived"], sc["equivalent"], sc["invalid"],
            "-" if sc["score"] is None else "%.1f %%" % (100 * sc["score"]), args.seed))
    log("report: %s" % os.path.join(out, "report.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
