"""Every check of the format document, on hand-made trajectories, and the
forward kinematics (compass convention) against hand-computed poses."""
import json
import math

import numpy as np
import pytest

from perseus import check as chk, kinematics as K, trajectory as trj, units
from perseus.trajectory import Trajectory

J = units.joint_deg_to_count


def traj(rows, t=None):
    """Trajectory from rows of four counts, 1 s apart unless t given."""
    t = t if t is not None else [1000 * k for k in range(len(rows))]
    return Trajectory(t_ms=list(t), counts=[list(r) for r in rows], lines=[10 + k for k in range(len(rows))])


def of(vs, check):
    """Violations of one kind."""
    return [v for v in vs if v.check == check]


# --- forward kinematics ----------------------------------------------------

@pytest.mark.parametrize("deg, p1, p2, p3", [
    ((0, 0, 0), (0, 0.14), (0, 0.24), (0, 0.44)),
    ((90, 0, 0), (0.1, 0.04), (0.2, 0.04), (0.4, 0.04)),
    ((-90, 90, 90), (-0.1, 0.04), (-0.1, 0.14), (0.1, 0.14)),
    ((45, -90, 45), (0.1 / math.sqrt(2), 0.04 + 0.1 / math.sqrt(2)),
     (0, 0.04 + 0.2 / math.sqrt(2)), (0, 0.24 + 0.2 / math.sqrt(2))),
    ((30, 0, 0), (0.05, 0.04 + 0.1 * math.sqrt(3) / 2), (0.1, 0.04 + 0.2 * math.sqrt(3) / 2),
     (0.2, 0.04 + 0.4 * math.sqrt(3) / 2)),
])
def test_fk_compass_convention(deg, p1, p2, p3):
    # angle 0 along +y (north); a positive angle turns toward +x
    p = K.fk_deg(deg)
    assert p[0] == pytest.approx([0, 0.04])
    assert p[1] == pytest.approx(p1, abs=1e-12)
    assert p[2] == pytest.approx(p2, abs=1e-12)
    assert p[3] == pytest.approx(p3, abs=1e-12)


def test_fk_vectorised():
    p = K.fk_deg(np.array([[0, 0, 0], [90, 0, 0]]))
    assert p.shape == (2, 4, 2) and p[1, 3] == pytest.approx([0.4, 0.04])


# --- values -----------------------------------------------------------------

def test_safe_trajectory_has_no_violation():
    assert chk.check(traj([[2048, 2048, 2048, 1025], [2100, 2000, 2048, 1025]])) == []


def test_joint_limits_name_joint_waypoint_and_direction():
    vs = chk.check(traj([[2048, 2048, 2048, 1], [2048, 1023, 2048, 1], [3073, 2048, 2048, 1]],
                        t=[0, 5000, 10000]))
    lim = of(vs, "joint_limit")
    assert [(v.channel, v.waypoint, v.direction, v.line) for v in lim] == \
        [("R1", 1, "CW", 11), ("R0", 2, "CCW", 12)]
    assert "R1" in str(lim[0]) and "waypoint 1" in str(lim[0]) and "CW" in str(lim[0])
    assert "-90" in str(lim[0])


def test_limits_inclusive():
    vs = chk.check(traj([[1024, 3072, 2048, 1], [1024, 3072, 2048, 1025]], t=[0, 2000]))
    assert of(vs, "joint_limit") == [] and of(vs, "gripper") == []


def test_gripper_range_both_directions():
    vs = chk.check(traj([[2048, 2048, 2048, 0], [2048, 2048, 2048, 1026]], t=[0, 5000]))
    g = of(vs, "gripper")
    assert [(v.waypoint, v.direction, v.channel) for v in g] == [(0, "CW", "GRIP"), (1, "CCW", "GRIP")]


def test_range_0_4095_and_wrap():
    vs = chk.check(traj([[1024, 2048, 2048, 1], [4096, 2048, 2048, 1]], t=[0, 10000]))
    assert [(v.channel, v.waypoint) for v in of(vs, "range")] == [("R0", 1)]
    w = of(vs, "wrap")
    assert [(v.channel, v.waypoint, v.segment, v.value) for v in w] == [("R0", 0, True, 3072)]
    # exactly 2048 is allowed
    assert of(chk.check(traj([[1024, 2048, 2048, 1], [3072, 2048, 2048, 1]], t=[0, 10000])),
              "wrap") == []


