"""The torque check (issue 22 §1): inverse dynamics of a trajectory against the
XH430's torque-speed curve, the fit that retimes a maneuver under it, the
verdict line in the file, and predict.py's saturation warning."""
import json
import math

import mujoco
import numpy as np
import pytest

import gen_traj
import predict
from perseus import maneuver as man
from perseus import trajectory as trj
from perseus.dynamics import params as dparams
from perseus.dynamics import torque as tq
from perseus.dynamics.model import build_model


@pytest.fixture(scope="module")
def p():
    return dparams.load_params()


@pytest.fixture(scope="module")
def swing15():
    """The swing preset at its own 1.5 s (30 deg on every joint, gripper closed)."""
    return man.generate(man.preset("swing"))


def test_curve_is_the_datasheet_line(p):
    # 2.5 N m stall at 12 V, 50 rev/min no load: linear between them when driving
    assert p.servo.stall_torque_nm == 2.5
    assert p.servo.no_load_speed_rad_s == pytest.approx(50 * 2 * math.pi / 60, rel=1e-3)
    w0 = p.servo.no_load_speed_rad_s
    assert tq.available_torque(p, 0.0, 1.0) == pytest.approx(2.5)
    assert tq.available_torque(p, w0 / 2, 1.0) == pytest.approx(1.25)
    assert tq.available_torque(p, -w0 / 2, -1.0) == pytest.approx(1.25)
    assert tq.available_torque(p, 1.2 * w0, 1.0) == 0.0
    assert tq.available_torque(p, w0 / 2, -1.0) == pytest.approx(2.5)      # braking


def test_swing_on_a_rail_is_infeasible_with_the_issue_figures(p, swing15):
    # the exact PCHIP plan gives the figures of the issue (8.3, 11.5, 14.6 N m)
    exact = tq.inverse_dynamics(swing15, "rail", p, dt_s=0.001, resolution_counts=0)
    peaks = np.max(np.abs(exact["tau"]), axis=0)
    assert peaks == pytest.approx([8.3, 11.5, 14.6], abs=0.1)
    rep = tq.torque_check(swing15, p)
    assert not rep.feasible
    w = rep.worst
    assert w.joint == "R2" and w.worst_setting == "rail" and 0 < w.worst_t_s < 1.5
    assert w.worst_required_nm > 2 * p.servo.stall_torque_nm
    assert "INFEASIBLE: joint R2" in rep.verdict() and "N m" in rep.verdict()


def test_push_is_feasible_far_under_stall(p):
    rep = tq.torque_check(man.generate(man.preset("push")), p)
    assert rep.feasible
    assert max(j.peak_torque_nm for j in rep.joints) < 0.1 * p.servo.stall_torque_nm
    # the tip leaves the rail during the push (the contact can only push)
    assert 0.17 < rep.separation_s["rail"] < 2.0


def test_free_torques_drive_the_model_along_the_plan(p, swing15):
    """Forward check of the inverse dynamics: with the torques as feedforward, a stiff
    feedback loop on the free model (no servo model) has almost nothing left to do, and
    the system's CoM stays where it was (no external force)."""
    r = tq.inverse_dynamics(swing15, "free", p, dt_s=0.001, resolution_counts=0)
    t, q, qd, qdd, _ = tq.planned_motion(swing15, 0.001, 0)
    m = build_model("free", [0, 0, 0], p)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.actuator_gainprm[:] = 0
    m.actuator_biasprm[:] = 0
    d = mujoco.MjData(m)
    dof = [m.joint(j.name).dofadr[0] for j in p.joints]
    qa = [m.joint(j.name).qposadr[0] for j in p.joints]
    mujoco.mj_forward(m, d)
    com0 = d.subtree_com[0].copy()
    fb_peak = 0.0
    for k in range(len(t) - 1):
        fb = 20.0 * (q[k] - d.qpos[qa]) + 0.5 * (qd[k] - d.qvel[dof])
        fb_peak = max(fb_peak, float(np.max(np.abs(fb))))
        d.qfrc_applied[:] = 0
        d.qfrc_applied[dof] = 0.5 * (r["tau"][k] + r["tau"][k + 1]) + fb
        mujoco.mj_step(m, d)
    ff_peak = float(np.max(np.abs(r["tau"])))
    assert ff_peak > 1.0 and fb_peak < 0.03 * ff_peak
    assert np.max(np.abs(d.qpos[qa] - q[-1])) < math.radians(0.05)
    assert np.linalg.norm(d.subtree_com[0] - com0) < 1e-4


