"""Bad input is refused with a clear error that names what was wrong: the
error paths `make mutants` found untested (docs/testing.md) in the capture
reader (perseus.dynamics.mocap), the scenario driver
(perseus.dynamics.simulate), the run-log reader (perseus.runlog) and the
arm commands' helpers (perseus.cli.arm)."""
import pytest

from perseus import runlog
from perseus.cli import arm
from perseus.dynamics import mocap
from perseus.dynamics.simulate import Drive, ScenarioError
from perseus.errors import FileFormatError, PerseusError
from perseus.trajectory import Trajectory


def test_a_capture_without_its_time_column_names_the_columns_it_has():
    text = "time,V1_x_m,V1_y_m,V1_yaw_deg\n0,0,0,0\n0.01,0,0,0\n0.02,0,0,0\n"
    with pytest.raises(FileFormatError) as e:
        mocap.read_mapped("cap.csv", text)
    assert "capture has no time column 't_s' (columns: time, V1_x_m, V1_y_m, V1_yaw_deg)" in str(e.value)
    assert e.value.line == 1


def test_a_drive_mode_other_than_smooth_or_step_is_refused_by_name():
    traj = Trajectory(t_ms=[0, 1000], counts=[[2048, 2048, 2048, 1], [2100, 2048, 2048, 1]])
    with pytest.raises(ScenarioError, match="mode must be smooth or step, not 'sideways'"):
        Drive.from_trajectory(traj, "sideways")


def test_a_run_log_with_unknown_columns_says_which_it_expects():
    text = "# PERSEUS run log R00001: trajectory T, mode smooth\nt_ms,cycle,what\n"
    with pytest.raises(FileFormatError) as e:
        runlog.parse(text)
    assert ("unknown column line: expected %s (optionally ,sent)" % ",".join(runlog.BASE_COLUMNS)) in str(e.value)
    assert e.value.line == 2


def test_a_key_file_that_cannot_be_read_is_named(tmp_path):
    path = tmp_path / "none.key"
    with pytest.raises(arm.UsageError) as e:
        arm.read_key(str(path))
    assert str(e.value) == "--key-file: cannot read %s: No such file or directory" % path


def test_an_error_in_a_log_transcript_is_the_arms_answer():
    with pytest.raises(PerseusError) as e:
        arm.transcript_to_log("log R00001\nerror no such log\n", source="t.txt")
    assert "t.txt: the arm answered 'error no such log'" in str(e.value)


def _log(rows):
    lines = ["# PERSEUS run log R00001: trajectory T, mode smooth", ",".join(runlog.BASE_COLUMNS)]
    lines += ["%d,%d,%d,2048,2048,2048,1,2048,2048,2048,1,15" % r for r in rows]
    return runlog.parse("\n".join(lines) + "\n# end: %d samples, 0 dropped, 0 write errors\n" % len(rows))


def test_run_time_starts_at_zero_and_bridges_a_phase_change_by_cycles():
    # t_ms restarts at a phase change; the cycles between the rows (10 ms each) bridge it,
    # inside a phase t_ms counts (a 12 ms step stays 12 ms)
    log = _log([(500, 50, 1), (510, 51, 1), (520, 52, 1), (0, 53, 2), (12, 54, 2), (20, 55, 2), (0, 56, 3)])
    assert log.period_ms() == 10.0
    assert log.run_ms() == [0, 10, 20, 30, 42, 50, 60]