# --- speed and acceleration -------------------------------------------------

def test_speed_and_accel_of_a_two_point_move():
    # one segment, zero end tangents: peak speed 1.5 D / h, peak accel 6 D / h^2
    ok = chk.check(traj([[2048, 2048, 2048, 1], [3072, 2048, 2048, 1]], t=[0, 1000]))
    assert ok == []
    vs = chk.check(traj([[2048, 2048, 2048, 1], [3072, 2048, 2048, 1]], t=[0, 500]))
    sp, ac = of(vs, "speed"), of(vs, "accel")
    assert len(sp) == 1 and sp[0].channel == "R0" and sp[0].value == pytest.approx(1.5 * 1024 / 0.5)
    assert sp[0].t_ms == pytest.approx(250)
    assert len(ac) == 1 and ac[0].value == pytest.approx(6 * 1024 / 0.25)


def test_speed_limit_boundary():
    # 1.5 * D / h = 2389 counts/s exactly at D = 1024, h = 1.5 * 1024 / 2389 s
    h = 1.5 * 1024 / 2389
    t_ok = math.ceil(h * 1000)
    t_bad = math.floor(h * 1000)
    rows = [[2048, 2048, 2048, 1], [3072, 2048, 2048, 1]]
    assert of(chk.check(traj(rows, t=[0, t_ok])), "speed") == []
    assert len(of(chk.check(traj(rows, t=[0, t_bad])), "speed")) == 1


def test_limits_can_be_changed():
    rows = [[2048, 2048, 2048, 1], [3072, 2048, 2048, 1]]
    lim = chk.Limits(max_speed=1000, max_accel=5000)
    vs = chk.check(traj(rows, t=[0, 1000]), lim)
    assert len(of(vs, "speed")) == 1 and len(of(vs, "accel")) == 1


def test_every_violation_is_listed():
    rows = [[1000, 2048, 2048, 1], [3100, 2048, 2048, 1030], [1000, 1000, 2048, 1]]
    vs = chk.check(traj(rows, t=[0, 100, 200]))
    kinds = {v.check for v in vs}
    assert {"joint_limit", "gripper", "wrap", "speed", "accel"} <= kinds
    assert len(of(vs, "joint_limit")) == 4
    assert len(of(vs, "speed")) >= 3


# --- collisions ---------------------------------------------------------------

def test_segment_collision_missed_by_endpoints():
    # (90, 45, 45): p1 = (0.1, 0.04), p2 = (0.1707, -0.0307), p3 = (0.1707, -0.2307):
    # every joint end is outside the box, yet link L1 cuts its corner at
    # x = 0.15, y = 0.04 - 0.05 = -0.01
    deg = (90, 45, 45)
    p = K.fk_deg(deg)
    inside = lambda q: -0.15 <= q[0] <= 0.15 and -0.30 <= q[1] <= 0.0   # noqa: E731
    assert not any(inside(q) for q in p[1:])
    u = (0.15 - 0.1) / (0.1 * math.sin(math.radians(135)))
    y = 0.04 + u * 0.1 * math.cos(math.radians(135))
    assert 0 <= u <= 1 and -0.3 <= y <= 0
    row = [J(deg[0]), J(deg[1]), J(deg[2]), 1]
    vs = chk.check(traj([row, row]))
    col = of(vs, "collision")
    assert [(v.link, v.waypoint, v.segment) for v in col if not v.segment] == \
        [("L1", 0, False), ("L1", 1, False)]


def test_original_any_bug_is_not_repeated():
    # (90, 0, 90): p1 = (0.1, 0.04) has x in the box's range, p3 = (0.2, -0.16) has
    # y in it: the original's any(x) & any(y) flagged this; no point or link is inside
    deg = (90, 0, 90)
    p = K.fk_deg(deg)
    assert p[3] == pytest.approx([0.2, -0.16])
    row = [J(deg[0]), J(deg[1]), J(deg[2]), 1]
    assert chk.check(traj([row, row])) == []


# Found by search; each waypoint stays more than 1 cm from the box, but on the
# way from waypoint 1 to 2 PCHIP bends the joint-space path and link L2 dips
# into the box.
SAMPLED_CASE = [(-15, 90, 0), (-45, -60, -75), (-75, -15, -90), (-15, 60, 75)]


