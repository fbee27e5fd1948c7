"""Issue 24 §6: one description of the arm (the URDF and the MuJoCo model from
one builder) and one run-log reader (strict, clear errors) for every tool."""
import math

import mujoco
import numpy as np
import pytest

from perseus import urdf
from perseus.dynamics import bodies
from perseus.dynamics.model import SCENARIOS, build_model
from perseus.dynamics.params import load_params, with_values


def _urdf_in_mujoco():
    # keep the fixed links as bodies (MuJoCo's URDF import fuses them by default)
    text = urdf.urdf_text().replace('<robot name="perseus_arm">',
                                    '<robot name="perseus_arm"><mujoco><compiler fusestatic="false"/></mujoco>')
    return mujoco.MjModel.from_xml_string(text)


def test_urdf_keeps_the_triangle_inequality_and_loads_in_mujoco():
    for b in bodies.chain():
        ixx, iyy, izz = b.inertia
        assert izz <= ixx + iyy and ixx <= iyy + izz and iyy <= ixx + izz, b.frame
    # MuJoCo refuses a URDF that breaks it: the URDF as written must load unchanged
    mujoco.MjModel.from_xml_string(urdf.urdf_text())


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_urdf_masses_and_inertias_equal_the_model(scenario):
    u = _urdf_in_mujoco()
    m = build_model(scenario, [10.0, -20.0, 30.0])
    for b in bodies.chain():
        ub, mb = u.body(b.frame), m.body(b.name)
        assert ub.mass[0] == pytest.approx(mb.mass[0], rel=1e-12), b.frame
        assert np.sort(ub.inertia) == pytest.approx(np.sort(mb.inertia), rel=1e-9), b.frame
        assert ub.ipos == pytest.approx(mb.ipos, abs=1e-12), b.frame
        if b.parent is not None:           # where its joint sits on the parent
            assert ub.pos == pytest.approx(mb.pos, abs=1e-12), b.frame
    p = load_params()
    assert u.body("base").mass[0] == p.base.mass_kg
    assert u.body("link3").inertia.max() == pytest.approx(p.arm.links[2].inertia_kgm2)



def test_the_urdf_arm_weighs_the_links_plus_the_gripper_token_at_the_tip():
    # at zero angles every frame lies along +y: link i's joint at the mount offset plus the
    # lengths before it, its centre of mass com_offset further; the gripper's token mass sits
    # at the tip, on the horn's axis (it must not move the arm's centre of mass elsewhere)
    p = load_params()
    u = _urdf_in_mujoco()
    d = mujoco.MjData(u)
    mujoco.mj_forward(u, d)
    y, mass, moment = p.base.mount_offset_m + p.arm.root_offset_m, 0.0, 0.0
    for link in p.arm.links:
        mass += link.mass_kg
        moment += link.mass_kg * (y + link.com_offset_m)
        y += link.length_m
    mass += bodies.GRIP_TOKEN_MASS_KG
    moment += bodies.GRIP_TOKEN_MASS_KG * y
    arm = u.body("link1").id
    assert d.subtree_com[arm] == pytest.approx([0.0, moment / mass, 0.0], abs=1e-12)
    assert u.body_subtreemass[arm] == pytest.approx(mass, rel=1e-12)


def test_the_urdf_gripper_turns_about_the_last_links_axis_as_tf_says():
    # GRIP turns the gripper frame about link3's +y (bodies.gripper_joint), and the /tf
    # rotation the exporter and the live server send for it (urdf.frame_rotations) is that turn
    u = _urdf_in_mujoco()
    j = u.joint("GRIP")
    assert list(u.jnt_axis[j.id]) == [0.0, 1.0, 0.0]
    d = mujoco.MjData(u)
    th = 0.7
    d.qpos[u.jnt_qposadr[j.id]] = th
    mujoco.mj_kinematics(u, d)
    rel = np.empty(4)
    mujoco.mju_negQuat(rel, d.xquat[u.body("link3").id])
    mujoco.mju_mulQuat(rel, rel, d.xquat[u.body("gripper").id])
    x, y, z, w = urdf.frame_rotations([0.0, 0.0, 0.0, th])[3]
    assert list(rel) == pytest.approx([math.cos(th / 2), 0.0, math.sin(th / 2), 0.0], abs=1e-12)
    assert list(rel) == pytest.approx([w, x, y, z], abs=1e-12)


def test_a_urdf_of_other_parameters_has_their_gripper_tip_and_limits():
    # the gripper joint follows the parameters given, not params.json's
    p = with_values({"arm.links.2.length_m": 0.31, "gripper.closed_deg": 60.0})
    u = mujoco.MjModel.from_xml_string(urdf.urdf_text(p))
    assert list(u.body("gripper").pos) == pytest.approx([0.0, 0.31, 0.0], abs=1e-12)
    assert list(u.jnt_range[u.joint("GRIP").id]) == pytest.approx([0.0, math.radians(60.0)], abs=1e-12)


# --- one run-log reader --------------------------------------------------------------

def _log_with_gap(path):
    from perseus.dynamics.runlog import write_runlog
    t = np.arange(0, 1000, 10.0)
    t = np.concatenate([t[:40], t[43:]])                 # three samples lost
    goal = np.tile([2560, 1024, 2560, 1025], (len(t), 1))
    write_runlog(str(path), t, goal, goal)


def test_a_log_with_a_gap_is_refused_alike_by_export_and_predict(tmp_path, capsys):
    import export_run
    import predict
    from perseus import maneuver as man, trajectory as trj
    log = tmp_path / "R00001.CSV"
    _log_with_gap(log)
    traj = tmp_path / "push.ptj"
    traj.write_text(trj.write_ptrj(man.generate(man.preset("push"))))
    assert predict.main([str(traj), "--scenario", "rail", "--from-log", str(log), "--coast", "0"]) == 2
    e_predict = capsys.readouterr().err
    rc = export_run.main([str(log), "-o", str(tmp_path / "out.mcap")])
    e_export = capsys.readouterr().err
    assert rc != 0
    want = "R00001.CSV:43: gap: cycle 39 is followed by 43 (3 samples missing)"
    assert want in e_predict and want in e_export


def test_dynamics_reader_takes_the_strict_readers_time_line(tmp_path):
    """t_ms restarts at each phase: the trajectory phase's own time, from the one reader."""
    from perseus.dynamics.runlog import read_runlog
    log = tmp_path / "dev.csv"
    rows = ["# PERSEUS run log R00007: trajectory PUSH, mode step",
            "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health"]
    rows += ["%d,%d,1,2048,2048,2048,1,2048,2048,2048,1,15" % (10 * k, k) for k in range(3)]
    rows += ["%d,%d,3,2050,2048,2048,1,%d,2048,2048,1,15" % (10 * k, 3 + k, 2048 + k) for k in range(4)]
    log.write_text("\n".join(rows) + "\n")
    r = read_runlog(str(log))
    assert r.mode == "step" and not r.complete
    assert list(r.t_s) == pytest.approx([0.0, 0.01, 0.02, 0.03])
    # a column the device does not write is refused, not ignored
    log.write_text("\n".join([rows[0], rows[1] + ",extra"] + [x + ",0" for x in rows[2:]]) + "\n")
    from perseus.errors import FileFormatError
    with pytest.raises(FileFormatError, match="unknown column line"):
        read_runlog(str(log))
