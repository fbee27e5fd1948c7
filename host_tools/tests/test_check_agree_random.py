"""Host and arm give the same verdict, the same count and the same words.

docs/trajectory-format.md ("Order and count") defines one order of checks
and one unit of a violation; host_tools/perseus/check.py and the firmware's
traj_check.cpp both implement it. Here both judge the whole bad-input corpus
(tests_native/corpus/traj) and 2 400 random files from a seeded generator
(valid, near every limit, broken, malformed) through the firmware's own
parser, checker and reply (build/native/tools/traj_check, one process for
the whole batch), and every file must get:
  - the same verdict (ok / unsafe / syntax),
  - for an unsafe file the same number of violations, the same first
    violation in the same words, the same 16 the device keeps, and the
    device's reply equal to the host's summary line,
  - for a malformed file the same line, where the device names one.
"""
import json
import os
import random
import subprocess
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

from perseus import check as chk
from perseus import trajectory as trj
from perseus.errors import FileFormatError, PerseusError   # noqa: E402

CORPUS = os.path.join(ROOT, "tests_native", "corpus", "traj")
LIMITS = chk.Limits(ids=(1, 2, 3, 4), sample_ms=0)   # the device's IDs; no host-only sampling
KEPT = 16                                             # violations the device keeps (TrajReport.v)


def tool():
    build = os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native"))
    path = os.path.join(build, "tools", "traj_check")
    if not os.path.exists(path):
        pytest.fail("%s is not built: run `make native` (or set PERSEUS_BUILD)" % path)
    return path


def device(paths, config=None):
    """{path: the tool's JSON object} for every file, in one process (with
    the geometry of the PERSEUS.CFG `config`, as the device reads it)."""
    extra = ["--config", config] if config else []
    p = subprocess.run([tool(), "--json"] + extra + paths, capture_output=True, text=True, timeout=300)
    assert p.returncode in (0, 1), p.stderr
    out = {}
    for line in p.stdout.splitlines():
        d = json.loads(line)
        out[d["file"]] = d
    assert set(out) == set(paths), "traj_check did not judge every file"
    return out


def host(path, limits=LIMITS):
    """(verdict, violations or the parse error) as the host tools judge the file."""
    try:
        t = trj.read(path, interval_ms=200, source=path)
    except FileFormatError as e:
        return "syntax", e
    except PerseusError as e:
        return "syntax", e
    vs = chk.check(t, limits)
    return ("unsafe" if vs else "ok"), vs


def disagreement(path, d, limits=LIMITS):
    """None when host and device agree on the file, else what differs."""
    verdict, h = host(path, limits)
    if verdict != d["verdict"]:
        return "verdict: host %s (%s), device %s (%s)" % (
            verdict, h[0].message if verdict == "unsafe" else h, d["verdict"], d["reply"])
    if verdict == "syntax":
        dl = d["error"]["line"]
        if dl and h.line != dl:
            return "error line: host %s (%s), device %s (%s)" % (h.line, h, dl, d["error"]["message"])
        return None
    if verdict == "ok":
        return None if d["reply"] == "" else "device replied %r to a safe file" % d["reply"]
    if len(h) != d["total"]:
        return "count: host %d, device %d; host first %r, device %r" % (
            len(h), d["total"], h[0].message, d["violations"][0]["text"])
    host_words = [v.message for v in h[:KEPT]]
    dev_words = [v["text"] for v in d["violations"]]
    if host_words != dev_words:
        i = next(i for i, (a, b) in enumerate(zip(host_words, dev_words)) if a != b) \
            if any(a != b for a, b in zip(host_words, dev_words)) else min(len(host_words), len(dev_words))
        return "violation %d: host %r, device %r" % (
            i, host_words[i] if i < len(host_words) else None, dev_words[i] if i < len(dev_words) else None)
    summary = chk.summary(h)
    if summary != "UNSAFE" + d["reply"][len("unsafe"):] or not d["reply"].startswith("unsafe: "):
        return "reply: host %r, device %r" % (summary, d["reply"])
    return None


def test_the_whole_corpus_is_judged_alike():
    paths = sorted(os.path.join(CORPUS, f) for f in os.listdir(CORPUS) if f.endswith(".ptj"))
    assert len(paths) >= 90
    dev = device(paths)
    bad = [(os.path.basename(p), disagreement(p, dev[p])) for p in paths]
    bad = [b for b in bad if b[1]]
    assert not bad, "\n".join("%s: %s" % b for b in bad)
    verdicts = {dev[p]["verdict"] for p in paths}
    assert verdicts == {"syntax", "unsafe"}, verdicts


# --- the random files -------------------------------------------------------

JOINT = (1024, 3072)
GRIP = (1, 1025)
V, A = 2389, 20000


def _times(rng, n, lo, hi):
    t = [0]
    for _ in range(n - 1):
        t.append(t[-1] + rng.randint(lo, hi))
    return t


