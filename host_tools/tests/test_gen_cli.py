"""gen_traj.py end to end: generation, check, plot, workspace, maneuver files,
and every class of bad input (one clear message, exit 2, nothing written)."""
import json
import os
import subprocess
import sys

import pytest

from perseus import maneuver as man, trajectory as trj
from perseus.errors import FileFormatError

HOST = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANEUVERS = os.path.join(HOST, "maneuvers")
PUSH_FLAGS = ["--r0", "45:0", "--r1", "-90:0", "--r2", "45:0", "--states", "11",
              "--gripper", "closed", "--gripper-change", "0.085", "--duration", "2"]


# --- generation -----------------------------------------------------------------

def test_preset_push_written_and_rechecked(run_gen, tmp_path):
    out = tmp_path / "push.ptj"
    rc, so, _ = run_gen("--preset", "push", "-o", out)
    assert rc == 0 and "SAFE" in so and out.exists()
    t = trj.read(str(out))
    assert t.name == "push" and t.counts[0] == [2560, 1024, 2560, 1025]
    rc, so, _ = run_gen("check", out)
    assert rc == 0 and "SAFE" in so


def test_flags_equal_the_preset(run_gen, tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    # --no-torque: the original's swing is beyond the servos (torque check), the point here is the flags
    run_gen("--preset", "swing", "--timing", "linear", "--legacy", "--no-torque", "-o", a)
    run_gen("--r0", "0:30", "--r1", "0:30", "--r2", "0:30", "--gripper", "closed",
            "--duration", "1.5", "--timing", "linear", "--legacy", "--no-torque", "-o", b)
    assert a.read_text() == b.read_text()
    assert len(a.read_text().split()) == 44


def test_push_flags_legacy_printed_but_not_written(run_gen, tmp_path):
    out = tmp_path / "push2.txt"
    rc, so, se = run_gen(*PUSH_FLAGS, "--timing", "linear", "--legacy", "--print", "-o", out)
    assert rc == 1 and not out.exists()
    vals = [int(v) for v in so.split()]
    assert vals[:11] == [2560, 2508, 2457, 2406, 2355, 2304, 2252, 2201, 2150, 2099, 2048]
    assert vals[33:] == [1025] + [1] * 10
    assert "gripper speed" in se and "not written" in se


# --- --for step: the lab's legacy files, checked as the device checks a step run ---------

LAB_PUSH = [2560, 2508, 2457, 2406, 2355, 2304, 2252, 2201, 2150, 2099, 2048,
            1024, 1126, 1228, 1331, 1433, 1536, 1638, 1740, 1843, 1945, 2048,
            2560, 2508, 2457, 2406, 2355, 2304, 2252, 2201, 2150, 2099, 2048,
            1025] + [1] * 10


def run_check_tool():
    build = os.environ.get("PERSEUS_BUILD", os.path.join(os.path.dirname(HOST), "build", "native"))
    tool = os.path.join(build, "tools", "run_check")
    if not os.path.exists(tool):
        pytest.fail("%s is not built: run `make native` (or set PERSEUS_BUILD)" % tool)
    return tool


def device_verdict(path, mode, torque_check="require"):
    """(accepted, the tool's line) for `run NAME mode` by the firmware's own TrajSink and
    torque rule, with the configuration's torque_check."""
    p = subprocess.run([run_check_tool(), mode, "--torque-check", torque_check, str(path)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode in (0, 1), p.stdout + p.stderr
    return p.returncode == 0, p.stdout.strip()


def device_accepts(path, mode, torque_check="require"):
    """True if the firmware's own TrajSink accepts the file for `run NAME mode`."""
    return device_verdict(path, mode, torque_check)[0]


def test_for_step_writes_the_lab_push(run_gen, tmp_path):
    out = tmp_path / "push.txt"
    rc, so, _ = run_gen("--preset", "push", "--timing", "linear", "--legacy", "--for", "step", "-o", out)
    assert rc == 0, so
    assert [int(v) for v in out.read_text().split()] == LAB_PUSH
    # the report says what it was checked for, what it left out, and that smooth would refuse it
    assert "SAFE" in so and "run NAME step" in so
    assert "speed and acceleration" in so and "`run NAME smooth` refuses it" in so
    # without --for step it is still refused, as `run NAME smooth` refuses it
    rc, so, _ = run_gen("--preset", "push", "--timing", "linear", "--legacy", "-o", tmp_path / "n.txt")
    assert rc == 1 and not (tmp_path / "n.txt").exists()


def test_for_step_json_names_the_mode_and_the_rules_left_out(run_gen):
    rc, so, _ = run_gen("--preset", "push", "--timing", "linear", "--legacy", "--for", "step", "--json")
    d = json.loads(so)
    assert rc == 0 and d["safe"] and d["mode"] == "step"
    assert d["not_checked"] == ["speed", "accel"]
    assert {v["check"] for v in d["not_for_smooth"]} == {"speed", "accel"}


def test_for_step_still_refuses_what_the_device_refuses(run_gen, tmp_path):
    # R0 beyond its limit: the device refuses this for a step run too
    out = tmp_path / "far.txt"
    rc, so, _ = run_gen("--r0", "45:100", "--r1", "-90:0", "--r2", "45:0", "--gripper", "closed",
                        "--gripper-change", "0.085", "--duration", "2", "--timing", "linear",
                        "--legacy", "--for", "step", "-o", out)
    assert rc == 1 and not out.exists() and "joint_limit" in so
    # a timed file is held to speed in step mode too (the device checks a PTRJ file fully)
    rc, so, _ = run_gen("--preset", "swing", "--max-speed", "300", "--for", "step")
    assert rc == 1 and "speed" in so and "every rule in step mode" in so


def test_check_for_step(run_gen, tmp_path):
    f = tmp_path / "lab.txt"
    f.write_text(" ".join(str(v) for v in LAB_PUSH) + "\n")
    rc, so, _ = run_gen("check", f)
    assert rc == 1 and "gripper" in so
    rc, so, _ = run_gen("check", f, "--for", "step")
    assert rc == 0 and "run NAME step" in so


STEP_CASES = [
    ("lab push", ["--preset", "push"]),
    ("swing", ["--preset", "swing"]),
    ("R0 past +90", ["--r0", "45:100", "--r1", "-90:0", "--r2", "45:0", "--gripper", "closed",
                     "--gripper-change", "0.085", "--duration", "2"]),
    ("folded onto itself", ["--r0", "0:0", "--r1", "0:90", "--r2", "0:-150", "--gripper", "open",
                            "--no-gripper-change", "--duration", "2"]),
    ("fast joints, 3 states", ["--r0", "-60:60", "--r1", "0:0", "--r2", "0:0", "--gripper", "open",
                               "--gripper-change", "0.5", "--duration", "1", "--states", "3"]),
]


@pytest.mark.parametrize("label,flags", STEP_CASES, ids=[c[0] for c in STEP_CASES])
def test_for_step_agrees_with_the_device(run_gen, tmp_path, label, flags):
    """gen_traj's verdict for each mode is the device's for `run NAME <mode>` (its own TrajSink)."""
    printed = tmp_path / "f.txt"
    for mode in ("step", "smooth"):
        # --no-torque: the device has no torque check (host-side only); its rules are compared here
        rc, so, se = run_gen(*flags, "--timing", "linear", "--legacy", "--for", mode, "--print", "--no-torque")
        assert rc in (0, 1), se
        printed.write_text(so)
        # (torque_check = warn: a legacy file carries no torque verdict; the other rules are compared)
        assert device_accepts(printed, mode, "warn") == (rc == 0), \
            "%s, %s: gen_traj rc %d\n%s" % (label, mode, rc, se)


def test_gen_output_runs_smooth_on_the_device_and_an_edit_does_not(run_gen, tmp_path):
    """perseus gen's file carries the torque verdict the device requires for a smooth run;
    the device's own CRC of the rows is the host's, so an edited row makes it stale."""
    out = tmp_path / "push.ptj"
    rc, so, _ = run_gen("--preset", "push", "-o", out)
    assert rc == 0, so
    text = out.read_text()
    assert "# torque-check ok " in text
    assert device_verdict(out, "smooth") == (True, "%s: accepted" % out)
    rows = [l for l in text.splitlines() if l[:1] == " " or l[:1].isdigit()]
    edited = tmp_path / "edited.ptj"
    last = rows[-1].split()
    last[2] = str(int(last[2]) + 1)   # one count of the last waypoint
    edited.write_text(text.replace(rows[-1], " ".join(last)))
    ok, line = device_verdict(edited, "smooth")
    assert not ok and "torque check is stale" in line, line
    assert device_accepts(edited, "smooth", "warn") and device_accepts(edited, "step")
    # without the verdict line (--no-torque): refused smooth, saying what to do
    bare = tmp_path / "bare.ptj"
    assert run_gen("--preset", "push", "--no-torque", "-o", bare)[0] == 0
    ok, line = device_verdict(bare, "smooth")
    assert not ok and "has no torque check" in line and "perseus gen" in line, line
    assert device_accepts(bare, "step")


def test_unsafe_generation_leaves_existing_file_alone(run_gen, tmp_path):
    out = tmp_path / "x.ptj"
    out.write_text("old")
    rc, so, _ = run_gen("--r0", "0:100", "--r1", "0:0", "--r2", "0:0", "--gripper", "open",
                        "--duration", "5", "-o", out)
    assert rc == 1 and out.read_text() == "old"
    assert "joint_limit" in so and "R0" in so and "CCW" in so


def test_legacy_checked_at_the_device_interval(run_gen, tmp_path):
    # the swing spaced 200 ms apart (device default) is safe, 10 ms apart is not
    out = tmp_path / "s.txt"
    assert run_gen("--preset", "swing", "--timing", "linear", "--legacy", "--no-torque", "-o", out)[0] == 0
    rc, so, _ = run_gen("--preset", "swing", "--timing", "linear", "--legacy",
                        "--interval-ms", "10", "-o", tmp_path / "t.txt")
    assert rc == 1 and "speed" in so


def test_json_report_and_limit_flags(run_gen):
    rc, so, _ = run_gen("--preset", "swing", "--max-speed", "300", "--json", "--no-torque")
    d = json.loads(so)
    assert rc == 1 and d["safe"] is False
    assert {v["check"] for v in d["violations"]} == {"speed"}


def test_generate_with_plot(run_gen, tmp_path):
    png = tmp_path / "p.png"
    rc, _, _ = run_gen("--preset", "push", "--plot", png)
    assert rc == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["push", "swing", "reach"])
def test_example_maneuvers_are_safe(run_gen, tmp_path, name):
    out = tmp_path / f"{name}.ptj"
    rc, so, _ = run_gen("--maneuver", os.path.join(MANEUVERS, f"{name}.man"), "-o", out)
    assert rc == 0, so
    assert trj.read(str(out)).name == name


def test_maneuver_file_equals_preset():
    m = man.read_maneuver(os.path.join(MANEUVERS, "push.man"))
    assert man.generate(m).counts == man.generate(man.preset("push")).counts


def test_check_legacy_timing_flags(run_gen, tmp_path):
    f = tmp_path / "l.txt"
    # N = 3: R0 and R1 hold at 2048, R2 goes 2048 3072 2048, the gripper holds at 1
    f.write_text(" ".join(["2048"] * 6 + ["2048", "3072", "2048"] + ["1"] * 3))
    assert run_gen("check", f, "--interval-ms", "1000", "--no-torque")[0] == 0
    rc, so, _ = run_gen("check", f, "--duration", "0.4")
    assert rc == 1 and "speed" in so and "R2" in so


# --- check / plot / workspace ------------------------------------------------------

def test_check_unsafe_lists_everything_and_json(run_gen, tmp_path, ptrj_text):
    f = tmp_path / "bad.ptj"
    f.write_text(ptrj_text([(0, 1000, 2048, 2048, 1), (100, 3100, 2048, 2048, 1)]))
    rc, so, _ = run_gen("check", f, "--json")
    d = json.loads(so)
    assert rc == 1 and not d["safe"]
    kinds = [v["check"] for v in d["violations"]]
    assert kinds.count("joint_limit") == 2 and "wrap" in kinds and "speed" in kinds
    assert {v["line"] for v in d["violations"] if v["check"] == "joint_limit"} == {5, 6}


def test_check_bad_file_exit_2_with_line(run_gen, tmp_path, ptrj_text):
    f = tmp_path / "bad.ptj"
    f.write_text(ptrj_text([(0, 2048, 2048, 2048, 1), (100, 2048, "x", 2048, 1)]))
    rc, so, se = run_gen("check", f)
    assert rc == 2 and f"{f}:6:" in se and "R1" in se and "Traceback" not in se


def test_check_missing_file(run_gen, tmp_path):
    rc, _, se = run_gen("check", tmp_path / "none.ptj")
    assert rc == 2 and "cannot read" in se


def test_plot_and_workspace(run_gen, tmp_path):
    src = tmp_path / "s.ptj"
    run_gen("--preset", "swing", "-o", src)
    png = tmp_path / "s.png"
    assert run_gen("plot", src, "-o", png)[0] == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    ws = tmp_path / "ws.png"
    rc, so, _ = run_gen("workspace", "-o", ws)
    assert rc == 0 and ws.exists() and "safe poses" in so


def test_workspace_excludes_keep_out_poses():
    from perseus import workspace, kinematics as K
    ok, bad, ang = workspace.workspace()
    assert len(ok) + len(bad) == 21 ** 3
    pts = K.fk(ang)
    assert not K.body_collisions(pts).any()
    assert len(bad) > 0 and (bad[:, 1] < 0.0).any()


# --- bad flags ------------------------------------------------------------------

@pytest.mark.parametrize("args, flag", [
    (["--states", "x"], "--states"),
    (["--states", "1"], "--states"),
    (["--states", "1025"], "--states"),
    (["--r0", "45"], "--r0"),
    (["--r0", "4x:0"], "--r0"),
    (["--r0", "nan:0"], "--r0"),
    (["--gripper-change", "1.5"], "--gripper-change"),
    (["--gripper-change", "-0.1"], "--gripper-change"),
    (["--duration", "0"], "--duration"),
    (["--duration", "abc"], "--duration"),
    (["--gripper", "half"], "--gripper"),
    (["--timing", "fast"], "--timing"),
    (["--preset", "wave"], "--preset"),
    (["--frobnicate"], "--frobnicate"),
    (["--actuators", "1,2,3"], "--actuators"),
    (["--actuators", "1,2,3,3"], "--actuators"),
    (["--interval-ms", "200"], "--interval-ms"),
    (["--name", "much_too_long"], "--name"),
    (["--r1", "0:-200"], "--r1"),
    (["--gripper-change", "0.2", "--gripper-change-at", "0.1"], "--gripper-change"),
])
def test_bad_flag(run_gen, tmp_path, args, flag):
    out = tmp_path / "o.ptj"
    base = [a for a in PUSH_FLAGS]
    rc, so, se = run_gen(*base, *args, "-o", out)
    assert rc == 2, (so, se)
    assert flag in se and se.startswith("gen_traj: error:") and se.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("drop, flag", [("--r1", "--r1"), ("--duration", "--duration"),
                                        ("--gripper", "--gripper")])
def test_missing_required_flag(run_gen, drop, flag):
    args = list(PUSH_FLAGS)
    i = args.index(drop)
    del args[i:i + 2]
    rc, _, se = run_gen(*args)
    assert rc == 2 and flag in se and "required" in se


def test_maneuver_and_joint_flags_conflict(run_gen):
    rc, _, se = run_gen("--maneuver", os.path.join(MANEUVERS, "push.man"), "--r0", "0:1")
    assert rc == 2 and "--r0" in se


def test_change_time_beyond_duration(run_gen):
    rc, _, se = run_gen("--preset", "push", "--gripper-change-at", "3")
    assert rc == 2 and "--gripper-change-at" in se


def test_real_process_exit_codes_no_traceback(tmp_path):
    exe = [sys.executable, os.path.join(HOST, "gen_traj.py")]
    p = subprocess.run(exe + ["--states", "two"], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--states" in p.stderr
    f = tmp_path / "w.ptj"
    p = subprocess.run(exe + ["--preset", "push", "-o", str(f)], capture_output=True, text=True)
    assert p.returncode == 0 and f.exists()
    p = subprocess.run(exe + ["check", str(f), "--json"], capture_output=True, text=True)
    assert p.returncode == 0 and json.loads(p.stdout)["safe"]


# --- bad maneuver files ------------------------------------------------------------

GOOD_MAN = """name t
gripper open
pose 0 0 0 0
pose 1 10 10 10
"""


@pytest.mark.parametrize("text, line, word", [
    ("name t\ngripper open\npose 0 0 0 0\npose 1 10 x 10\n", 4, "pose R1"),
    ("name t\ngripper open\npose 0 0 0 0\npose 1 10 10\n", 4, "got 3"),
    ("gripper open\nwiggle 3\npose 0 0 0 0\npose 1 1 1 1\n", 2, "unknown statement"),
    ("gripper ajar\npose 0 0 0 0\npose 1 1 1 1\n", 1, "open or closed"),
    ("gripper open\ngripper closed\npose 0 0 0 0\npose 1 1 1 1\n", 2, "twice"),
    ("gripper open\nstates 1\npose 0 0 0 0\npose 1 1 1 1\n", 2, "out of range"),
    ("gripper open\nstates 2.5\npose 0 0 0 0\npose 1 1 1 1\n", 2, "whole number"),
    ("gripper open\ntiming jerky\npose 0 0 0 0\npose 1 1 1 1\n", 2, "smooth or linear"),
    ("gripper open\npose 0.5 0 0 0\npose 1 1 1 1\n", 2, "time 0"),
    ("gripper open\npose 0 0 0 0\npose 1 1 1 1\npose 1 2 2 2\n", 4, "1 ms"),
    ("gripper open\npose 0 0 0 0\npose 1 1 1 200\n", 3, "R2 angle"),
    ("gripper open\nchange closed at 5\npose 0 0 0 0\npose 1 1 1 1\n", 2, "outside"),
    ("gripper open\nchange closed when 5\npose 0 0 0 0\npose 1 1 1 1\n", 2, "change"),
    ("gripper open\nchange closed fraction 2\npose 0 0 0 0\npose 1 1 1 1\n", 2, "fraction"),
    ("gripper open\nids 1 2 3\npose 0 0 0 0\npose 1 1 1 1\n", 2, "ids"),
    ("gripper open\nname way_too_long\npose 0 0 0 0\npose 1 1 1 1\n", 2, "1-8"),
    ("gripper open\nstep-ms 0\npose 0 0 0 0\npose 1 1 1 1\n", 2, "at least 1"),
    ("gripper open\nchange closed at 0.1\nchange open at 0.2\npose 0 0 0 0\npose 9 1 1 1\n",
     3, "before the previous one ends"),
])
def test_bad_maneuver_file(text, line, word):
    with pytest.raises(FileFormatError) as e:
        man.generate(man.parse_maneuver(text, "m.man"))
    assert e.value.line == line and word in str(e.value), str(e.value)
    assert f"m.man:{line}:" in str(e.value)


@pytest.mark.parametrize("text, word", [("pose 0 0 0 0\npose 1 1 1 1\n", "gripper"),
                                        ("gripper open\npose 0 0 0 0\n", "two 'pose'")])
def test_incomplete_maneuver_file(text, word):
    with pytest.raises(FileFormatError, match=word):
        man.parse_maneuver(text, "m.man")


def test_bad_maneuver_file_through_the_cli(run_gen, tmp_path):
    f = tmp_path / "m.man"
    f.write_text(GOOD_MAN.replace("pose 1 10 10 10", "pose 1 10 10 ten"))
    out = tmp_path / "o.ptj"
    rc, _, se = run_gen("--maneuver", f, "-o", out)
    assert rc == 2 and f"{f}:4:" in se and not out.exists()
    f.write_bytes(b"gripper open\n\xff\xfe\n")
    rc, _, se = run_gen("--maneuver", f)
    assert rc == 2 and "UTF-8" in se
    rc, _, se = run_gen("--maneuver", tmp_path / "none.man")
    assert rc == 2 and "cannot read" in se


def test_good_maneuver_file_with_comments_and_overrides(run_gen, tmp_path):
    f = tmp_path / "m.man"
    f.write_text("# test\n" + GOOD_MAN + "  # trailing\n")
    out = tmp_path / "m.ptj"
    rc, _, _ = run_gen("--maneuver", f, "--timing", "linear", "--states", "5", "-o", out)
    t = trj.read(str(out))
    assert rc == 0 and t.n == 5 and t.t_ms == [0, 250, 500, 750, 1000]
