"""The capture clean-up's notes (perseus.dynamics.cleanup) on what `make
mutants` found untested (docs/testing.md): the dropped frames said as runs
of neighbouring times."""
import pytest

from perseus.dynamics import cleanup


def test_dropped_frames_are_said_as_runs_of_neighbouring_times():
    assert cleanup._runs([1.0, 1.01, 1.02, 2.5, 3.0, 3.01]) == "1.00-1.02 s, 2.50 s, 3.00-3.01 s"
    assert cleanup._runs([]) == ""


def test_a_frame_turned_half_round_continues_the_yaw_and_is_said_flipped():
    import math
    tr = cleanup._Track()
    tr.add(0.00, (0.0, 0.0), 0.30)
    tr.add(0.01, (0.0, 0.0), 0.30)
    # the marker set read half a turn round (and a little on): the body's yaw continued, flipped back
    ok, yaw, flipped = cleanup._fits(tr, 0.02, (0.0, 0.0), 0.30 + math.pi + 0.004)
    assert ok and flipped and yaw == pytest.approx(0.304, abs=1e-9)
    ok, yaw, flipped = cleanup._fits(tr, 0.02, (0.0, 0.0), 0.30 - math.pi - 0.004)
    assert ok and flipped and yaw == pytest.approx(0.296, abs=1e-9)


def test_a_track_predicts_a_frame_from_its_velocity():
    tr = cleanup._Track()
    tr.add(0.00, (0.000, 0.0), 0.30)
    tr.add(0.01, (0.001, 0.0), 0.31)                 # 0.1 m/s along x, 1 rad/s
    p, yaw, dt = tr.predict(0.03)
    assert dt == pytest.approx(0.02)
    assert p == pytest.approx([0.003, 0.0]) and yaw == pytest.approx(0.33)