def valid(rng):
    """Inside every limit: slow enough, inside the ranges, away from the body."""
    n = rng.randint(2, 12)
    rows = [[rng.randint(1700, 2400), rng.randint(1700, 2400), rng.randint(1700, 2400),
             rng.randint(*GRIP)] for _ in range(n)]
    return _times(rng, n, 1500, 4000), rows, "valid"


def near_limits(rng):
    """Counts on and next to the range limits, steps on the wrap limit, and
    segments timed so a peak lands on, just under or just over its limit."""
    n = rng.randint(2, 9)
    rows = []
    for _ in range(n):
        row = [rng.choice((JOINT[0] + rng.randint(-2, 2), JOINT[1] + rng.randint(-2, 2),
                           rng.randint(1900, 2200))) for _ in range(3)]
        row.append(rng.choice((GRIP[0] + rng.randint(-1, 2), GRIP[1] + rng.randint(-2, 2),
                               rng.randint(*GRIP))))
        rows.append(row)
    t = [0]
    for k in range(n - 1):
        d = max(abs(rows[k + 1][c] - rows[k][c]) for c in range(4)) or 1
        kind = rng.random()
        if kind < 0.4:     # two-point style peak speed 1.5 d / h on the limit
            h = max(1, round(1500 * d / V) + rng.randint(-2, 2))
        elif kind < 0.8:   # peak acceleration 6 d / h^2 on the limit
            h = max(1, round((6e6 * d / A) ** 0.5) + rng.randint(-2, 2))
        else:
            h = rng.randint(1, 3000)
        t.append(t[-1] + h)
    if rng.random() < 0.15:   # an acceleration exactly on the limit: 6 d / h^2 = 20 000 (allowed)
        d, h = rng.choice(((300, 300), (1200, 600)))
        h += rng.choice((0, 0, -1, 1))
        ch = rng.randrange(3)
        hold = [2048, 2048, 2048, 1]
        moved = list(hold)
        moved[ch] += rng.choice((d, -d))
        k = rng.randint(0, 2)
        rows = [list(hold)] * (k + 1) + [moved] * rng.randint(1, 2)
        t = _times(rng, k + 1, 500, 900)
        t += [t[-1] + h] + [t[-1] + h + 700 * (i + 1) for i in range(len(rows) - k - 2)]
        return t, rows, "tie" if h in (300, 600) else "near"
    if rng.random() < 0.2 and n >= 2:   # a step of 2047..2050 counts on one channel
        ch = rng.randrange(4)
        base = rng.randint(0, 4095 - 2050)
        rows[0][ch], rows[1][ch] = base, base + rng.randint(2047, 2050)
    return t, rows, "near"


def broken(rng):
    """Anything goes: counts over the whole 0..4095, 1 ms segments, folded
    poses into the body, long files with more than 16 violations."""
    n = rng.choice((2, 3, 5, 8, 20, 40))
    rows = []
    for _ in range(n):
        if rng.random() < 0.3:
            row = [rng.choice((1024, 2048, 3072)) for _ in range(3)] + [rng.randint(0, 1100)]
        else:
            row = [rng.randint(0, 4095) for _ in range(4)]
        rows.append(row)
    return _times(rng, n, 1, rng.choice((5, 200, 2000, 10000))), rows, "broken"


def malformed(rng, text):
    """A valid file's text with one random defect (a parse error, or not)."""
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    what = rng.randrange(6)
    if what == 0:
        lines[i] = lines[i] + " 7"
    elif what == 1:
        lines[i] = lines[i].replace("1", "x", 1)
    elif what == 2:
        del lines[i]
    elif what == 3:
        lines.insert(i, rng.choice(("waypoints 3", "end", "name a", "0 2048 2048 2048 1", "PTRJ 1")))
    elif what == 4:
        lines[i] = lines[i][: rng.randint(0, len(lines[i]))]
    else:
        lines[i] = lines[i] + rng.choice(("\t", "  # c", "\x7f", "é", "\r"))
    return "\n".join(lines)


def random_files(rng, directory, count):
    paths = []
    for k in range(count):
        kind = k % 6
        if k < 4:          # the largest files: 1024 waypoints, thousands of violations
            n = 1024
            t = _times(rng, n, 1, 40)
            rows = [[rng.randint(0, 4095) for _ in range(4)] for _ in range(n)]
            tag = "big"
        elif kind in (0, 1):
            t, rows, tag = valid(rng)
        elif kind in (2, 3):
            t, rows, tag = near_limits(rng)
        else:
            t, rows, tag = broken(rng)
        tr = trj.Trajectory(t_ms=t, counts=rows)
        if rng.random() < 0.05:
            tr.ids = tuple(rng.choice((1, 2, 3, 4, 9)) for _ in range(4))
            if len(set(tr.ids)) < 4:
                tr.ids = (1, 2, 3, 4)
        if rng.random() < 0.1 and tag != "tie":
            text = trj.write_legacy(tr)
            name = "%s%04d.txt" % (tag, k)
        else:
            text = trj.write_ptrj(tr)
            name = "%s%04d.ptj" % (tag, k)
            if rng.random() < 0.08 and tag != "tie":
                text = malformed(rng, text)
        p = os.path.join(directory, name)
        with open(p, "w", newline="", encoding="latin-1") as f:
            f.write(text)
        paths.append(p)
    return paths


