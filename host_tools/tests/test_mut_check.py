"""The checker (perseus.check) on the edges `make mutants` found untested
(docs/testing.md): the top of the 0..4095 count range, a configuration
that starts with a byte-order mark."""
import pytest

from perseus import check as chk
from perseus.trajectory import Trajectory


def _kinds(rows):
    vs = chk.check(Trajectory(t_ms=[1000 * k for k in range(len(rows))], counts=[list(r) for r in rows]))
    return [(v.check, v.channel, v.waypoint) for v in vs if v.check in ("range", "joint_limit", "gripper")]


def test_count_4095_is_inside_the_count_range_and_beyond_the_limits():
    assert _kinds([[2048, 2048, 2048, 1], [4095, 2048, 2048, 4095]]) == [("joint_limit", "R0", 1),
                                                                         ("gripper", "GRIP", 1)]
    assert _kinds([[2048, 2048, 2048, 1], [4096, 2048, 2048, 1]]) == [("range", "R0", 1)]


def test_a_configuration_with_a_byte_order_mark_still_sets_its_first_key():
    lim = chk.config_limits("\ufefflink0_mm = 120\nlink1_mm = 150\n")
    assert (lim.geometry.l0, lim.geometry.l1) == pytest.approx((0.120, 0.150))


def test_a_count_of_4095_is_a_position_in_a_file_and_4096_is_not():
    from perseus import trajectory as trj
    text = "PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n0 2048 2048 2048 1\n1000 4095 2048 2048 %d\nend\n"
    assert trj.parse_ptrj(text % 1).counts[1] == [4095, 2048, 2048, 1]
    with pytest.raises(trj.FileFormatError, match="gripper count 4096 is not a position") as e:
        trj.parse_ptrj(text % 4096)
    assert e.value.line == 6


def test_clearances_are_said_in_mm_with_one_decimal_rounded_half_up():
    assert [chk._mm_text(um) for um in (1234, 1250, 1249, 0, -30, 29999)] == ["1.2", "1.3", "1.2", "0.0", "0.0",
                                                                            "30.0"]


def test_the_report_header_gives_waypoints_and_duration_in_seconds():
    """The first report line: source, waypoint count, duration_ms / 1000 to 3 decimals."""
    rows = [[2048, 2048, 2048, 1]] * 3
    tr = Trajectory(t_ms=[0, 1000, 2500], counts=[list(r) for r in rows], source="HOLD")
    assert chk.report(tr, chk.check(tr)).split("\n") == ["HOLD: 3 waypoints, 2.500 s", "SAFE: no violation"]
    tr.legacy = True
    assert chk.report(tr, []).split("\n")[0] == "HOLD: 3 waypoints, 2.500 s (legacy timing)"


def test_a_negative_waypoint_index_is_the_tangent_counted_from_the_end():
    """check_tangent takes k as Python indexes: -2 is the second to last waypoint, -1 the last (0)."""
    t = [0, 100, 250, 400, 600]
    c = [2000, 2100, 2300, 2350, 2360]
    n = len(t)
    inner = [chk.check_tangent(t, c, k) for k in range(1, n - 1)]
    assert all(v > 0 for v in inner)
    assert chk.check_tangent(t, c, -2) == inner[-1] == chk.check_tangent(t, c, n - 2)
    assert chk.check_tangent(t, c, -3) == inner[-2]
    assert chk.check_tangent(t, c, -1) == 0.0 == chk.check_tangent(t, c, n - 1)
