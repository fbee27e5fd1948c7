#!/usr/bin/env python3
"""Proves the install lists are complete (part of `make test`).

System side: every file outside the project that the native, Cortex-M3 and
fuzz builds read (headers from the compilers' dependency output, libraries
from the link traces and ldd, the tools themselves) is mapped to its Debian
package with dpkg; each package must be named by scripts/ensure_deps.sh or be
pulled in by one that is (or be part of every Debian system: Essential or
Priority required). A file that no package owns (/usr/local, a hand install)
is an error too, since a fresh machine will not have it.

Python side: every module imported by the tools and tests is the standard
library, the project's own, or comes from a distribution named in
requirements.txt.

Then it proves it can fail, on both sides: dropping the package that owns
the M3 build's <atomic> from the list must be caught, and so must dropping
numpy's distribution from requirements.txt.

    scripts/check_deps.py [--python PY] [--build DIR]
"""
import argparse
import ast
import os
import re
import subprocess
import sys

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(cmd, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def fail(msg):
    print("check-deps: FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


# --- what the builds read --------------------------------------------------

def ninja_deps(build_dir, ninja_file=None):
    """Absolute paths in a ninja build's dependency log (the compilers' -MD output)."""
    cmd = ["ninja", "-C", build_dir]
    if ninja_file:
        cmd += ["-f", ninja_file]
    r = run(cmd + ["-t", "deps"])
    if r.returncode != 0:
        fail("cannot read the dependency log of %s: %s" % (build_dir, r.stderr.strip()))
    paths = set()
    for line in r.stdout.splitlines():
        if line.startswith("    "):
            p = line.strip()
            if p.startswith("/"):
                paths.add(p)
    if not paths:
        fail("%s has no recorded header dependencies (built without -MD?)" % build_dir)
    return paths


def depfiles(obj_dir):
    """Paths named in the make-style .d files of a directory."""
    paths = set()
    found = False
    for name in os.listdir(obj_dir):
        if not name.endswith(".d"):
            continue
        found = True
        with open(os.path.join(obj_dir, name)) as f:
            text = f.read().replace("\\\n", " ")
        for tok in text.split():
            if tok.startswith("/") and not tok.endswith(":"):
                paths.add(tok)
    if not found:
        fail("no .d files in %s (the M3 build must compile with -MD)" % obj_dir)
    return paths


# What link-time optimisation compiles during the link itself (lto-wrapper's
# ltrans objects in the temporary directory): made by the build, read back by
# the linker, owned by no package and needed by none.
LTO_TEMP = re.compile(r"\.ltrans\d*\.ltrans\.o$|\.ltrans_args$|\.lto_wrapper_args$")


def link_trace(path):
    """Files the linker opened (ld --trace output), LTO's own temporaries left out."""
    if not os.path.exists(path):
        fail("no link trace %s (build it first: make test builds it)" % path)
    paths = set()
    with open(path) as f:
        for line in f:
            line = line.strip()
            m = re.match(r"^(?:\S+\s+)?\(?(/[^()\s]+)\)?", line)
            if m:
                paths.add(m.group(1))
            for inner in re.findall(r"\((/[^()]+)\)", line):
                paths.add(inner)
    return {p for p in paths if not LTO_TEMP.search(p)}


def ldd(exe):
    r = run(["ldd", exe])
    out = set()
    for line in r.stdout.splitlines():
        m = re.search(r"(/\S+)\s+\(0x", line)
        if m:
            out.add(m.group(1))
    return out


def elf_files(directory):
    out = []
    for root, _, files in os.walk(directory):
        for name in files:
            p = os.path.join(root, name)
            if os.access(p, os.X_OK) and os.path.isfile(p):
                with open(p, "rb") as f:
                    if f.read(4) == b"\x7fELF":
                        out.append(p)
    return out


def tool(name):
    for d in os.environ.get("PATH", "").split(os.pathsep):
        p = os.path.join(d, name)
        if os.access(p, os.X_OK):
            return os.path.realpath(p)
    fail("tool %s is not on PATH" % name)


def system_files(build):
    native = os.path.join(build, "native")
    m3 = os.path.join(build, "m3")
    fuzz = os.path.join(build, "fuzz")
    groups = {}
    groups["native build"] = ninja_deps(native)
    libs = set()
    for exe in elf_files(native):
        libs |= ldd(exe)
    r = run(["ninja", "-C", native, "-t", "commands"])
    for tok in r.stdout.split():
        if tok.startswith("/") and re.search(r"\.(a|so(\.\d+)*)$", tok):
            libs.add(tok)
    groups["native libraries"] = libs
    groups["M3 image"] = depfiles(os.path.join(m3, "obj")) | link_trace(os.path.join(m3, "link.trace"))
    traces = sorted(os.path.join(fuzz, f) for f in os.listdir(fuzz) if f.endswith(".trace")) \
        if os.path.isdir(fuzz) else []
    if not traces:
        fail("no link traces in %s (scripts/fuzz.sh writes one per target)" % fuzz)
    groups["fuzz build"] = ninja_deps(fuzz).union(*[link_trace(t) for t in traces])
    groups["tools"] = {tool(t) for t in ("cmake", "ninja", "c++", "arm-none-eabi-g++", "arm-none-eabi-nm",
                                          "arm-none-eabi-size", "clang++")}
    keep = {}
    for g, paths in groups.items():
        keep[g] = {p for p in paths
                   if not os.path.realpath(p).startswith(TOP + os.sep) and not p.startswith(TOP + os.sep)}
    return keep


# --- files to packages -----------------------------------------------------

def candidates(p):
    out = [p, os.path.realpath(p)]
    for q in list(out):
        if q.startswith("/usr/"):
            out.append(q[4:])
        else:
            out.append("/usr" + q)
        out.append(os.path.normpath(q))
    seen = []
    for q in out:
        if q not in seen:
            seen.append(q)
    return seen


def owners(paths):
    """{path: set(packages)}; a path no package owns maps to an empty set."""
    want = {}
    for p in paths:
        for c in candidates(p):
            want.setdefault(c, set()).add(p)
    found = {p: set() for p in paths}
    names = sorted(want)
    for i in range(0, len(names), 200):
        r = run(["dpkg-query", "-S"] + names[i:i + 200])
        for line in r.stdout.splitlines():
            if ": " not in line or line.startswith("diversion "):
                continue
            pkgs, path = line.split(": ", 1)
            if path not in want:
                continue
            for orig in want[path]:
                for pkg in pkgs.split(","):
                    found[orig].add(pkg.strip().split(":")[0])
    return found


def closure(packages):
    r = run(["apt-cache", "depends", "--recurse", "--installed", "--no-recommends", "--no-suggests",
             "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances"] + list(packages))
    out = set(packages)
    for line in r.stdout.splitlines():
        if line and not line.startswith(" "):
            out.add(line.strip().strip("<>").split(":")[0])
    return out


def base_packages():
    r = run(["dpkg-query", "-W", "-f=${Package}\t${Essential}\t${Priority}\n"])
    out = set()
    for line in r.stdout.splitlines():
        parts = line.split("\t")
        if len(parts) == 3 and (parts[1] == "yes" or parts[2] == "required"):
            out.add(parts[0])
    return out


def listed_packages():
    r = run([os.path.join(TOP, "scripts", "ensure_deps.sh"), "--list"])
    if r.returncode != 0:
        fail("scripts/ensure_deps.sh --list failed: " + r.stderr.strip())
    return [p for p in r.stdout.split() if p]


def system_problems(groups, owner, listed, base):
    covered = closure(listed) | base
    problems = []
    for g in sorted(groups):
        for p in sorted(groups[g]):
            pk = owner.get(p, set())
            if not pk:
                problems.append("%s reads %s, which no Debian package owns (a fresh machine lacks it)" % (g, p))
            elif not pk & covered:
                problems.append("%s reads %s from package %s, which scripts/ensure_deps.sh does not install"
                                % (g, p, "/".join(sorted(pk))))
    return problems


# --- Python imports ----------------------------------------------------------

def tracked_files():
    r = run(["git", "-C", TOP, "ls-files"])
    if r.returncode == 0 and r.stdout.strip():
        return r.stdout.split("\n")
    out = []
    for root, dirs, files in os.walk(TOP):
        dirs[:] = [d for d in dirs if d not in (".git", ".venv", "build", "sim_out")]
        out += [os.path.relpath(os.path.join(root, f), TOP) for f in files]
    return out


def requirements(path=None):
    """Distribution names requirements.txt lists, normalised (PEP 503)."""
    req = set()
    with open(path or os.path.join(TOP, "requirements.txt")) as fh:
        for line in fh:
            line = line.split("#")[0].strip()
            if line:
                req.add(norm_dist(re.split(r"[<>=!~\[; ]", line)[0]))
    return req


def norm_dist(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def python_problems(python, files=None, req=None, top=TOP):
    """Imports in files (default: the tracked .py files; paths under top) that
    neither the standard library, the project, nor a distribution in req
    (default: requirements.txt) provides."""
    if files is None:
        files = [f for f in tracked_files() if f.endswith(".py")]
    local = set()
    for f in files:
        parts = f.split("/")
        local.add(os.path.splitext(parts[-1])[0])
        local.update(parts[:-1])
    imports = {}
    for f in files:
        with open(os.path.join(top, f), "rb") as fh:
            try:
                tree = ast.parse(fh.read(), f)
            except SyntaxError as e:
                return ["%s does not parse: %s" % (f, e)]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for n in names:
                imports.setdefault(n.split(".")[0], f)
    probe = (
        "import sys, json, importlib.metadata as m\n"
        "d = m.packages_distributions()\n"
        "print(json.dumps({'std': sorted(sys.stdlib_module_names), 'dist': d}))\n")
    r = run([python, "-c", probe])
    if r.returncode != 0:
        return ["cannot ask %s for its distributions: %s" % (python, r.stderr.strip())]
    import json
    info = json.loads(r.stdout)
    std = set(info["std"])
    dists = info["dist"]
    norm = norm_dist
    if req is None:
        req = requirements()
    problems = []
    for mod in sorted(imports):
        if mod in std or mod in local or mod == "__future__":
            continue
        provided = [norm(d) for d in dists.get(mod, [])]
        if not provided:
            problems.append("%s imports '%s', which no installed distribution provides: add it to requirements.txt"
                            % (imports[mod], mod))
        elif not set(provided) & req:
            problems.append("%s imports '%s' (distribution %s), which requirements.txt does not name"
                            % (imports[mod], mod, "/".join(provided)))
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--python", default=os.path.join(TOP, ".venv", "bin", "python"),
                    help="interpreter whose installed distributions the tools and tests use")
    ap.add_argument("--build", default=os.path.join(TOP, "build"), help="the build folder (native, m3, fuzz)")
    args = ap.parse_args()

    groups = system_files(args.build)
    all_paths = set().union(*groups.values())
    owner = owners(all_paths)
    listed = listed_packages()
    base = base_packages()
    problems = system_problems(groups, owner, listed, base)
    problems += python_problems(args.python)
    if problems:
        for p in problems:
            print("check-deps: " + p, file=sys.stderr)
        fail("%d missing install step(s)" % len(problems))

    # It must be able to fail: the M3 build's <atomic> comes from a package
    # that only the list brings; without it, the check has to say so.
    atomic = sorted(p for p in groups["M3 image"] if p.endswith("/atomic"))
    if not atomic:
        fail("the M3 build read no <atomic>: the self-test has nothing to drop")
    holders = owner[atomic[0]]
    drop = sorted(p for p in listed if closure([p]) & holders)
    trial = system_problems(groups, owner, [p for p in listed if p not in drop], base)
    if not any(atomic[0] in t for t in trial):
        fail("self-test: with %s dropped from the list, %s was not reported" % ("/".join(drop), atomic[0]))

    # ... and on the Python side: without numpy's distribution, its imports are reported
    req = requirements()
    py_trial = python_problems(args.python, req=req - {"numpy"})
    if "numpy" not in req or not any("imports 'numpy'" in t for t in py_trial):
        fail("self-test: with numpy dropped from requirements.txt, no import of numpy was reported")

    pkgs = set()
    for s in owner.values():
        pkgs |= s
    print("check-deps: %d system files from %d Debian packages, all installed by scripts/ensure_deps.sh; "
          "Python imports all in requirements.txt; self-test: dropping %s, and numpy from requirements.txt, is caught"
          % (len(all_paths), len(pkgs), "/".join(drop)))


if __name__ == "__main__":
    main()
