"""The dynamics model and predict.py: parameters, TORO reproduction, physics
checks of the MuJoCo scenarios, contact release, JSON shape, bad input.

Coasts are short where the physics allows (a coast adds nothing new after the
bodies separate), so the whole file stays within a few tens of seconds."""
import json
import math
import os

import numpy as np
import pytest

import gen_traj
import predict
from perseus import trajectory as trj
from perseus.errors import FileFormatError
from perseus.dynamics import params as dparams
from perseus.dynamics.model import build_model
from perseus.dynamics.runlog import read_runlog, write_runlog
from perseus.dynamics.scenarios import predict as run_predict, toro_result
from perseus.dynamics.simulate import Drive, simulate
from perseus.dynamics.synth import simulated_run
from perseus.dynamics.toro import NDOF, ToroModel, ToroOptions

PHASE_KEYS = ["name", "dt_s", "v1_dx_m", "v1_dy_m", "v1_rot_deg", "v2_dx_m", "v2_dy_m", "com_dx_m", "com_dy_m",
              "joints_end_deg"]


@pytest.fixture(scope="module")
def push_path(tmp_path_factory):
    """The push preset as gen_traj.py writes it."""
    path = tmp_path_factory.mktemp("push") / "push.ptj"
    assert gen_traj.main(["--preset", "push", "-o", str(path)]) == 0
    return str(path)


@pytest.fixture(scope="module")
def push(push_path):
    return trj.read(push_path)


@pytest.fixture(scope="module")
def params():
    return dparams.load_params()


# --- the parameter file -------------------------------------------------------------

def test_params_every_number_has_a_source(params):
    raw = json.load(open(dparams.DEFAULT_PATH))

    def walk(node, path):
        if isinstance(node, dict) and "value" in node:
            assert node.get("source", "").strip(), path
            assert params.source(path) == node["source"]
        elif isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else k)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}.{i}")
    walk({k: v for k, v in raw.items() if k not in ("schema", "about", "conventions")}, "")
    assert params.base.mass_kg == 10.18 and params.arm.links[2].length_m == 0.2
    assert params.toro.l3_m == pytest.approx(0.2 + 0.27 / 2)


def test_params_number_without_source_is_refused(tmp_path):
    raw = json.load(open(dparams.DEFAULT_PATH))
    del raw["base"]["mass_kg"]["source"]
    bad = tmp_path / "p.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(FileFormatError, match="base.mass_kg: a number without a 'source'"):
        dparams.load_params(str(bad))
    raw = json.load(open(dparams.DEFAULT_PATH))
    raw["arm"]["links"][1]["mass_kg"]["value"] = -1
    bad.write_text(json.dumps(raw))
    with pytest.raises(FileFormatError, match=r"arm.links.1.mass_kg must be > 0"):
        dparams.load_params(str(bad))


def test_model_is_built_at_the_start_pose(params):
    import mujoco
    m = build_model("rail", [45, -90, 45], params)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    tip = d.site_xpos[m.site("tip").id]
    # compass FK: 0.135 + 0.04 + 0.1 cos45 + 0.1 cos45 + 0.2 along +y, x = 0
    assert tip[0] == pytest.approx(0.0, abs=1e-9)
    assert tip[1] == pytest.approx(0.135 + 0.04 + 0.2 * math.cos(math.pi / 4) + 0.2, abs=1e-9)
    assert np.degrees(d.qpos[3:6]) == pytest.approx([45, -90, 45])
    floating = [b for b in range(m.nbody) if m.body_jntnum[b] > 0]
    assert sum(m.body_mass[floating]) == pytest.approx(10.18 + 3 * 0.14)


# --- toro ----------------------------------------------------------------------------