def test_gen_fits_the_swing_preset_and_the_file_carries_the_verdict(tmp_path, capsys):
    out = tmp_path / "swing.ptj"
    assert gen_traj.main(["--preset", "swing", "-o", str(out)]) == 0
    so = capsys.readouterr().out
    assert "retimed for the servos: 1.500 s ->" in so and "FEASIBLE" in so
    t = trj.read(str(out))
    assert t.duration_ms > 1500
    line = [c for c in t.comments if c.startswith("torque-check")]
    assert len(line) == 1 and line[0].startswith("torque-check ok worst R")
    assert "crc %08x" % tq.waypoint_crc(t) in line[0]
    rep = tq.torque_check(t)
    assert rep.feasible and rep.worst.worst_fraction <= gen_traj.TORQUE_FIT_DEFAULT + 1e-9
    # the check reads the line back; an edited waypoint no longer matches it
    assert gen_traj.main(["check", str(out)]) == 0
    assert "line matches its waypoints" in capsys.readouterr().out
    text = out.read_text().splitlines()
    k = next(i for i, s in enumerate(text) if s.strip().startswith("0 ") or s.split()[:1] == ["0"])
    fields = text[k + 1].split()
    fields[1] = str(int(fields[1]) + 1)
    text[k + 1] = " ".join(fields)
    out.write_text("\n".join(text) + "\n")
    gen_traj.main(["check", str(out)])
    assert "is not for these waypoints" in capsys.readouterr().out


def test_gen_no_fit_refuses_the_infeasible_swing_naming_joint_time_and_torques(tmp_path, capsys):
    out = tmp_path / "swing.ptj"
    assert gen_traj.main(["--preset", "swing", "--no-fit", "-o", str(out)]) == 1
    so = capsys.readouterr().out
    assert not out.exists()
    assert "torque: R2 needs 5.30 N m at t = 0.325 s" in so and "the servo gives" in so
    assert "INFEASIBLE: joint R2 at t = " in so


