"""analyse_run.py on captures the simulation writes: the perseus layout, a
column mapping, Vicon's layout, with noise and dropped frames; bad input."""
import csv
import json
import math

import numpy as np
import pytest

import analyse_run
import gen_traj
from perseus import trajectory as trj
from perseus.dynamics import measure
from perseus.dynamics.mocap import read_capture, write_capture
from perseus.dynamics.synth import simulated_run

COAST = 3.0


@pytest.fixture(scope="module")
def push(tmp_path_factory):
    path = tmp_path_factory.mktemp("push") / "push.ptj"
    assert gen_traj.main(["--preset", "push", "-o", str(path)]) == 0
    return trj.read(str(path))


@pytest.fixture(scope="module")
def floating_run(push, tmp_path_factory):
    """Two floating FSS, written as a noisy capture with lost frames."""
    d = tmp_path_factory.mktemp("floating")
    return simulated_run(push, "floating-fss", COAST, str(d), noise_m=0.0005, noise_deg=0.1, drop=0.05,
                         names=("FSS1", "FSS2"))


@pytest.fixture(scope="module")
def rail_run(push, tmp_path_factory):
    """A rail push in Vicon's layout with lost frames."""
    d = tmp_path_factory.mktemp("rail")
    return simulated_run(push, "rail", COAST, str(d), fmt="vicon", noise_m=0.0005, noise_deg=0.1, drop=0.05,
                         names=("PERSEUS",))


def run_cli(capsys, *args):
    rc = analyse_run.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def truth(res, name):
    return next(r for r in res.phases + [res.total] if r["name"] == name)


def test_capture_reader_sees_the_lost_frames(floating_run):
    res, log, cap = floating_run
    bodies = read_capture(cap)
    assert set(bodies) == {"FSS1", "FSS2"}
    lost = 1 - bodies["FSS1"].valid().mean()
    assert 0.04 <= lost <= 0.08
    assert bodies["FSS1"].t[0] == 0.0          # the capture's clock is rebased to its first frame


def test_floating_measured_matches_the_simulated_truth(capsys, floating_run):
    res, log, cap = floating_run
    rc, out, err = run_cli(capsys, cap, log, "--v1", "FSS1", "--v2", "FSS2", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    assert obj["scenario"] == "floating-fss"
    assert obj["capture_start_s"] == pytest.approx(1.5, abs=0.03)     # the capture's lead-in
    meas = obj["measured"]
    assert [p["name"] for p in meas["phases"]] == ["actuation", "coast"]
    for name, row in zip(("actuation", "coast", "total"), meas["phases"] + [meas["total"]]):
        want = truth(res, name)
        for key in ("v1_dx_m", "v1_dy_m", "v2_dx_m", "v2_dy_m"):
            assert row[key] == pytest.approx(want[key], abs=0.004), (name, key)
        assert row["v1_rot_deg"] == pytest.approx(want["v1_rot_deg"], abs=1.0), name
    # the two-FSS centre of mass barely moves, so the implied force is small
    assert abs(meas["total"]["com_dy_m"]) < 0.003
    assert obj["external_force_n"] < 0.005
    pred = obj["predicted"]["total"]
    assert pred["v1_dy_m"] == pytest.approx(meas["total"]["v1_dy_m"], rel=0.1)
    rc, out, err = run_cli(capsys, cap, log, "--v1", "FSS1", "--v2", "FSS2")
    assert rc == 0 and "measured" in out and "predicted" in out and "external force" in out
    assert "untracked" in out


def test_vicon_rail_capture(capsys, rail_run):
    res, log, cap = rail_run
    rc, out, err = run_cli(capsys, cap, log, "--format", "vicon", "--v1", "PERSEUS", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    assert obj["scenario"] == "rail"
    tot = obj["measured"]["total"]
    assert tot["v1_dy_m"] == pytest.approx(res.total["v1_dy_m"], abs=0.005)
    assert tot["v2_dx_m"] is None and tot["com_dx_m"] is None and obj["external_force_n"] is None


def test_column_mapping(capsys, floating_run, tmp_path):
    """A capture in other units and names, read through a mapping file."""
    res, log, cap = floating_run
    rows = list(csv.reader(open(cap)))
    out_rows = [["Time (ms)", "A x", "A y", "A yaw", "B x", "B y", "B yaw"]]
    for r in rows[1:]:
        conv = [str(float(r[0]) * 1000)]
        for j in range(6):
            v = r[1 + j]
            conv.append("" if v == "" else (str(float(v) * 1000) if j % 3 != 2 else v))
        out_rows.append(conv)
    mapped = tmp_path / "other.csv"
    with open(mapped, "w", newline="") as f:
        csv.writer(f).writerows(out_rows)
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"time": "Time (ms)", "time_scale": 0.001, "length_scale": 0.001, "angle": "deg",
                                   "bodies": {"FSS1": {"x": "A x", "y": "A y", "yaw": "A yaw"},
                                              "FSS2": {"x": "B x", "y": "B y", "yaw": "B yaw"}}}))
    rc, out, err = run_cli(capsys, mapped, log, "--map", mapping, "--v1", "FSS1", "--v2", "FSS2", "--json")
    assert rc == 0, err
    tot = json.loads(out)["measured"]["total"]
    assert tot["v2_dy_m"] == pytest.approx(res.total["v2_dy_m"], abs=0.004)