def test_toro_reproduces_table7():
    r = toro_result()
    act, coast = r.phases
    # Table 7: actuation CoM 0.062 / 0.016, coast 0.168 / 0.008, total 0.230 / 0.024 m
    assert act["com_dx_m"] == pytest.approx(0.062, rel=0.05)
    assert act["com_dy_m"] == pytest.approx(0.016, rel=0.05)
    assert coast["com_dx_m"] == pytest.approx(0.168, rel=0.05)
    assert r.total["com_dx_m"] == pytest.approx(0.230, rel=0.05)
    assert act["dt_s"] == 2.0 and coast["dt_s"] == 18.0
    # the coast's 0.008 m is the base's Y motion (the CoM's is -0.022): see docs/dynamics.md
    assert abs(coast["v1_dy_m"]) == pytest.approx(0.008, rel=0.05)
    assert abs(act["com_dy_m"]) + abs(coast["v1_dy_m"]) == pytest.approx(0.024, rel=0.05)
    # final joint angles 4.47, 13.1, 9.72 deg: magnitudes within 12 %, opposite sign (see docs)
    for got, want in zip(act["joints_end_deg"], (4.47, 13.1, 9.72)):
        assert got < 0
        assert abs(got) == pytest.approx(want, rel=0.12)
    assert coast["joints_end_deg"] == pytest.approx([0, 0, 0], abs=1e-9)


def test_toro_as_printed_cannot_give_table7():
    # Appendix E literally (0.75 N m on every joint, Table 3's rates): the joints spin
    o = ToroOptions.as_printed()
    o.coast_s, o.rtol, o.atol = 0.0, 1e-7, 1e-9
    act = toro_result(0.0, options=o).phases[0]
    assert max(abs(x) for x in act["joints_end_deg"]) > 360
    assert act["com_dx_m"] == pytest.approx(0.125, rel=0.02)   # twice Table 7's 0.062


def test_toro_equations_conserve_momentum_and_energy(params):
    for kin in ("thesis", "consistent"):
        m = ToroModel(params, kin)
        q0 = np.zeros(NDOF)
        qd0 = np.zeros(NDOF)
        q0[3:] = params.toro.q0_rad
        qd0[3:] = params.toro.qd0_rad_s
        t, q, qd = m.integrate(q0, qd0, 1.0, np.zeros(NDOF), samples=5)
        e = [m.energy(a, b) for a, b in zip(q, qd)]
        p = [m.momentum(a, b) for a, b in zip(q, qd)]
        assert np.ptp(e) < 1e-7 * e[0]
        assert np.abs(np.array(p) - p[0]).max() < 1e-9
        # the CoM moves at the constant momentum / mass
        assert m.com(q[-1]) - m.com(q[0]) == pytest.approx(p[0] / m.mass * 1.0, abs=1e-9)


def test_toro_mass_matrix_matches_appendix_d_entries(params):
    # Appendix D prints, e.g., H[6,6] = m3 l3^2/4 + ic3 and H[1,1] = m0+m1+m2+m3
    m = ToroModel(params, "thesis")
    tp = params.toro
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    H = m.mass_matrix(q)
    assert H[5, 5] == pytest.approx(tp.m3_kg * tp.l3_m ** 2 / 4 + tp.ic3_kgm2)
    assert H[0, 0] == pytest.approx(tp.m0_kg + tp.m1_kg + tp.m2_kg + tp.m3_kg)
    assert H[0, 1] == 0
    # #19 of Appendix D: H[2,6] = -l3 m3 sin(q3+q5+q6)/2 (x row, q6 column)
    assert H[0, 5] == pytest.approx(-tp.l3_m * tp.m3_kg * math.sin(q[2] + q[4] + q[5]) / 2)
    # H[5,5] (q5) = ic2 + ic3 + ...: link 2 and link 3 both turn with q5
    H2 = m.mass_matrix(np.zeros(NDOF))
    assert H2 == pytest.approx(H2.T)
    assert np.all(np.linalg.eigvalsh(H) > 0)


# --- MuJoCo scenarios: physics checks -------------------------------------------------

