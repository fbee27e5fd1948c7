"""export_run.py: a run log as MCAP, read back with the mcap reader: channels,
schemas, message counts, timestamps and values against the log; bad logs
(gaps, a truncated line) are refused with one clear line and exit 2."""
import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from mcap.reader import make_reader

HOST = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

import export_run  # noqa: E402
from perseus import kinematics, runlog, units, urdf  # noqa: E402
from perseus.dynamics.params import load_params  # noqa: E402

COLS = "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health"
ARM_TOPICS = {"/perseus/sample": ("perseus.RunSample", "jsonschema", "json"),
              "/arm/joint_goal": ("foxglove.JointStates", "protobuf", "protobuf"),
              "/arm/joint_present": ("foxglove.JointStates", "protobuf", "protobuf"),
              "/tf": ("foxglove.FrameTransforms", "protobuf", "protobuf"),
              "/arm/model": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
              "/robot_description": ("perseus.RobotDescription", "jsonschema", "json")}
PER_ROW = ("/perseus/sample", "/arm/joint_goal", "/arm/joint_present", "/tf")
FSS_TOPICS = {"/fss/pose": ("foxglove.PoseInFrame", "protobuf", "protobuf"),
              "/tf_fss": ("foxglove.FrameTransforms", "protobuf", "protobuf")}


def make_log(sent=False, end=True, phases=((1, 5), (2, 12), (4, 4)), period=10, firmware="v9.9-1-gabc"):
    """Log text and its rows: joints moving, the gripper opening in the trajectory phase."""
    lines = ["# PERSEUS run log R00042: trajectory PUSH, mode smooth"]
    if firmware:
        lines.append("# firmware " + firmware)
    lines.append(COLS + (",sent" if sent else ""))
    rows, c = [], 0
    for ph, n in phases:
        for k in range(n):
            g = [2560 - 7 * c, 1024 + 11 * c, 2560 - 5 * c, 1025 if c < 8 else 1]
            p = [g[0] + 2, g[1] - 3, g[2] + 1, g[3] + (1 if c % 2 else 0)]
            r = [k * period, c, ph] + g + p + [15]
            if sent:
                r.append(c % 2)
            rows.append(r)
            lines.append(",".join(str(v) for v in r))
            c += 1
    if end:
        lines.append("# end: %d samples, 0 dropped, 0 write errors" % c)
    return "\n".join(lines) + "\n", rows


def export(tmp_path, text, *flags):
    log = tmp_path / "R00042.CSV"
    log.write_text(text)
    out = tmp_path / "run.mcap"
    p = subprocess.run([sys.executable, os.path.join(HOST, "export_run.py"), str(log), "-o", str(out)] +
                       [str(f) for f in flags], capture_output=True, text=True, timeout=120)
    return p, out


