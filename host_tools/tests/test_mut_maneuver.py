"""Maneuver files and the linear timing (perseus.maneuver) on the cases
`make mutants` found untested (docs/testing.md): an even number of states,
the smallest state count, a pose line with too many values."""
import pytest

from perseus import maneuver as man
from perseus import units
from perseus.errors import FileFormatError

BASE = """name LIN
timing linear
gripper closed
pose 0.0 0 0 0
pose 1.0 30 -60 90
"""


def test_linear_timing_spaces_even_state_counts_equally_to_the_last_pose():
    traj = man.generate(man.parse_maneuver(BASE + "states 4\n"))
    assert traj.t_ms == [0, 333, 667, 1000]
    want = [[units.joint_deg_to_count(f * d) for d in (30, -60, 90)] for f in (0, 1 / 3, 2 / 3, 1)]
    assert [row[:3] for row in traj.counts] == want


def test_two_states_are_the_smallest_maneuver():
    traj = man.generate(man.parse_maneuver(BASE + "states 2\n"))
    assert traj.t_ms == [0, 1000]
    with pytest.raises(FileFormatError, match=r"states: 1 out of range 2\.\.1024"):
        man.parse_maneuver(BASE + "states 1\n")


def test_a_pose_line_with_five_values_is_refused():
    with pytest.raises(FileFormatError, match=r"pose: expected 't R0 R1 R2' \(seconds, degrees\), got 5 values"):
        man.parse_maneuver(BASE + "pose 2.0 1 2 3 4\n")


def test_a_pose_angle_beyond_180_degrees_is_refused_naming_joint_and_line():
    with pytest.raises(FileFormatError, match=r"R1 angle 200 deg: expected -180 < angle < 180") as e:
        man.parse_maneuver(BASE.replace("pose 1.0 30 -60 90", "pose 1.0 30 200 90"))
    assert e.value.line == 5


def test_the_ids_line_takes_four_different_ids_and_refuses_a_repeat():
    assert man.parse_maneuver("ids 5 6 7 8\n" + BASE).ids == (5, 6, 7, 8)
    for bad in ("ids 5 6 6 8", "ids 5 6 7", "ids 5 6 7 253"):
        with pytest.raises(FileFormatError, match="ids: expected 4 different IDs 0..252"):
            man.parse_maneuver(bad + "\n" + BASE)


def test_a_pose_angle_just_below_minus_180_degrees_is_refused():
    """The lower bound is -180 exclusive: -180.5 is refused, -179.5 is taken."""
    with pytest.raises(FileFormatError, match=r"R2 angle -180\.5 deg: expected -180 < angle < 180") as e:
        man.parse_maneuver(BASE.replace("pose 1.0 30 -60 90", "pose 1.0 30 -60 -180.5"))
    assert e.value.line == 5
    m = man.parse_maneuver(BASE.replace("pose 1.0 30 -60 90", "pose 1.0 30 -60 -179.5"))
    assert m.poses[1].deg[2] == -179.5