def test_sampled_collision_between_waypoints_missed_at_waypoints():
    rows = [[J(a) for a in w] + [1] for w in SAMPLED_CASE]
    tr = traj(rows, t=[0, 2000, 4000, 6000])
    assert not chk.waypoint_only_collisions(tr).any()
    vs = chk.check(tr)
    assert [(v.check, v.link, v.waypoint, v.segment) for v in vs] == \
        [("collision", "L2", 1, True)]
    # hand check at the reported instant: the goals sent, then FK by hand
    t = vs[0].t_ms
    assert 2000 < t < 4000
    g = tr.commanded(t)
    th = [math.radians((c - 2048) * 360 / 4096) for c in g[:3]]
    a0, a1, a2 = th[0], th[0] + th[1], th[0] + th[1] + th[2]
    p2 = (0.1 * math.sin(a0) + 0.1 * math.sin(a1), 0.04 + 0.1 * math.cos(a0) + 0.1 * math.cos(a1))
    p3 = (p2[0] + 0.2 * math.sin(a2), p2[1] + 0.2 * math.cos(a2))
    pts = [(p2[0] + u * (p3[0] - p2[0]), p2[1] + u * (p3[1] - p2[1])) for u in np.linspace(0, 1, 201)]
    assert any(-0.15 <= x <= 0.15 and -0.3 <= y <= 0 for x, y in pts)


def test_device_and_host_sample_instants():
    tr = traj([[2048] * 4, [2048] * 4], t=[0, 16])
    times, seg, wp = chk.sample_times_ms(tr)
    inner = sorted(times[seg == 0])
    assert [2, 4, 6, 8, 10, 12, 14] == sorted(set(round(x) for x in inner))
    assert list(times[wp >= 0]) == [0, 16]


def test_clearance_between_l0_and_l2():
    # within +-90 deg L2 cannot come near L0 without hitting the body first, so
    # use out-of-limit joints: (0, 150, 150) folds L2 back across L0
    row = [J(0), J(150), J(150), 1]
    vs = chk.check(traj([row, row]))
    cl = of(vs, "clearance")
    assert [(v.link, v.waypoint) for v in cl if not v.segment] == [("L0/L2", 0), ("L0/L2", 1)]
    assert cl[0].value < 0.03
    assert K.link_clearance(K.fk_deg((0, 90, 90))) == pytest.approx(0.1)


def test_segment_box_touching_counts():
    a, b = np.array([-0.2, 0.0]), np.array([0.2, 0.0])          # along the top face
    assert K.segment_hits_box(a, b)
    assert not K.segment_hits_box(np.array([-0.2, 0.001]), np.array([0.2, 0.001]))
    assert K.segment_hits_box(np.array([0.15, 0.1]), np.array([0.15, -0.1]))   # the side
    assert not K.segment_hits_box(np.array([0.2, 0.1]), np.array([0.3, -0.1]))
    assert K.segment_hits_box(np.array([0.0, -0.1]), np.array([0.01, -0.1]))   # all inside


def test_segment_distance():
    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    assert K.segment_distance(a, b, np.array([0.5, 0.3]), np.array([0.5, 1.0])) == pytest.approx(0.3)
    assert K.segment_distance(a, b, np.array([0.5, -1.0]), np.array([0.5, 1.0])) == 0
    assert K.segment_distance(a, b, np.array([2.0, 1.0]), np.array([3.0, 1.0])) == \
        pytest.approx(math.sqrt(2))


# --- ids and reports ------------------------------------------------------------

def test_ids_checked_when_configured():
    tr = traj([[2048] * 3 + [1]] * 2)
    tr.ids = (5, 6, 7, 8)
    assert chk.check(tr) == []
    # one violation per channel whose ID differs, as the device counts them
    vs = chk.check(tr, chk.Limits(ids=(1, 6, 3, 4)))
    assert [(v.check, v.channel) for v in vs] == [("ids", "R0"), ("ids", "R2"), ("ids", "GRIP")]
    assert vs[2].message == "actuators: gripper is ID 8 in the file, the device's is ID 4"


def test_report_and_json():
    tr = traj([[2048, 1023, 2048, 1], [2048, 2048, 2048, 1]], t=[0, 3000])
    vs = chk.check(tr)
    text = chk.report(tr, vs)
    assert "UNSAFE" in text and "line 10" in text and "CW" in text
    d = json.loads(json.dumps(chk.report_dict(tr, vs)))
    assert d["safe"] is False and d["violations"][0]["direction"] == "CW"
    assert d["violations"][0]["where"] == "waypoint 0 (line 10)"