def test_check_json_has_the_per_joint_report(tmp_path, capsys, swing15):
    f = tmp_path / "s.ptj"
    f.write_text(trj.write_ptrj(swing15))
    assert gen_traj.main(["check", str(f), "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["torque"]["feasible"] is False
    assert [j["joint"] for j in d["torque"]["joints"]] == ["R0", "R1", "R2"]
    for j in d["torque"]["joints"]:
        assert j["peak_torque_nm"] > 0 and j["peak_speed_rad_s"] > 0 and j["margin"] < 0
    assert "torque" in {v["check"] for v in d["violations"]}
    # step runs are the servo's own profile: not checked, said so
    assert gen_traj.main(["check", str(f), "--for", "step", "--no-torque"]) == 0
    capsys.readouterr()


def test_explicit_fit_fraction(tmp_path, capsys):
    out = tmp_path / "s.ptj"
    assert gen_traj.main(["--preset", "swing", "--fit-torque", "0.7", "-o", str(out)]) == 0
    capsys.readouterr()
    t = trj.read(str(out))
    f = tq.torque_check(t).worst.worst_fraction
    assert 0.6 < f <= 0.7
    assert gen_traj.main(["--preset", "swing", "--fit-torque", "0", "-o", str(out)]) == 2
    assert "fraction" in capsys.readouterr().err


def test_predict_warns_when_the_servo_saturates(tmp_path, capsys, swing15):
    f = tmp_path / "s.ptj"
    f.write_text(trj.write_ptrj(swing15))
    assert predict.main([str(f), "--scenario", "rail", "--coast", "0.5"]) == 0
    so = capsys.readouterr().out
    assert "WARNING: servo R2 at its torque limit for" in so
    assert predict.main([str(f), "--scenario", "rail", "--coast", "0.5", "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["saturation"]["R2"]["s"] > 0.5 and "torque limit" in cap.err


def test_torque_settings_flag(tmp_path, capsys):
    """A swing in free space (nothing held on a rail) needs far less than on a rail."""
    out = tmp_path / "s.ptj"
    assert gen_traj.main(["--preset", "swing", "--torque-settings", "free", "-o", str(out)]) == 0
    so = capsys.readouterr().out
    assert "settings free;" in so
    free_s = trj.read(str(out)).duration_ms
    assert gen_traj.main(["--preset", "swing", "-o", str(out)]) == 0
    capsys.readouterr()
    assert free_s < trj.read(str(out)).duration_ms
    assert gen_traj.main(["--preset", "swing", "--torque-settings", "moon"]) == 2
    assert "expected free, rail or free,rail" in capsys.readouterr().err


def test_the_device_accepts_a_file_with_the_verdict_line(tmp_path, capsys):
    """The verdict travels as a comment the firmware's own parser takes (run_check)."""
    from test_gen_cli import device_accepts
    out = tmp_path / "swing.ptj"
    assert gen_traj.main(["--preset", "swing", "-o", str(out)]) == 0
    capsys.readouterr()
    assert "# torque-check ok" in out.read_text()
    assert device_accepts(out, "smooth")


def _short(end_ms):
    z = tq.units.JOINT_ZERO
    return trj.Trajectory(t_ms=[0, 15, end_ms], counts=[[z, z, z, 1000], [z + 5, z - 5, z + 3, 1000],
                                                        [z + 6, z - 12, z + 10, 1000]])


def test_planned_motion_smooths_from_eight_samples_on():
    """Under 8 samples (30 ms at 5 ms) the plan is the PCHIP curve itself; from 8 (35 ms) the smoothed fit."""
    for end_ms, n, smoothed in ((30, 7, False), (35, 8, True)):
        traj = _short(end_ms)
        t, q, qd, qdd, _ = tq.planned_motion(traj, tq.DT_S, 1.0)
        t0, q0, qd0, qdd0, _ = tq.planned_motion(traj, tq.DT_S, 0)
        assert len(t) == len(t0) == n
        assert t == pytest.approx(np.arange(n) * tq.DT_S)
        off = np.abs(q - q0).max() / tq.RAD_PER_COUNT
        if smoothed:
            assert 0.01 < off <= 1.0                        # moved off the curve, within one count
            assert np.abs(qd - qd0).max() > 0.01 * np.abs(qd0).max()
        else:
            assert off == 0.0 and np.array_equal(qd, qd0) and np.array_equal(qdd, qdd0)


def test_planned_motion_keeps_within_one_count_of_the_curve(swing15):
    """The smoothed swing stays within RESOLUTION_COUNTS (one count, in rad) of its PCHIP curve."""
    t, q, _, qdd, _ = tq.planned_motion(swing15)
    _, q0, _, qdd0, _ = tq.planned_motion(swing15, tq.DT_S, 0)
    assert len(t) == 301
    off = np.abs(q - q0).max(axis=0) / tq.RAD_PER_COUNT
    assert np.all(off <= 1.0) and np.all(off > 0.5)
    # and it is smoother: well under the exact curve's peak acceleration
    assert np.all(np.abs(qdd).max(axis=0) < 0.5 * np.abs(qdd0).max(axis=0))


def test_planned_motion_of_a_zigzag_keeps_within_one_count_of_the_curve():
    """R0 and R1 turning back at every waypoint (no single quintic fits): still within one count."""
    z = tq.units.JOINT_ZERO
    zig = trj.Trajectory(t_ms=[200 * k for k in range(6)],
                         counts=[[z + 40 * (k % 2), z - 30 * (k % 2), z + 20 * k, 1000] for k in range(6)])
    t, q, _, _, _ = tq.planned_motion(zig)
    _, q0, _, _, _ = tq.planned_motion(zig, tq.DT_S, 0)
    assert len(t) == 201
    off = np.abs(q - q0).max(axis=0) / tq.RAD_PER_COUNT
    assert np.all(off <= 1.0) and np.all(off > 0.1)


def _fake_torque_check(calls, a):
    """torque_check of a motion whose worst share of the curve is a / k^2 at time scale k."""
    import types

    def check(traj, params=None, settings=tq.SETTINGS):
        calls.append(traj)
        return types.SimpleNamespace(worst=types.SimpleNamespace(worst_fraction=a / (traj * traj)))
    return check


def test_fit_scale_gives_up_at_twenty_times_as_long_by_default(monkeypatch, p):
    """The default max_scale is 20: a motion needing 20.5 times is refused, naming 20."""
    calls = []
    monkeypatch.setattr(tq, "torque_check", _fake_torque_check(calls, 0.5 * 20.5 ** 2))
    with pytest.raises(ValueError) as e:
        tq.fit_scale(lambda k: k, 0.5, params=p)
    assert str(e.value) == ("no timing up to 20 times as long keeps every joint under 50 % of the servo's "
                            "curve (53 % at 20 times)")
    assert calls == [1.0, 20.0]
    # given room to 21 times, the same motion fits just above 20.5 times
    k, rep = tq.fit_scale(lambda k: k, 0.5, params=p, max_scale=21.0)
    assert 20.5 <= k <= 20.5 * 1.02
    assert rep.worst.worst_fraction <= 0.5
