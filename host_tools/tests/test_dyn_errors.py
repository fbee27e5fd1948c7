"""Issue 22 §2: the model's errors fixed (pad friction, the passive FSS's mass,
planar footprint friction, the release parameter, the thesis' 11-state step
push as an input, the time-step error of every figure)."""
import json
import math

import mujoco
import numpy as np
import pytest

import predict
from perseus import maneuver as man
from perseus.dynamics import measure
from perseus.dynamics import params as dparams
from perseus.dynamics.model import SQUARE_FRICTION_ARM, build_model
from perseus.dynamics.simulate import footprint_friction, footprint_points

PUSH_START = (45.0, -90.0, 45.0)


@pytest.fixture(scope="module")
def p():
    return dparams.load_params()


@pytest.mark.parametrize("scenario,other", [("rail", "rail"), ("floating-fss", "fss2_box")])
def test_pad_friction_is_the_parameter(p, scenario, other):
    """The contact between the pad and what it pushes uses params' 0.8, not MuJoCo's default 1."""
    m = build_model(scenario, PUSH_START, p)
    d = mujoco.MjData(m)
    d.qpos[m.joint("base_y").qposadr[0]] += 0.002        # press the pad into the other body
    mujoco.mj_forward(m, d)
    pad, geom = m.geom("pad").id, m.geom(other).id
    pairs = [d.contact[k] for k in range(d.ncon) if {d.contact[k].geom1, d.contact[k].geom2} == {pad, geom}]
    assert pairs, "no pad contact"
    assert pairs[0].friction[0] == pytest.approx(p.gripper.friction_mu)


def test_the_passive_fss_is_appendix_e_mass(p):
    assert p.fss2.mass_kg == pytest.approx(9.882)
    m = build_model("floating-fss", PUSH_START, p)
    assert m.body("fss2").mass[0] == pytest.approx(9.882)


def test_footprint_friction_is_planar():
    side, F = 0.27, 0.05
    pts = footprint_points(side)
    # sliding diagonally: the force is F against the motion, not F on each axis (sqrt 2 F)
    fx, fy, mz = footprint_friction(F, pts, 0.3, (0.05, 0.05), 0.0)
    assert math.hypot(fx, fy) == pytest.approx(F, rel=1e-6)
    assert fx == pytest.approx(fy) and fx < 0 and abs(mz) < 1e-9
    # spinning in place: no force, the torque of the footprint (mean lever 0.3826 side)
    fx, fy, mz = footprint_friction(F, pts, 0.0, (0.0, 0.0), 0.5)
    assert abs(fx) < 1e-9 and abs(fy) < 1e-9
    assert -mz == pytest.approx(F * SQUARE_FRICTION_ARM * side, rel=0.02)
    # sliding fast while turning slowly: the yaw friction is much smaller than in place
    _, _, mz_slide = footprint_friction(F, pts, 0.0, (0.1, 0.0), 0.05)
    assert abs(mz_slide) < 0.2 * abs(mz)


def test_no_per_axis_friction_on_the_air_bearings(tmp_path, p):
    raw = json.load(open(dparams.DEFAULT_PATH))
    raw["table"]["air_bearing_friction_n"]["value"] = 0.05
    f = tmp_path / "p.json"
    f.write_text(json.dumps(raw))
    q = dparams.load_params(str(f))
    m = build_model("floating-fss", PUSH_START, q)
    for j in ("base_x", "base_y", "base_yaw", "fss2_x", "fss2_y", "fss2_yaw"):
        assert m.dof_frictionloss[m.joint(j).dofadr[0]] == 0.0, j


def test_sliding_fss_decelerates_at_f_over_m(tmp_path):
    """A coasting push with footprint friction: the FSS slows at F/M (the planar force)."""
    from perseus.dynamics.scenarios import predict as run
    raw = json.load(open(dparams.DEFAULT_PATH))
    raw["table"]["air_bearing_friction_n"]["value"] = 0.05
    f = tmp_path / "p.json"
    f.write_text(json.dumps(raw))
    q = dparams.load_params(str(f))
    r = run("rail", traj=man.generate(man.preset("push")), coast_s=4.0, params=q)
    t, v1 = r.t, r.v1
    sel = t > r.actuation_end_s + 0.5
    speed = np.hypot(*np.gradient(v1[sel, :2], t[sel], axis=0).T)
    decel = -np.polyfit(t[sel], speed, 1)[0]
    mass = q.base.mass_kg + sum(link.mass_kg for link in q.arm.links)
    assert decel == pytest.approx(0.05 / mass, rel=0.1)


def test_push_release_parameter_is_gone_and_release_is_the_45_degree_rule(p):
    raw = json.load(open(dparams.DEFAULT_PATH))
    assert "push_release_s" not in raw["gripper"]
    assert p.gripper.release_deg == 45.0


def test_thesis_step_push_is_a_named_input(capsys):
    assert predict.main(["@thesis-push", "--scenario", "free", "--coast", "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert any("one waypoint at a time" in a for a in d["assumptions"])
    assert predict.main(["@thesis-push", "--scenario", "free", "--coast", "0"]) == 0
    out = capsys.readouterr().out
    assert "11 states" in out and "step mode" in out
    assert predict.main(["@nothing", "--scenario", "free"]) == 2
    assert "unknown named input @nothing" in capsys.readouterr().err


def test_timestep_check_reports_each_figure_error(capsys, tmp_path):
    from perseus import trajectory as trj
    f = tmp_path / "push.ptj"
    f.write_text(trj.write_ptrj(man.generate(man.preset("push"))))
    assert predict.main([str(f), "--scenario", "floating-fss", "--coast", "1", "--timestep-check", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    e = d["timestep_error"]
    assert e["timestep_ms"] == 1.0 and e["half_step_ms"] == 0.5
    assert set(e) >= {"v1_dx_m", "v1_dy_m", "v1_rot_deg", "com_dx_m", "com_dy_m"}
    assert all(v >= 0 for v in e.values())


def test_thesis_formula_gives_the_net_force_of_the_floating_runs():
    """The thesis' constant-acceleration reading of Table 6's CoM drift: 6.5-8.5 mN, the
    figure the parameter notes quote (not 40-70 mN, and not a per-body drag)."""
    m = 9.882 + 10.18 + 3 * 0.14
    f1 = measure.implied_force({"com_dx_m": 0.043, "com_dy_m": 0.055, "dt_s": 21.0}, m)
    f2 = measure.implied_force({"com_dx_m": 0.054, "com_dy_m": 0.024, "dt_s": 17.0}, m)
    assert min(f1, f2) == pytest.approx(0.0065, abs=2e-4) and max(f1, f2) == pytest.approx(0.0085, abs=2e-4)
    note = dparams.load_params().source("table.air_bearing_friction_n")
    assert "6.5-8.5 mN" in note and "fitted" in note
