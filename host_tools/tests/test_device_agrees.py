"""The host checker and the device's checker agree.

The firmware parses and checks every trajectory itself (firmware/lib/traj),
with the rules of docs/trajectory-format.md; gen_traj.py's checker applies
the same rules on the PC. Here both judge the shared vectors
(tests_native/vectors/traj) and a few hundred random trajectories, through
the firmware's own code compiled natively (build/native/tools/traj_check).

Both judge the same instants with the same rules (docs/trajectory-format.md,
"Order and count"), so the kinds found are the same, geometry included; the
host's 2 ms sampling gives warnings, not violations. The exact count, order
and words are held in test_check_agree_random.py.
"""
import json
import os
import random
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

from perseus import check as chk          # noqa: E402
from perseus import trajectory as trj     # noqa: E402
from perseus.errors import PerseusError   # noqa: E402

VECTORS = os.path.join(ROOT, "tests_native", "vectors", "traj")
GEOMETRIC = {"collision", "clearance"}
# the host names the range rules apart, the device calls them all "range"
HOST_KIND = {"joint_limit": "range", "gripper": "range"}
LIMITS = chk.Limits(ids=(1, 2, 3, 4))   # the device's default actuator IDs


def traj_check_tool():
    build = os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native"))
    tool = os.path.join(build, "tools", "traj_check")
    if not os.path.exists(tool):
        pytest.fail("%s is not built: run `make native` (or set PERSEUS_BUILD)" % tool)
    return tool


def device_verdicts(paths, config=None):
    """{path: (verdict, set of kinds)} from the firmware's parser and checker
    (with the geometry of the PERSEUS.CFG `config`, as the device reads it)."""
    out = {}
    extra = ["--config", config] if config else []
    for i in range(0, len(paths), 100):
        chunk = paths[i:i + 100]
        p = subprocess.run([traj_check_tool(), "--json"] + extra + chunk, capture_output=True, text=True,
                           timeout=120)
        assert p.returncode in (0, 1), p.stderr
        for line in p.stdout.splitlines():
            line = line.strip()
            if not line.startswith("{"):
                continue
            d = json.loads(line)
            # the device keeps the first 16 violations (all are counted)
            complete = d.get("total", 0) == len(d.get("violations", []))
            out[d["file"]] = (d["verdict"], {v["kind"] for v in d.get("violations", [])}, complete)
    assert set(out) == set(paths), "traj_check did not judge every file"
    return out


def host_verdict(path, limits=LIMITS):
    try:
        t = trj.read(path, interval_ms=200)
    except PerseusError:
        return "syntax", set()
    kinds = {HOST_KIND.get(v.check, v.check) for v in chk.check(t, limits)}
    return ("unsafe" if kinds else "ok"), kinds


def manifest():
    rows = []
    with open(os.path.join(VECTORS, "manifest.txt")) as f:
        for line in f:
            line = line.split("#", 1)[0].split()
            if line:
                rows.append((os.path.join(VECTORS, line[0]), line[1], set(line[2:])))
    return rows


def test_shared_vectors_judged_alike_by_host_and_device():
    rows = manifest()
    assert len(rows) >= 20
    dev = device_verdicts([r[0] for r in rows])
    for path, verdict, kinds in rows:
        name = os.path.basename(path)
        host = host_verdict(path)
        assert host[0] == verdict, "%s: host says %s, manifest %s" % (name, host, verdict)
        assert dev[path][0] == verdict, "%s: device says %s, manifest %s" % (name, dev[path][:2], verdict)
        if verdict == "unsafe":
            assert host[1] == kinds, "%s: host kinds %s, manifest %s" % (name, host[1], kinds)
            assert dev[path][1] == kinds, "%s: device kinds %s, manifest %s" % (name, dev[path][1], kinds)


def random_trajectory(rng):
    n = rng.randint(2, 7)
    t, times = 0, [0]
    for _ in range(n - 1):
        t += rng.choice((150, 400, 900, 1800, 3000))
        times.append(t)
    counts = []
    for k in range(n):
        row = []
        for c in range(3):
            lo, hi = (1000, 3100) if rng.random() < 0.1 else (1250, 2850)
            row.append(rng.randint(lo, hi))
        row.append(rng.randint(0, 1030) if rng.random() < 0.1 else rng.randint(1, 1025))
        counts.append(row)
    return trj.Trajectory(t_ms=times, counts=counts)


