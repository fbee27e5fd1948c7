"""The capture clean-up's notes (perseus.dynamics.cleanup) on what `make
mutants` found untested (docs/testing.md): the dropped frames said as runs
of neighbouring times."""
from perseus.dynamics import cleanup


def test_dropped_frames_are_said_as_runs_of_neighbouring_times():
    assert cleanup._runs([1.0, 1.01, 1.02, 2.5, 3.0, 3.01]) == "1.00-1.02 s, 2.50 s, 3.00-3.01 s"
    assert cleanup._runs([]) == ""
