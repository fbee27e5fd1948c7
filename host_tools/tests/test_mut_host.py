"""Small host-side behaviours `make mutants` found untested (docs/testing.md):
the --host port check's message (perseus.cli.arm) and the live scene's
frame transforms (perseus.armscene), read back from an MCAP sink."""
import json
import math

import pytest
from mcap.reader import make_reader

from perseus import units
from perseus.cli import arm
from perseus.cli.arm import split_host


# the port is what follows the last colon; 65537 and up are refused as 65536 is
@pytest.mark.parametrize("text,port", [("arm:0", "0"), ("arm:65536", "65536"), ("arm:65537", "65537"),
                                       ("arm:99999", "99999"), ("arm:http", "http"), ("arm:", ""),
                                       ("arm:7777:x", "x"), ("arm:\u00b2", "\u00b2"), ("arm:\u0663", "\u0663")])
def test_a_bad_host_port_is_refused_naming_it(text, port):
    with pytest.raises(arm.UsageError) as e:
        split_host(text)
    assert str(e.value) == "--host: port %r is not a number 1-65535" % port


def test_host_port_parts():
    assert split_host("10.0.0.2:8000") == ("10.0.0.2", 8000)
    assert split_host("arm:1") == ("arm", 1) and split_host("arm:65535") == ("arm", 65535)   # both ends
    assert split_host("arm.local") == ("arm.local", 7777)


def test_live_scene_transforms_turn_about_z_by_the_joint_angles(tmp_path):
    import foxglove
    from foxglove import messages as fm
    from perseus.armscene import ArmScene
    ctx = foxglove.Context()
    path = tmp_path / "live.mcap"
    writer = foxglove.open_mcap(str(path), context=ctx)
    scene = ArmScene(ctx)
    present = [2048 + 300, 2048 - 700, 2048 + 1000, 1500]
    scene.publish(5 * 10**9, [None] * 4, present)
    writer.close()
    with open(path, "rb") as f:
        msgs = [(ch.topic, m) for _, ch, m in make_reader(f).iter_messages()]
    tf = [m for topic, m in msgs if topic == "/tf"]
    assert len(tf) == 1
    live = [json.loads(m.data) for topic, m in msgs if topic == "/perseus/live"]
    # no goal sent yet: null goals, no tracking error, and no waypoint (-1)
    assert len(live) == 1 and live[0]["waypoint"] == -1 and live[0]["goal_deg"] == [None] * 4
    assert live[0]["error_deg"] == [0.0, 0.0, 0.0]
    assert (live[0]["cycle"], live[0]["t_ms"], live[0]["phase"], live[0]["health"]) == (0, 0, "", 0)
    stamp = fm.Timestamp(sec=5, nsec=0)
    want = []
    for k, (parent, child, xyz) in enumerate(scene.origins):
        if k < 3:
            # a turn of the joint by th about the frames' z axis (the URDF's -z: count up is clockwise)
            th = math.radians(units.joint_count_to_deg(present[k]))
            q = fm.Quaternion(x=0.0, y=0.0, z=math.sin(-th / 2), w=math.cos(-th / 2))
        else:
            # the gripper's horn (GRIP) turns the gripper frame about link3's +y
            th = math.radians(units.gripper_count_to_deg(present[k]))
            q = fm.Quaternion(x=0.0, y=math.sin(th / 2), z=0.0, w=math.cos(th / 2))
        want.append(fm.FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                                      translation=fm.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]), rotation=q))
    assert len(want) == 4
    assert tf[0].data == fm.FrameTransforms(transforms=want).encode()


def test_the_urdf_turns_every_arm_joint_about_the_unit_minus_z_axis():
    # a positive joint angle turns toward +x, clockwise seen from above (perseus.urdf);
    # the gripper's horn (GRIP) turns about the last link's +y
    import xml.etree.ElementTree as ET
    from perseus import urdf
    joints = [j for j in ET.fromstring(urdf.urdf_text()).iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in joints] == ["R0", "R1", "R2", "GRIP"]
    for j in joints:
        want = [0.0, 1.0, 0.0] if j.get("name") == "GRIP" else [0.0, 0.0, -1.0]
        assert [float(v) for v in j.find("axis").get("xyz").split()] == want


def test_run_says_what_the_arm_answered_and_how_the_run_ended(monkeypatch, capsys):
    import contextlib
    import types
    import push_traj
    sent = []

    class _Link(object):
        def command(self, line, timeout=None):
            sent.append(line)
            return types.SimpleNamespace(text="started PUSH planned_ms=2000")

    monkeypatch.setattr(arm, "connect", lambda a, need_key: contextlib.nullcontext(_Link()))
    monkeypatch.setattr(push_traj, "follow_run", lambda link, name, timeout, quiet: (
        "finished", {"cycles": "2000", "log": "-"}, None))
    assert arm.run_main(["PUSH", "--host", "arm", "--key-file", "k"]) == 0
    assert sent == ["run PUSH smooth"]
    assert capsys.readouterr().out.splitlines() == ["arm: started PUSH planned_ms=2000",
                                                    "arm: run finished: cycles=2000 log=-"]


def test_run_with_log_out_fetches_the_runs_log_and_says_where_it_went(monkeypatch, capsys, tmp_path):
    import contextlib
    import types
    import push_traj
    fetched = []

    class _Link(object):
        def command(self, line, timeout=None):
            return types.SimpleNamespace(text="started PUSH planned_ms=2000")

    out = str(tmp_path / "run.csv")
    monkeypatch.setattr(arm, "connect", lambda a, need_key: contextlib.nullcontext(_Link()))
    monkeypatch.setattr(push_traj, "follow_run", lambda link, name, timeout, quiet: (
        "finished", {"cycles": "2000", "log": "R00012"}, None))
    monkeypatch.setattr(arm, "fetch_log", lambda link, name, path: fetched.append((name, path)) or
                        types.SimpleNamespace(rows=[None] * 2001))
    assert arm.run_main(["PUSH", "--host", "arm", "--key-file", "k", "--log-out", out]) == 0
    assert fetched == [("R00012", out)]
    assert capsys.readouterr().out.splitlines() == ["arm: started PUSH planned_ms=2000",
                                                    "arm: run finished: cycles=2000 log=R00012",
                                                    "arm: log R00012 saved to %s (2001 samples)" % out]


def test_stop_over_udp_prints_the_arms_answer(monkeypatch, capsys):
    asked = []
    monkeypatch.setattr(arm, "udp_stop", lambda host, port, timeout: asked.append((host, port)) or "ok stopped")
    assert arm.stop_main(["--host", "arm.local:7000"]) == 0
    assert asked == [("arm.local", 7000)]
    assert capsys.readouterr().out == "arm: stopped (udp)\n"