def read_mcap(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        topics = {c.topic: (s.schemas[c.schema_id].name, s.schemas[c.schema_id].encoding, c.message_encoding)
                  for c in s.channels.values()}
        counts = {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
        msgs = {}
        for _, ch, m in r.iter_messages(log_time_order=True):
            msgs.setdefault(ch.topic, []).append(m)
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        att = {a.name: a for a in r.iter_attachments()}
    return topics, counts, msgs, meta, att


@pytest.mark.parametrize("sent", [False, True], ids=["12 columns", "13 columns (sent)"])
def test_channels_schemas_counts_and_times_match_the_log(tmp_path, sent):
    text, rows = make_log(sent=sent)
    p, out = export(tmp_path, text, "--result", "finished")
    assert p.returncode == 0, p.stderr
    topics, counts, msgs, meta, att = read_mcap(out)
    assert topics == ARM_TOPICS
    # goals before the first one sent are no position: no JointStates for them
    first = next(i for i, r in enumerate(rows) if (r[12] == 1 if sent else any(r[3:7])))
    want = dict({t: len(rows) for t in PER_ROW}, **{"/arm/model": 1, "/robot_description": 1})
    want["/arm/joint_goal"] = len(rows) - first
    assert counts == want
    assert msgs["/arm/model"][0].log_time == 0
    # one time line: t_ms inside a phase, the cycles times the period across phase changes
    want_ms = [10.0 * r[1] for r in rows]
    for topic in PER_ROW:
        ms = want_ms[first:] if topic == "/arm/joint_goal" else want_ms
        assert [m.log_time for m in msgs[topic]] == [int(t * 1e6) for t in ms], topic
    # every row's values, counts and degrees
    for k, (m, r) in enumerate(zip(msgs["/perseus/sample"], rows)):
        d = json.loads(m.data)
        if k < first:
            assert d["goal_deg"]["r0"] is None and d["error_deg"]["r0"] is None
            continue
        assert d["error_deg"]["r0"] == pytest.approx(units.joint_count_to_deg(r[3]) - units.joint_count_to_deg(r[7]),
                                                     abs=1e-3)
        assert (d["t_ms"], d["cycle"], d["phase"]) == tuple(r[:3])
        assert [d["goal_counts"][k] for k in ("r0", "r1", "r2", "grip")] == r[3:7]
        assert [d["present_counts"][k] for k in ("r0", "r1", "r2", "grip")] == r[7:11]
        assert d["present_deg"]["r1"] == pytest.approx(units.joint_count_to_deg(r[8]))
        assert d["goal_deg"]["grip"] == pytest.approx(units.gripper_count_to_deg(r[6]))
        assert d["health"] == 15
        assert ("sent" in d) == sent and (not sent or d["sent"] == r[12])
    m = meta["perseus-run"]
    assert (m["trajectory"], m["mode"], m["log_name"], m["firmware_version"], m["result"]) == \
        ("PUSH", "smooth", "R00042", "v9.9-1-gabc", "finished")
    assert m["samples"] == str(len(rows)) and m["columns"].endswith(",sent") == sent
    assert m["urdf_attachment"] in att and m["urdf_file"] == "run.urdf"


def test_transforms_are_the_arm_frames_at_the_present_positions(tmp_path):
    from foxglove import messages as fm
    text, rows = make_log()
    p, out = export(tmp_path, text)
    assert p.returncode == 0, p.stderr
    _, _, msgs, _, _ = read_mcap(out)
    prm = load_params()
    offsets = [(0.0, prm.base.mount_offset_m + prm.arm.root_offset_m, 0.0)] + \
              [(0.0, link.length_m, 0.0) for link in prm.arm.links]
    chain = ("base", "link1", "link2", "link3", "gripper")
    for m, r in zip(msgs["/tf"], rows):
        ns = m.log_time
        stamp = fm.Timestamp(sec=ns // 10**9, nsec=ns % 10**9)
        tfs = []
        for k in range(4):
            if k < 3:
                th = math.radians(units.joint_count_to_deg(r[7 + k]))
                q = fm.Quaternion(x=0.0, y=0.0, z=math.sin(-th / 2), w=math.cos(-th / 2))
            else:   # GRIP, the gripper's horn, about link3's +y
                th = math.radians(units.gripper_count_to_deg(r[7 + k]))
                q = fm.Quaternion(x=0.0, y=math.sin(th / 2), z=0.0, w=math.cos(th / 2))
            tfs.append(fm.FrameTransform(timestamp=stamp, parent_frame_id=chain[k], child_frame_id=chain[k + 1],
                                         translation=fm.Vector3(x=offsets[k][0], y=offsets[k][1], z=offsets[k][2]),
                                         rotation=q))
        assert m.data == fm.FrameTransforms(transforms=tfs).encode()


def _rot_z(q):
    """2-D rotation matrix of a quaternion about z."""
    a = 2 * math.atan2(q[2], q[3])
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_the_frame_chain_is_the_checkers_kinematics():
    """Composing the joint origins and rotations gives kinematics.fk's points (shifted from the
    mounting face to the base CoM): the 3D view shows the arm the checker checks."""
    prm = load_params()
    origins = urdf.joint_origins(prm)
    geo = kinematics.Geometry(root_offset=prm.arm.root_offset_m, l0=prm.arm.links[0].length_m,
                              l1=prm.arm.links[1].length_m, l2=prm.arm.links[2].length_m)
    for th in ([0, 0, 0], [45, -90, 45], [-30, 60, 80], [90, -10, -90]):
        pts = kinematics.fk_deg(np.array(th, float), geo)
        pos, rot = np.zeros(2), np.eye(2)
        for k, (_, _, xyz) in enumerate(origins):
            pos = pos + rot @ np.array(xyz[:2])
            assert pos + [0, -prm.base.mount_offset_m] == pytest.approx(pts[k], abs=1e-12), (th, k)
            if k < 3:
                rot = rot @ _rot_z(urdf.joint_rotation(math.radians(th[k])))


def test_urdf_has_the_parameter_files_numbers():
    prm = load_params()
    root = ET.fromstring(urdf.urdf_text(prm))
    links = {l.get("name"): l for l in root.findall("link")}
    assert set(links) == set(urdf.FRAMES)
    for i, name in enumerate(("link1", "link2", "link3")):
        assert float(links[name].find("inertial/mass").get("value")) == prm.arm.links[i].mass_kg
        assert float(links[name].find("inertial/inertia").get("izz")) == prm.arm.links[i].inertia_kgm2
    joints = {j.get("name"): j for j in root.findall("joint")}
    for i, name in enumerate(("R0", "R1", "R2")):
        lim = joints[name].find("limit")
        assert float(lim.get("lower")) == pytest.approx(math.radians(prm.joints[i].lower_deg))
        assert float(lim.get("upper")) == pytest.approx(math.radians(prm.joints[i].upper_deg))
    assert float(joints["R1"].find("origin").get("xyz").split()[1]) == prm.arm.links[0].length_m


def test_fss_pose_from_a_prediction_and_from_a_csv(tmp_path):
    text, rows = make_log()
    pred = {"scenario": {"name": "push"}, "phases": [], "total": {"dx": 0.1},
            "fss_pose": [{"t": 0.0, "x": 0.0, "y": 0.0, "yaw": 0.0}, {"t": 0.05, "x": 0.001, "y": -0.002, "yaw": 0.01},
                         {"t": 0.1, "x": 0.003, "y": -0.004, "yaw": 0.02}]}
    pf = tmp_path / "pred.json"
    pf.write_text(json.dumps(pred))
    p, out = export(tmp_path, text, "--prediction", pf)
    assert p.returncode == 0, p.stderr
    topics, counts, msgs, meta, _ = read_mcap(out)
    assert topics == dict(ARM_TOPICS, **FSS_TOPICS)
    assert counts["/fss/pose"] == counts["/tf_fss"] == 3
    # t = 0 of the pose is the first trajectory-phase sample (cycle 5, 50 ms)
    assert [m.log_time for m in msgs["/fss/pose"]] == [50_000_000, 100_000_000, 150_000_000]
    assert json.loads(meta["perseus-prediction"]["total"]) == {"dx": 0.1}
    csvf = tmp_path / "mocap.csv"
    csvf.write_text("t,x,y,yaw\n0,0,0,0\n0.02,0.001,0,0.001\n")
    p, out = export(tmp_path, text, "--fss-pose", csvf)
    assert p.returncode == 0, p.stderr
    _, counts, _, _, _ = read_mcap(out)
    assert counts["/fss/pose"] == 2


def test_without_version_or_end_line(tmp_path):
    text, rows = make_log(firmware=None, end=False)
    p, out = export(tmp_path, text)
    assert p.returncode == 0, p.stderr
    _, counts, _, meta, _ = read_mcap(out)
    assert meta["perseus-run"]["result"] == "cut"
    assert meta["perseus-run"]["firmware_version"].startswith("unknown")


@pytest.mark.parametrize("damage,where", [
    ("gap", "gap: cycle 6 is followed by 8 (1 samples missing)"),
    ("truncated", "the last line has no line end"),
    ("short row", "fields, the column line has 12"),
    ("not a number", "'x' is not a whole number"),
    ("not a log", "not a PERSEUS run log"),
])
def test_bad_logs_are_refused_with_a_clear_error(tmp_path, damage, where):
    text, rows = make_log(end=False)
    lines = text.splitlines()
    first_row = 3
    if damage == "gap":
        del lines[first_row + 7]
        text = "\n".join(lines) + "\n"
    elif damage == "truncated":
        text = text[:-5]
    elif damage == "short row":
        lines[first_row + 4] = lines[first_row + 4].rsplit(",", 3)[0]
        text = "\n".join(lines) + "\n"
    elif damage == "not a number":
        lines[first_row + 2] = lines[first_row + 2].replace(",15", ",x")
        text = "\n".join(lines) + "\n"
    else:
        text = "\n".join(lines[1:]) + "\n"
    p, out = export(tmp_path, text)
    assert p.returncode == 2, p.stdout + p.stderr
    assert where in p.stderr and "Traceback" not in p.stderr
    assert p.stderr.count("\n") == 1 and "R00042.CSV" in p.stderr
    assert not out.exists()
    if damage in ("gap", "short row", "not a number"):
        bad_line = {"gap": first_row + 8, "short row": first_row + 5, "not a number": first_row + 3}[damage]
        assert "R00042.CSV:%d:" % bad_line in p.stderr


def test_allow_gaps_exports_a_log_with_dropped_samples(tmp_path):
    text, rows = make_log(end=False)
    lines = text.splitlines()
    del lines[3 + 7]
    p, out = export(tmp_path, "\n".join(lines) + "\n", "--allow-gaps")
    assert p.returncode == 0, p.stderr
    _, counts, msgs, _, _ = read_mcap(out)
    assert counts["/tf"] == len(rows) - 1
    assert [m.log_time for m in msgs["/tf"]] == [int(10e6 * r[1]) for i, r in enumerate(rows) if i != 7]


def test_prediction_phases_give_the_key_poses(tmp_path):
    """predict.py --json as it is: per-phase changes; the poses at t = 0 and at each phase's end."""
    from foxglove import messages as fm
    text, _ = make_log()
    row = {"v2_dx_m": None, "v2_dy_m": None, "com_dx_m": 0.0, "com_dy_m": 0.0}
    pred = {"scenario": "rail",
            "phases": [dict(row, name="actuation", dt_s=2.0, v1_dx_m=0.01, v1_dy_m=-0.02, v1_rot_deg=3.0,
                            joints_end_deg=[0, 0, 0]),
                       dict(row, name="coast", dt_s=18.0, v1_dx_m=0.09, v1_dy_m=-0.18, v1_rot_deg=27.0)],
            "total": dict(row, name="total", dt_s=20.0, v1_dx_m=0.1, v1_dy_m=-0.2, v1_rot_deg=30.0)}
    pf = tmp_path / "pred.json"
    pf.write_text(json.dumps(pred))
    p, out = export(tmp_path, text, "--prediction", pf)
    assert p.returncode == 0, p.stderr
    _, counts, msgs, meta, _ = read_mcap(out)
    assert counts["/fss/pose"] == 3
    t0 = 50_000_000  # the first trajectory-phase sample
    assert [m.log_time for m in msgs["/fss/pose"]] == [t0, t0 + 2 * 10**9, t0 + 20 * 10**9]
    last = msgs["/fss/pose"][-1]
    yaw = math.radians(30.0)
    want = fm.PoseInFrame(timestamp=fm.Timestamp(sec=20, nsec=t0), frame_id="world",
                          pose=fm.Pose(position=fm.Vector3(x=0.01 + 0.09, y=-0.02 - 0.18, z=0.0),
                                       orientation=fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                                 w=math.cos(yaw / 2))))
    assert last.data == want.encode()
    assert meta["perseus-prediction"]["scenario"] == '"rail"'


def test_bad_prediction_is_a_clear_error(tmp_path):
    text, _ = make_log()
    pf = tmp_path / "pred.json"
    pf.write_text(json.dumps({"scenario": {}, "phases": [], "total": {}}))
    p, _ = export(tmp_path, text, "--prediction", pf)
    assert p.returncode == 2 and "no phases" in p.stderr
    pf.write_text(json.dumps({"scenario": {}, "phases": [{"dt_s": 1}], "total": {}}))
    p, _ = export(tmp_path, text, "--prediction", pf)
    assert p.returncode == 2 and "v1_rot_deg" in p.stderr
    pf.write_text("{not json")
    p, _ = export(tmp_path, text, "--prediction", pf)
    assert p.returncode == 2 and "not JSON" in p.stderr


def test_the_first_unsent_goal_the_urdf_topic_the_layout_and_real_time(tmp_path):
    """issue 24 §5: the log's first sample holds goals 0 (-pi rad) never sent; the
    URDF is on a topic the 3D panel loads; a layout opens the arm, joints and the
    tracking error; --start-time stamps real time."""
    text, rows = make_log(sent=True)
    lines = text.split("\n")
    first_row = lines.index(",".join(str(v) for v in rows[0]))
    lines[first_row] = ",".join(str(v) for v in rows[0][:3] + [0, 0, 0, 0] + rows[0][7:12] + [0])
    p, out = export(tmp_path, "\n".join(lines), "--start-time", "2026-12-24T14:05:00Z")
    assert p.returncode == 0, p.stderr
    _, counts, msgs, _, _ = read_mcap(out)
    from foxglove import messages as fm  # noqa: F401  (the schemas are protobuf: check no -pi goal)
    t0 = 1798121100 * 10**9
    assert msgs["/arm/joint_present"][0].log_time == t0
    assert all(m.log_time >= t0 + 10**7 for m in msgs["/arm/joint_goal"])   # not the row at t = 0
    desc = json.loads(msgs["/robot_description"][0].data)
    assert desc["data"].lstrip().startswith("<?xml") or "<robot" in desc["data"]
    lay = json.loads((tmp_path / "run.layout.json").read_text())
    text_lay = json.dumps(lay)
    assert '"topic": "/robot_description"' in text_lay and "error_deg" in text_lay and "present_deg" in text_lay