def test_random_files_get_the_same_verdict_count_and_words(tmp_path):
    rng = random.Random(20261224)
    paths = random_files(rng, str(tmp_path), 2400)
    start = time.monotonic()
    dev = device(paths)
    bad, seen = [], {}
    for p in paths:
        why = disagreement(p, dev[p])
        if why:
            bad.append("%s: %s" % (os.path.basename(p), why))
        d = dev[p]
        seen[d["verdict"]] = seen.get(d["verdict"], 0) + 1
        for v in d.get("violations", []):
            seen[v["kind"]] = seen.get(v["kind"], 0) + 1
        if d.get("total", 0) > KEPT:
            seen["more than kept"] = seen.get("more than kept", 0) + 1
        if os.path.basename(p).startswith("tie") and d["verdict"] == "ok":
            seen["on the limit, allowed"] = seen.get("on the limit, allowed", 0) + 1
        if d.get("total", 0) >= 10000:
            seen["10 000 or more"] = seen.get("10 000 or more", 0) + 1
    took = time.monotonic() - start
    assert not bad, "%d of %d files judged differently:\n%s" % (len(bad), len(paths), "\n".join(bad[:20]))
    # the set exercises every verdict and every rule the default geometry can break
    for what in ("ok", "unsafe", "syntax", "range", "wrap", "speed", "accel", "collision", "ids",
                 "more than kept"):
        assert seen.get(what, 0) >= 5, (what, seen)
    assert seen.get("10 000 or more", 0) >= 2, seen
    # a peak exactly on its limit is allowed on both sides (the same double arithmetic)
    assert seen.get("on the limit, allowed", 0) >= 20, seen
    assert seen["ok"] >= 400 and seen["unsafe"] >= 800, seen
    # fast: one process for the batch (generous bound: two other CPU-bound jobs beside it)
    assert took < 45, "took %.1f s" % took


GEOMETRY_VECTORS = os.path.join(ROOT, "tests_native", "vectors", "geometry")


@pytest.mark.parametrize("cfg, rule", [("payload.cfg", "collision"), ("short_l1.cfg", "clearance")])
def test_random_files_agree_with_a_configured_geometry(tmp_path, cfg, rule):
    # payload.cfg: a box beside the root that L0 can enter; short_l1.cfg: L1 = 20 mm,
    # under the 30 mm clearance, so the L0-L2 gap (= L1 in every pose) breaks it at
    # every instant: the least gap's instant must not be a float-rounding lottery.
    path = os.path.join(GEOMETRY_VECTORS, cfg)
    with open(path) as f:
        limits = chk.config_limits(f.read(), LIMITS, source=path)
    paths = random_files(random.Random(20261225), str(tmp_path), 600)
    dev = device(paths, path)
    bad = ["%s: %s" % (os.path.basename(p), why) for p in paths for why in [disagreement(p, dev[p], limits)] if why]
    assert not bad, "%d of %d files judged differently:\n%s" % (len(bad), len(paths), "\n".join(bad[:20]))
    fired = sum(v["kind"] == rule for p in paths for v in dev[p].get("violations", []))
    assert fired >= 50, (rule, fired)


def test_what_only_the_2ms_sampling_finds_is_a_warning_not_a_violation():
    # L1 reaches the body box at t = 2670 ms, after the device's last instant
    # inside segment 0 (0+0.875 = 2625 ms) and before waypoint 1 (3000 ms),
    # where both sides find it: the count stays the device's, the host warns.
    rows = [[2658, 2638, 1448, 1], [2996, 2664, 1278, 1], [1804, 1299, 1879, 1]]
    tr = trj.Trajectory(t_ms=[0, 3000, 6000], counts=rows)
    lim = chk.Limits(max_speed=1e9, max_accel=1e12)
    vs = chk.check(tr, lim)
    assert [v.message for v in vs] == ["waypoint 1: link L1 enters the body box"]
    assert [(w.check, w.link, w.waypoint) for w in vs.warnings] == [("collision", "L1", 0)]
    assert 2625 < vs.warnings[0].t_ms < 3000
    text = chk.report(tr, vs)
    assert "UNSAFE: 1 violation: waypoint 1: link L1 enters the body box" in text
    assert "warning: collision: between waypoints 0 and 1" in text
    assert chk.report_dict(tr, vs)["warnings"][0]["link"] == "L1"
    # without the host's sampling there is nothing to warn about
    assert chk.check(tr, chk.Limits(max_speed=1e9, max_accel=1e12, sample_ms=0)).warnings == []