def test_check_on_parsed_file_names_lines(ptrj_text):
    text = ptrj_text([(0, 2048, 2048, 2048, 1), (3000, 2048, 3100, 2048, 1)])
    vs = chk.check(trj.read(text))
    assert [(v.check, v.line, v.direction) for v in vs] == [("joint_limit", 6, "CCW")]


# --- geometry from the device's configuration file (issue 14) ----------------

def test_config_limits_read_the_geometry_keys_like_the_device():
    text = ("# a remounted arm\nroot_offset_mm = 55\nLINK0_MM = 120\nlink1_mm = 80 # shorter\n"
            "link2_mm = \"250\"\nlink_clearance_mm = 45\nbody_xmin_mm = -200\nbody_xmax_mm = 180\n"
            "body_ymin_mm = -400\nbody_ymax_mm = -5\ncontrol_hz = 200\nwifi_ssid = lab\n")
    lim = chk.config_limits(text)
    g = lim.geometry
    assert (g.root_offset, g.l0, g.l1, g.l2) == pytest.approx((0.055, 0.12, 0.08, 0.25))
    assert (g.body_xmin, g.body_xmax, g.body_ymin, g.body_ymax) == pytest.approx((-0.2, 0.18, -0.4, -0.005))
    assert lim.clearance == pytest.approx(0.045)
    # keys not given stay the device's defaults; other limits are kept
    d = chk.config_limits("", chk.Limits(max_speed=100.0))
    assert d.geometry == K.Geometry() and d.clearance == 0.03 and d.max_speed == 100.0


@pytest.mark.parametrize("text, why", [
    ("link0_mm = 9\n", "out of range (expected 10..1000)"),
    ("link1_mm = -20\n", "not a whole number"),
    ("link_clearance_mm = 2.5\n", "not a whole number"),
    ("body_xmax_mm = +5\n", "not a whole number"),
    ("body_ymax_mm = 2001\n", "out of range (expected -2000..2000)"),
    ("link1_mm = 50\nlink1_mm = 60\n", "given twice"),
    ("body_xmax_mm = -150\n", "body_xmin_mm -150 is not below body_xmax_mm -150"),
])
def test_config_limits_refuse_what_the_device_refuses(text, why):
    with pytest.raises(chk.FileFormatError) as e:
        chk.config_limits(text)
    assert why in str(e.value)


def test_clearance_fires_inside_the_limits_only_above_l1():
    # Inside +-90 deg the L0-L2 gap is exactly L1 in every pose, so the rule
    # is blind with the default 30 mm (L1 = 100 mm) and fires on every pose
    # once the clearance exceeds L1 (docs/configuration.md, "Arm geometry").
    grid = np.radians(np.stack(np.meshgrid(*[np.arange(-90, 91, 10)] * 3), axis=-1).reshape(-1, 3))
    gaps = K.link_clearance(K.fk(grid))
    assert gaps.min() == pytest.approx(0.1, abs=1e-9) and gaps.max() == pytest.approx(0.1, abs=1e-9)
    row = [J(0), J(90), J(90), 1]
    assert not of(chk.check(traj([row, row])), "clearance")
    tight = chk.config_limits("link1_mm = 20\nlink2_mm = 100\n")
    cl = of(chk.check(traj([row, row]), tight), "clearance")
    assert [v.waypoint for v in cl if not v.segment] == [0, 1]
    assert cl[0].value == pytest.approx(0.02)


def test_l0_collision_needs_a_box_beside_the_root():
    # the default box lies below the R0 axis: L0 never enters it inside the limits
    grid = np.radians(np.stack(np.meshgrid(*[np.arange(-90, 91, 10)] * 3), axis=-1).reshape(-1, 3))
    assert not K.body_collisions(K.fk(grid))[..., 0].any()
    payload = chk.config_limits("body_xmin_mm = 50\nbody_xmax_mm = 300\nbody_ymax_mm = 60\n")
    row0, row1 = [J(0), J(0), J(0), 1], [J(90), J(0), J(0), 1]
    vs = of(chk.check(traj([row0, row1], t=[0, 2000]), payload), "collision")
    assert {v.link for v in vs} == {"L0", "L1", "L2"}
