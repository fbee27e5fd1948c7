"""One trajectory extension (.ptj) throughout, and no reference to a file that
does not exist (issue 24 §8: `.ptj`, `.ptrj` and `.TRJ` were all in use, and
`maneuvers/wave.man` was named but never there). docs/history/ is the record
of how things were, and may name what is gone."""
import os
import re
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
def pending(f):
    return f.startswith("docs/history/")
OTHER_EXT = re.compile(r"[\w-]\.(ptrj|PTRJ|trj|TRJ)\b(?![.(\w])")   # a file name, not lu.trj.read
PATH = re.compile(r"(?<![\w/.-])((?:host_tools|tools|scripts|docs|maneuvers|tests_native|tests_hil_sim|firmware)"
                  r"/[\w./-]*\w)")


def tracked():
    return subprocess.run(["git", "-C", ROOT, "ls-files"], capture_output=True, text=True).stdout.split()


def texts():
    for f in tracked():
        if pending(f) or not f.endswith((".md", ".py", ".txt", ".ini", ".toml", ".cpp", ".h", ".sh")):
            continue
        with open(os.path.join(ROOT, f), encoding="utf-8", errors="replace") as fh:
            yield f, fh.read()


def test_trajectory_files_are_ptj():
    assert not [f for f in tracked() if f.lower().endswith((".ptrj", ".trj"))]
    hits = ["%s: %s" % (f, m.group(0)) for f, t in texts() for m in OTHER_EXT.finditer(t)]
    assert not hits, hits[:10]


def test_named_files_exist():
    files = set(tracked())
    dirs = {os.path.dirname(f) for f in files}
    missing = []
    for f, text in texts():
        if not f.endswith(".md") and not (f.startswith("host_tools/") and "/tests/" not in f):
            continue
        for m in PATH.finditer(text):
            p = m.group(1).rstrip(".")
            if text[m.end():m.end() + 1] in ("*", "<", "{", "%"):
                continue
            here = os.path.normpath(os.path.join("host_tools", p)) if p.startswith("maneuvers/") else p
            if here not in files and here not in dirs and not any(d.startswith(here + "/") for d in dirs):
                missing.append("%s names %s" % (f, p))
    assert not missing, missing[:20]