def test_free_centre_of_mass_stays_put(push):
    r = simulate(Drive.from_trajectory(push, "smooth"), "free", 1.0)
    drift = np.abs(r.com - r.com[0]).max()
    assert drift < 1e-6
    # the two FSS move apart, with equal and opposite momentum changes
    p = dparams.load_params()
    dy1, dy2 = r.total["v1_dy_m"], r.total["v2_dy_m"]
    assert dy1 < -0.02 and dy2 > 0.02
    assert dy2 - dy1 == pytest.approx(0.0586, abs=0.002)   # the tip's 5.9 cm extension
    assert r.phases[0]["joints_end_deg"] == pytest.approx([0, 0, 0], abs=0.1)


def test_free_work_energy_balance(params):
    """Kinetic energy = the work of the servo torques and joint limits, nothing hidden.

    (Measured step by step with semi-implicit Euler, whose step this sum matches.)"""
    import mujoco
    from perseus.dynamics.model import build_mjcf
    xml = build_mjcf("free", [40, -80, 40], params).replace('integrator="RK4"', 'integrator="Euler"')
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    work = 0.0
    for k in range(800):
        d.ctrl[:] = np.radians([40, -80, 40]) + np.radians(20) * math.sin(math.pi * k / 800) * np.array([-1, 2, -1])
        mujoco.mj_forward(m, d)
        v0 = d.qvel.copy()
        f = (d.qfrc_actuator + d.qfrc_constraint + d.qfrc_passive).copy()
        mujoco.mj_step(m, d)
        work += m.opt.timestep * f @ (0.5 * (v0 + d.qvel))
    mujoco.mj_forward(m, d)
    ke = d.energy[1]
    assert ke > 1e-4
    assert ke == pytest.approx(work, rel=0.02)


def test_floating_fss_conserves_the_two_body_centre_of_mass(push):
    r = simulate(Drive.from_trajectory(push, "smooth"), "floating-fss", 2.0)
    assert np.abs(r.com - r.com[0]).max() < 1e-4
    # V2 is the second FSS's pose in the world (pictures need it), flush with the gripper at the start
    assert r.v2[0] == pytest.approx([0.0, 0.135 + 0.04 + 0.2 * math.cos(math.pi / 4) + 0.2 + 0.135, 0.0], abs=1e-6)
    p = dparams.load_params()
    m1 = p.base.mass_kg + sum(x.mass_kg for x in p.arm.links)
    assert r.total["v1_dy_m"] < -0.05 and r.total["v2_dy_m"] > 0.05
    # after separation both coast: the second FSS keeps a constant velocity
    k = r.t > r.actuation_end_s + 0.5
    vy = np.gradient(r.v2[k, 1], r.t[k])
    assert np.ptp(vy) < 1e-3 * abs(vy.mean()) + 1e-6
    # nearly equal masses: nearly equal and opposite displacements
    assert -r.total["v1_dy_m"] * m1 / (p.fss2.mass_kg * r.total["v2_dy_m"]) == pytest.approx(1.0, abs=0.05)


def test_rail_contact_releases_when_the_gripper_opens(push, params):
    r = simulate(Drive.from_trajectory(push, "smooth"), "rail", 1.0)
    # the gripper goal goes below release_deg (45 deg, count 513) at this control cycle
    t = np.arange(0, 2.0, 0.01)
    grip = push.commanded(t * 1000)[:, 3]
    t_open = t[np.argmax(grip < 513)]
    assert r.release_s == pytest.approx(t_open, abs=0.011)
    assert r.release_s <= r.contact_lost_s < r.actuation_end_s
    # the FSS was pushed away from the rail and coasts freely after the contact is lost
    assert r.total["v1_dy_m"] < -0.1
    k = r.t > r.contact_lost_s + 0.05
    vy = np.gradient(r.v1[k, 1], r.t[k])
    assert np.all(vy < -0.03)