def test_random_trajectories_judged_alike(tmp_path):
    rng = random.Random(20261213)
    paths, trajs = [], []
    for k in range(300):
        t = random_trajectory(rng)
        p = str(tmp_path / ("r%03d.ptj" % k))
        with open(p, "w") as f:
            f.write(trj.write_ptrj(t))
        paths.append(p)
        trajs.append(t)
    dev = device_verdicts(paths)
    seen, compared = set(), 0
    for p, t in zip(paths, trajs):
        host = {HOST_KIND.get(v.check, v.check) for v in chk.check(t, LIMITS)}
        verdict, dkinds, complete = dev[p]
        assert verdict in ("ok", "unsafe"), "%s: device could not parse a file the host wrote: %s" % (p, verdict)
        assert (verdict == "unsafe") == bool(host), "%s: host %s, device %s" % (p, host, verdict)
        seen |= host
        if not complete:
            assert dkinds - GEOMETRIC <= host, "%s: device %s, host %s" % (p, dkinds, host)
            continue
        compared += 1
        # every rule, the geometry at the device's instants included, is the same on both sides
        assert host == dkinds, "%s: host %s, device %s" % (p, host, dkinds)
    assert compared >= 150, "only %d of %d fully comparable" % (compared, len(paths))
    # the random set exercises the rules, not just the happy path
    assert {"range", "speed", "accel", "collision"} <= seen, seen


# --- a configured geometry (issue 14): both read the same PERSEUS.CFG -------------

GEOMETRY_VECTORS = os.path.join(ROOT, "tests_native", "vectors", "geometry")


def config_limits(name):
    if name == "-":
        return LIMITS, None
    path = os.path.join(GEOMETRY_VECTORS, name)
    with open(path) as f:
        return chk.config_limits(f.read(), LIMITS, source=path), path


def test_geometry_vectors_judged_alike_with_the_same_configuration():
    rows = []
    with open(os.path.join(GEOMETRY_VECTORS, "manifest.txt")) as f:
        for line in f:
            line = line.split("#", 1)[0].split()
            if line:
                rows.append((line[0], os.path.normpath(os.path.join(GEOMETRY_VECTORS, line[1])), line[2],
                             set(line[3:])))
    assert len(rows) >= 8
    fired = set()
    for cfg, path, verdict, kinds in rows:
        limits, cfg_path = config_limits(cfg)
        dev = device_verdicts([path], cfg_path)[path]
        host = host_verdict(path, limits)
        name = "%s %s" % (cfg, os.path.basename(path))
        assert host[0] == verdict and dev[0] == verdict, "%s: host %s, device %s, manifest %s" % (
            name, host, dev[:2], verdict)
        assert host[1] == kinds and dev[1] == kinds, "%s: host %s, device %s, manifest %s" % (
            name, host[1], dev[1], kinds)
        fired |= kinds
    assert fired == {"collision", "clearance"}


@pytest.mark.parametrize("cfg", ["payload.cfg", "short_l1.cfg"])
def test_random_trajectories_judged_alike_with_a_configured_geometry(tmp_path, cfg):
    limits, cfg_path = config_limits(cfg)
    rng = random.Random(20261216)
    paths, trajs = [], []
    for k in range(120):
        t = random_trajectory(rng)
        p = str(tmp_path / ("g%03d.ptj" % k))
        with open(p, "w") as f:
            f.write(trj.write_ptrj(t))
        paths.append(p)
        trajs.append(t)
    dev = device_verdicts(paths, cfg_path)
    seen = set()
    for p, t in zip(paths, trajs):
        host = {HOST_KIND.get(v.check, v.check) for v in chk.check(t, limits)}
        verdict, dkinds, complete = dev[p]
        assert (verdict == "unsafe") == bool(host), "%s: host %s, device %s" % (p, host, verdict)
        seen |= host
        if complete:
            assert host == dkinds, "%s: host %s, device %s" % (p, host, dkinds)
    # each configuration makes its rule fire (the default geometry never fires these)
    assert ("collision" if cfg == "payload.cfg" else "clearance") in seen, seen
