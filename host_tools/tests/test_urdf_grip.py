"""Issue 24 §5: the gripper is a joint of the URDF (GRIP, the fourth actuator's
horn, 0 open .. 90 deg closed) and the JointStates of the live server and of the
MCAP export name exactly the URDF's moving joints, with /tf turning each one's
child frame, so Foxglove's 3D panel moves the gripper too."""
import base64
import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from perseus import units, urdf
from perseus.dynamics.params import load_params

COLS = "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health"


def moving_joints():
    """[(name, child link, axis)] of the URDF's non-fixed joints, in file order."""
    root = ET.fromstring(urdf.urdf_text())
    return [(j.get("name"), j.find("child").get("link"), tuple(float(v) for v in j.find("axis").get("xyz").split()))
            for j in root.iter("joint") if j.get("type") != "fixed"]


def test_the_urdf_in_mujoco_has_the_gripper_joint_grip():
    m = mujoco.MjModel.from_xml_string(urdf.urdf_text())
    j = m.joint("GRIP")
    assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
    # the range is the gripper's limits: the counts open 1 .. closed 1025 the host converts
    # (0 .. 90 deg), which are params.json's gripper open and closed angles
    lo, hi = (math.radians(units.gripper_count_to_deg(c)) for c in (units.GRIPPER_MIN, units.GRIPPER_MAX))
    assert (lo, hi) == pytest.approx((0.0, math.pi / 2), abs=1e-12)
    p = load_params()
    assert (lo, hi) == pytest.approx((math.radians(p.gripper.open_deg), math.radians(p.gripper.closed_deg)))
    assert m.jnt_limited[j.id] and list(m.jnt_range[j.id]) == pytest.approx([lo, hi], abs=1e-12)
    body = m.body("gripper")
    assert m.jnt_bodyid[j.id] == body.id and m.body_parentid[body.id] == m.body("link3").id
    # closing the gripper turns its frame about the last link's axis and leaves the tip where it is
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    tip, q_open = d.xpos[body.id].copy(), d.xquat[body.id].copy()
    d.qpos[m.jnt_qposadr[j.id]] = hi
    mujoco.mj_kinematics(m, d)
    assert d.xpos[body.id] == pytest.approx(tip, abs=1e-12)
    rel = np.empty(4)
    mujoco.mju_negQuat(rel, q_open)
    mujoco.mju_mulQuat(rel, rel, d.xquat[body.id])
    axis_w = d.xmat[m.body("link3").id].reshape(3, 3)[:, 1]          # link3's +y in the world
    assert rel[0] == pytest.approx(math.cos(hi / 2)) and rel[1:] == pytest.approx(axis_w * math.sin(hi / 2))


def _decoders(reader):
    """{topic: protobuf class} of an MCAP's protobuf channels."""
    s = reader.get_summary()
    out = {}
    for c in s.channels.values():
        sch = s.schemas[c.schema_id]
        if sch.encoding != "protobuf":
            continue
        pool = descriptor_pool.DescriptorPool()
        for f in descriptor_pb2.FileDescriptorSet.FromString(sch.data).file:
            pool.Add(f)
        out[c.topic] = message_factory.GetMessageClass(pool.FindMessageTypeByName(sch.name))
    return out


def _check_names_and_frames(path):
    """The JointStates of an MCAP name the URDF's moving joints, and each message time's
    /tf turns each joint's child frame by that joint's present position about its axis."""
    joints = moving_joints()
    names = [n for n, _, _ in joints]
    with open(path, "rb") as f:
        r = make_reader(f)
        cls = _decoders(r)
        f.seek(0)
        r = make_reader(f)
        present, tfs = {}, {}
        for _, ch, msg in r.iter_messages(log_time_order=True):
            if ch.topic in ("/arm/joint_goal", "/arm/joint_present"):
                m = cls[ch.topic].FromString(msg.data)
                assert [js.name for js in m.joints] == names, ch.topic
                if ch.topic == "/arm/joint_present":
                    present[msg.log_time] = {js.name: js.position for js in m.joints}
            elif ch.topic == "/tf":
                m = cls[ch.topic].FromString(msg.data)
                tfs[msg.log_time] = {t.child_frame_id: t.rotation for t in m.transforms}
    assert present and set(present) == set(tfs)
    for t, pos in present.items():
        for name, child, axis in joints:
            q = tfs[t][child]
            h = pos[name] / 2
            assert (q.x, q.y, q.z, q.w) == pytest.approx(tuple(a * math.sin(h) for a in axis) + (math.cos(h),),
                                                         abs=1e-12), (t, name)
    return present


def test_the_live_scenes_joint_states_are_the_urdfs_moving_joints(tmp_path):
    import foxglove
    from perseus.armscene import ArmScene
    ctx = foxglove.Context()
    path = tmp_path / "live.mcap"
    writer = foxglove.open_mcap(str(path), context=ctx)
    scene = ArmScene(ctx)
    scene.publish(10**9, [2100, 2000, 1900, 1025], [2148, 1948, 1848, 1025], phase="smooth")
    scene.publish(2 * 10**9, [2100, 2000, 1900, 1], [2100, 2000, 1900, 513], phase="smooth")
    writer.close()
    present = _check_names_and_frames(path)
    assert present[10**9]["GRIP"] == pytest.approx(math.pi / 2)        # closed: count 1025, 90 deg


def test_the_exports_joint_states_are_the_urdfs_moving_joints(tmp_path):
    import export_run
    rows = ["# PERSEUS run log R00042: trajectory PUSH, mode smooth", COLS]
    for k in range(6):
        grip = 1025 - 200 * k                     # the gripper opening as the arm moves
        rows.append("%d,%d,1,%d,2048,%d,%d,%d,2050,%d,%d,15" % (
            10 * k, k, 2048 + 30 * k, 2048 - 20 * k, grip, 2050 + 30 * k, 2046 - 20 * k, grip + 3))
    rows.append("# end: 6 samples, 0 dropped, 0 write errors")
    log = tmp_path / "R00042.CSV"
    log.write_text("\n".join(rows) + "\n")
    out = tmp_path / "run.mcap"
    assert export_run.main([str(log), "-o", str(out)]) == 0
    present = _check_names_and_frames(out)
    grip = [present[t]["GRIP"] for t in sorted(present)]
    assert grip[0] == pytest.approx(math.radians(units.gripper_count_to_deg(1028)))
    assert grip == sorted(grip, reverse=True) and grip[0] - grip[-1] > 1.0   # the 3D view sees it open