def test_implied_external_force(tmp_path):
    """A CoM drifting from rest at constant acceleration a gives F = M a."""
    t = np.arange(0.0, 20.0, 0.01)
    a = 0.0025                                     # m/s^2: 50 mN on 20 kg
    drift = 0.5 * a * t ** 2
    poses = {"V1": np.stack([drift, -0.01 * t + drift * 0, np.zeros_like(t)], axis=1),
             "V2": np.stack([drift, 0.01 * t, np.zeros_like(t)], axis=1)}
    poses["V1"][:, 0] = drift
    cap = tmp_path / "c.csv"
    write_capture(str(cap), t, poses, noise_m=0.0002, seed=3)
    b = read_capture(str(cap))
    meas, total = measure.measured_rows(b["V1"], b["V2"], 0.0, 2.0, 19.9, 10.0, 10.0)
    f = measure.implied_force(total, 20.0)
    assert f == pytest.approx(20.0 * a, rel=0.05)


def test_no_matching_body(capsys, floating_run):
    res, log, cap = floating_run
    rc, out, err = run_cli(capsys, cap, log, "--v1", "FSS9")
    assert rc == 2 and out == ""
    assert "no rigid body 'FSS9'" in err and "FSS1, FSS2" in err


def test_tracking_lost_across_a_phase_boundary(capsys, floating_run, tmp_path):
    res, log, cap = floating_run
    rows = list(csv.reader(open(cap)))
    t0 = float(rows[1][0])
    for r in rows[1:]:
        if 2.8 <= float(r[0]) - t0 <= 4.5:        # run start 1.5 s + actuation 2 s = 3.5 s
            r[1:4] = ["", "", ""]
    bad = tmp_path / "lost.csv"
    with open(bad, "w", newline="") as f:
        csv.writer(f).writerows(rows)
    rc, out, err = run_cli(capsys, bad, log, "--v1", "FSS1", "--v2", "FSS2", "--start", "1.5")
    assert rc == 2
    assert "FSS1 lost tracking" in err and "phase boundary" in err


def test_bad_capture_and_log(capsys, floating_run, tmp_path):
    res, log, cap = floating_run
    junk = tmp_path / "junk.csv"
    junk.write_text("hello,world\n1,2\n3,4\n")
    rc, out, err = run_cli(capsys, junk, log)
    assert rc == 2 and "no time column 't_s'" in err
    rc, out, err = run_cli(capsys, cap, cap, "--v1", "FSS1")
    assert rc == 2 and "not a PERSEUS run log" in err
    gappy = tmp_path / "gappy.csv"
    lines = open(log).read().splitlines()
    gappy.write_text("\n".join(lines[:40] + lines[70:]) + "\n")
    rc, out, err = run_cli(capsys, cap, gappy, "--v1", "FSS1")
    assert rc == 2 and "gap: cycle 37 is followed by 68 (30 samples missing)" in err and "gappy.csv:41:" in err
    rc, out, err = run_cli(capsys, cap, log, "--format", "vicon", "--v1", "FSS1")
    assert rc == 2 and "Vicon" in err
