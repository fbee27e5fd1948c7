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