def test_rail_with_the_gripper_kept_closed_holds_the_fss(push, tmp_path):
    closed = trj.Trajectory(t_ms=list(push.t_ms), counts=[row[:3] + [1025] for row in push.counts])
    r = simulate(Drive.from_trajectory(closed, "smooth"), "rail", 0.5)
    assert r.release_s is None
    # held by the rail: the FSS moves back by the tip's extension, then stays (no coast)
    assert r.phases[0]["v1_dy_m"] == pytest.approx(-0.0586, abs=0.003)
    assert abs(r.phases[1]["v1_dy_m"]) < 1e-3


def test_static_fss_barely_moves_the_resting_fss(push):
    r = simulate(Drive.from_trajectory(push, "smooth"), "static-fss", 0.5)
    assert abs(r.total["v2_dy_m"]) < 2e-3
    assert r.total["v1_dy_m"] < -0.1


def test_step_mode_shakes_the_base_more_than_smooth(push):
    smooth = simulate(Drive.from_trajectory(push, "smooth"), "rail", 0.0)
    step = simulate(Drive.from_trajectory(push, "step"), "rail", 0.0)
    assert step.actuation_end_s < smooth.actuation_end_s
    assert step.peaks["ang_jerk_rad_s3"] > 3 * smooth.peaks["ang_jerk_rad_s3"]
    assert step.peaks["ang_acc_rad_s2"] > 2 * smooth.peaks["ang_acc_rad_s2"]


def test_from_log_follows_what_the_arm_did(push, tmp_path):
    res, log_path, cap = simulated_run(push, "rail", 0.5, str(tmp_path), sent=True)
    log = read_runlog(log_path)            # the 13-column log with `sent`
    r = run_predict("rail", runlog=log, coast_s=0.5)
    assert r.total["v1_dy_m"] == pytest.approx(res.total["v1_dy_m"], rel=0.05)


# --- predict.py -----------------------------------------------------------------------

def run_cli(capsys, *args):
    rc = predict.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_shape(capsys, push_path):
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--coast", "0.5", "--json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    obj = json.loads(lines[0])
    assert list(obj) == ["scenario", "assumptions", "phases", "total", "saturation", "series"]
    assert any("servo" in a for a in obj["assumptions"])
    assert obj["scenario"] == "rail"
    assert [p["name"] for p in obj["phases"]] == ["actuation", "coast"]
    for p in obj["phases"]:
        assert list(p) == PHASE_KEYS
        assert p["v2_dx_m"] is None and p["v2_dy_m"] is None
        assert len(p["joints_end_deg"]) == 3
        assert all(isinstance(p[k], float) for k in PHASE_KEYS[1:5] + PHASE_KEYS[7:9])
    assert list(obj["total"]) == PHASE_KEYS[:-1]
    assert obj["total"]["dt_s"] == pytest.approx(2.5)
    rc, out, err = run_cli(capsys, push_path, "--scenario", "floating-fss", "--coast", "0", "--json")
    obj = json.loads(out)
    assert [p["name"] for p in obj["phases"]] == ["actuation"]
    assert isinstance(obj["phases"][0]["v2_dy_m"], float)


