"""Issue 22 §5: a capture that does not lie silently. A marker flip, two bodies
swapped at the end, frames no FSS can produce: found, repaired, said; and the
end of a capture is not measured with a lag."""
import csv
import json
import math

import numpy as np
import pytest

import analyse_run
from perseus import maneuver as man
from perseus.dynamics import measure
from perseus.dynamics.cleanup import clean
from perseus.dynamics.mocap import Body
from perseus.dynamics.synth import simulated_run


@pytest.fixture(scope="module")
def floating(tmp_path_factory):
    d = tmp_path_factory.mktemp("floatcap")
    res, log, cap = simulated_run(man.generate(man.preset("push")), "floating-fss", 6.0, str(d),
                                  noise_m=0.0005, noise_deg=0.1, drop=0.02, names=("FSS1", "FSS2"), seed=4)
    return res, log, cap, d


def _rows(cap):
    with open(cap, newline="") as f:
        return list(csv.reader(f))


def _write(path, rows):
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows(rows)


def _measured(capsys, cap, log):
    rc = analyse_run.main([str(cap), str(log), "--v1", "FSS1", "--v2", "FSS2", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def test_marker_flip_mid_coast_is_turned_back(floating, capsys):
    res, log, cap, d = floating
    rows = _rows(cap)
    head, body = rows[0], rows[1:]
    c = head.index("FSS1_yaw_deg")
    n = len(body)
    for r in body[int(0.55 * n):int(0.6 * n)]:           # 180 deg for a while in the coast
        if r[c]:
            r[c] = "%.4f" % (((float(r[c]) + 180.0 + 180.0) % 360.0) - 180.0)
    bad = d / "flip.csv"
    _write(bad, [head] + body)
    good = _measured(capsys, cap, log)["measured"]["total"]["v1_rot_deg"]
    obj = _measured(capsys, bad, log)
    assert obj["measured"]["total"]["v1_rot_deg"] == pytest.approx(good, abs=0.5)
    assert any("turned by 180 deg" in n and "marker flip" in n for n in obj["notes"])


def test_bodies_swapped_at_the_end_are_swapped_back(floating, capsys):
    res, log, cap, d = floating
    rows = _rows(cap)
    head, body = rows[0], rows[1:]
    a, b = head.index("FSS1_x_m"), head.index("FSS2_x_m")
    for r in body[-4:]:                                   # the last 4 frames: V1 and V2 swapped
        r[a:a + 3], r[b:b + 3] = r[b:b + 3], r[a:a + 3]
    bad = d / "swap.csv"
    _write(bad, [head] + body)
    good = _measured(capsys, cap, log)["measured"]["total"]
    obj = _measured(capsys, bad, log)
    got = obj["measured"]["total"]
    assert got["v1_dy_m"] == pytest.approx(good["v1_dy_m"], abs=0.004)
    assert got["v2_dy_m"] == pytest.approx(good["v2_dy_m"], abs=0.004)
    assert any("FSS1 and FSS2 were swapped in 4 frame(s)" in n for n in obj["notes"]), obj["notes"]


def test_an_impossible_jump_is_dropped_and_said():
    t = np.arange(0, 2, 0.01)
    x = 0.05 * t
    x[100:103] += 0.3                                    # 0.3 m in 10 ms and back
    b = Body("V1", t, x, np.zeros_like(t), np.zeros_like(t))
    (c,), notes = clean([b])
    assert np.isnan(c.x[100:103]).all() and np.isfinite(c.x[103:]).all()
    assert notes == ["V1: 3 frame(s) no FSS can produce dropped (1.00-1.02 s)"]
    # a long loss of tracking while turning fast: the turn is kept, not folded by np.unwrap
    t = np.arange(0, 3, 0.01)
    yaw = 2.0 * t                                       # 2 rad/s
    yaw[50:110] = np.nan                                 # 0.6 s lost: 69 deg of turn
    wrapped = (yaw + math.pi) % (2 * math.pi) - math.pi
    b = Body("V1", t, np.zeros_like(t), np.zeros_like(t), wrapped)
    (c,), notes = clean([b])
    ok = np.isfinite(c.yaw)
    assert c.yaw[ok][-1] == pytest.approx(yaw[ok][-1], abs=1e-6) and notes == []


def test_the_end_of_a_capture_does_not_lag():
    """A body at 0.1 m/s: the value at the last frame is where it is, not 2.5 mm behind."""
    t = np.arange(0, 5, 0.01)
    b = Body("V1", t, 0.1 * t, np.zeros_like(t), np.zeros_like(t))
    assert measure.value_at(b, t[-1])[0] == pytest.approx(0.1 * t[-1], abs=1e-6)
    assert measure.value_at(b, 2.5)[0] == pytest.approx(0.25, abs=1e-6)


def test_sync_mark_com_offset_and_start_frame(floating, capsys, tmp_path):
    """A turned capture frame, a rigid-body origin off the CoM, and alignment by a sync mark:
    the measured displacements match the simulated truth in V1's start frame."""
    res, log, cap, d = floating
    rows = _rows(cap)
    head, body = rows[0], rows[1:]
    th = math.radians(30.0)
    off = (0.05, -0.02)                                  # the markers' origin, from the CoM, in the body
    out = [head]
    for r in body:
        r = list(r)
        for name in ("FSS1", "FSS2"):
            i = head.index(name + "_x_m")
            if not r[i]:
                continue
            x, y, yaw = float(r[i]), float(r[i + 1]), math.radians(float(r[i + 2]))
            ox = x + math.cos(yaw) * off[0] - math.sin(yaw) * off[1]
            oy = y + math.sin(yaw) * off[0] + math.cos(yaw) * off[1]
            r[i], r[i + 1] = "%.6f" % (math.cos(th) * ox - math.sin(th) * oy), "%.6f" % (math.sin(th) * ox + math.cos(th) * oy)
            r[i + 2] = "%.4f" % math.degrees(yaw + th)
        out.append(r)
    turned = tmp_path / "turned.csv"
    _write(turned, out)
    lead = 1.5      # simulated_run's lead-in: the run starts 1.5 s into the capture (its clock read from 0)
    rc = analyse_run.main([str(turned), str(log), "--v1", "FSS1", "--v2", "FSS2", "--json",
                           "--v1-com=%g,%g" % (-off[0], -off[1]), "--v2-com=%g,%g" % (-off[0], -off[1]),
                           "--sync", "0.5=%.4f" % (lead + 0.5)])
    o, e = capsys.readouterr()
    assert rc == 0, e
    obj = json.loads(o)
    assert obj["capture_start_s"] == pytest.approx(lead, abs=1e-6)
    assert any("sync mark" in n for n in obj["notes"])
    got = obj["measured"]["total"]
    want = res.total
    assert got["v1_dx_m"] == pytest.approx(want["v1_dx_m"], abs=0.004)
    assert got["v1_dy_m"] == pytest.approx(want["v1_dy_m"], abs=0.004)
    assert got["v2_dy_m"] == pytest.approx(want["v2_dy_m"], abs=0.004)