def test_json_carries_the_fss_motion_as_a_time_series(capsys, push_path):
    """Issue 24 §5: predict.py --json had three poses; a viewer and a comparison with a
    capture need the motion. 50 Hz, the simulation's own samples, ending where the
    total says."""
    rc, out, err = run_cli(capsys, push_path, "--scenario", "floating-fss", "--coast", "0.5", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    s = obj["series"]
    assert s["rate_hz"] == 50.0
    n = len(s["t_s"])
    assert n >= int(2.5 * 50), n                       # 2 s push + 0.5 s coast
    assert all(b > a for a, b in zip(s["t_s"], s["t_s"][1:]))
    assert len(s["v1"]) == n and len(s["v2"]) == n and all(len(p) == 3 for p in s["v1"])
    dx = s["v1"][-1][0] - s["v1"][0][0]
    assert dx == pytest.approx(obj["total"]["v1_dx_m"], abs=1e-5)
    assert max(abs(p[0] - s["v1"][0][0]) for p in s["v1"]) > 0      # it moves


def test_text_output_plot_and_animation(capsys, push_path, tmp_path):
    png, gif = tmp_path / "p.png", tmp_path / "a.gif"
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--coast", "1", "--plot", png, "--animate", gif)
    assert rc == 0, err
    assert "total" in out and "angular jerk" in out and "released the rail" in out
    from PIL import Image
    assert Image.open(png).size[0] > 300
    im = Image.open(gif)
    assert im.n_frames > 10


def test_toro_scenario_cli(capsys, push_path):
    rc, out, err = run_cli(capsys, push_path, "--scenario", "toro", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    assert obj["phases"][0]["com_dx_m"] == pytest.approx(0.062, rel=0.05)
    # the reading that reproduces Table 7 is said, in --json and in the text (issue 22 §2)
    said = " | ".join(obj["assumptions"])
    assert "0.5 times Table 3" in said and "torques none" in said and "coast restarted" in said
    rc, out, err = run_cli(capsys, push_path, "--scenario", "toro")
    assert "Table 3 initial state" not in out and "0.5 times Table 3's" in out and "coast restarted" in out


def test_bad_input_not_a_trajectory(capsys, tmp_path):
    bad = tmp_path / "notes.txt"
    bad.write_text("shopping list\nmilk\n")
    rc, out, err = run_cli(capsys, bad, "--scenario", "free")
    assert rc == 2 and out == ""
    assert "notes.txt:1" in err and "PTRJ" in err


def test_bad_input_unknown_scenario(capsys, push_path):
    with pytest.raises(SystemExit) as e:
        predict.main([push_path, "--scenario", "moon"])
    assert e.value.code == 2
    assert "invalid choice: 'moon'" in capsys.readouterr().err


def test_bad_input_log_with_gaps(capsys, push_path, tmp_path):
    t = np.arange(0, 2000, 10.0)
    t = np.concatenate([t[:50], t[80:]])          # 300 ms missing
    goal = np.tile([2560, 1024, 2560, 1025], (len(t), 1))
    log = tmp_path / "gappy.csv"
    write_runlog(str(log), t, goal, goal)
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--from-log", log)
    assert rc == 2
    # the one strict reader's error (as export_run.py gives it), with file and line
    assert "gap: cycle 49 is followed by 80 (30 samples missing)" in err and "gappy.csv:53:" in err


def test_bad_input_not_a_run_log_and_bad_coast(capsys, push_path):
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--from-log", push_path)
    assert rc == 2 and "not a PERSEUS run log" in err
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--coast", "-1")
    assert rc == 2 and "--coast" in err
    rc, out, err = run_cli(capsys, push_path, "--scenario", "rail", "--animate", "x.avi")
    assert rc == 2 and ".gif or .mp4" in err


def test_runlog_takes_the_trajectory_phase_of_a_device_log(tmp_path):
    """Approach (1) and hold (4) samples around it, a trailing `sent` column."""
    log = tmp_path / "dev.csv"
    rows = ["# PERSEUS run log R00001: trajectory PUSH, mode smooth",
            "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health,sent"]
    rows += ["%d,%d,1,2048,2048,2048,1,2048,2048,2048,1,15,1" % (10 * k, k) for k in range(5)]
    rows += ["%d,%d,2,%d,2048,2048,1,%d,2048,2048,1,15,1" % (10 * k, 5 + k, 2048 + k, 2047 + k) for k in range(50)]
    rows += ["%d,%d,4,2097,2048,2048,1,2097,2048,2048,1,15,1" % (10 * k, 55 + k) for k in range(3)]
    rows += ["# end: 58 samples, 0 dropped, 0 write errors"]
    log.write_text("\n".join(rows) + "\n")
    r = read_runlog(str(log))
    assert len(r.t_s) == 50 and r.t_s[0] == 0.0 and r.duration_s == pytest.approx(0.49)
    assert r.present[0, 0] == 2047 and r.goal[-1, 0] == 2097
    assert r.complete and r.mode == "smooth"


def test_make_sim_addition(push, tmp_path):
    from perseus.dynamics.simhook import fss_summary
    import re
    res, log_path, cap = simulated_run(push, "rail", 0.5, str(tmp_path))
    text, gif, wall = fss_summary(log_path, str(tmp_path), coast_s=1.0, band_runs=4)
    m = re.match(r", FSS \(rail\): ΔX ([-+]\d+\.\d+) m, rotation ([-+]\d+\.\d)° \(ΔY ([-+]\d+\.\d+) m", text)
    assert m, text
    # the band of the assumed numbers on the same line (issue 22 §3)
    b = re.search(r", band over 4 runs: ΔY \[([-+]\d+\.\d+), ([-+]\d+\.\d+)\] m, rotation \[([-+]\d+\.\d), "
                  r"([-+]\d+\.\d)\]°", text)
    assert b, text
    assert float(b.group(1)) <= float(m.group(3)) <= float(b.group(2))
    assert float(m.group(3)) == pytest.approx(res.phases[0]["v1_dy_m"] + 1.0 * -0.07, abs=0.03)
    assert os.path.getsize(gif) > 1000 and os.path.exists(os.path.join(str(tmp_path), "fss_rail.png"))
    # a broken log does not break `make sim`: the addition says what failed
    bad = tmp_path / "bad.csv"
    bad.write_text("nothing\n")
    text, gif, wall = fss_summary(str(bad), str(tmp_path), coast_s=1.0)
    assert "prediction failed" in text and "not a PERSEUS run log" in text and gif is None


def test_legacy_trajectory_is_accepted(capsys, push, tmp_path):
    legacy = tmp_path / "push.txt"
    legacy.write_text(trj.write_legacy(push))
    rc, out, err = run_cli(capsys, legacy, "--scenario", "free", "--coast", "0", "--json")
    assert rc == 0, err
    act = json.loads(out)["phases"][0]
    assert act["dt_s"] == pytest.approx((push.n - 1) * 0.2)     # the device's 200 ms legacy spacing
    assert act["v2_dy_m"] - act["v1_dy_m"] == pytest.approx(0.0586, abs=0.002)


def test_base_peaks_have_no_edge_artefacts():
    """A base far from the origin moving at constant speed has no acceleration,
    also at the ends of the series (the moving average must not pad with zeros)."""
    from perseus.dynamics.simulate import base_peaks
    t = np.arange(0.0, 2.0, 0.001)
    v1 = np.stack([1.0 + 0.1 * t, -2.0 + 0.05 * t, 0.5 + 0.01 * t], axis=1)
    p = base_peaks(t, v1, 2.0)
    assert p["lin_acc_m_s2"] < 1e-6 and p["ang_acc_rad_s2"] < 1e-6
    assert p["ang_jerk_rad_s3"] < 1e-3


def test_toro_variants_report_prints_table7_as_published():
    """The report's first row is the thesis' Table 7 (R2 final 13.1 deg), as docs/dynamics.md shows it."""
    from perseus.dynamics import toro
    lines = toro.variants_report().split("\n")
    assert lines[0] == ("run                                                   aCoM dX  aCoM dY  cCoM dX cBase dY  "
                        "cCoM dY     R1_f     R2_f     R3_f")
    assert lines[1] == ("published (Table 7)                                    0.0620   0.0160   0.1680   0.0080  "
                        "      -     4.47    13.10     9.72")
    assert len(lines) == 6
