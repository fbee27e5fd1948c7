"""Capture files (perseus.dynamics.mocap) on what `make mutants` found
untested (docs/testing.md): a Vicon-layout capture keeps positions to the
micrometre, and an unreadable capture is an error saying why."""
import math

import numpy as np
import pytest

from perseus.dynamics import mocap
from perseus.errors import FileFormatError


def test_a_vicon_capture_keeps_positions_to_the_micrometre(tmp_path):
    t = np.array([0.0, 0.01, 0.02])
    pose = np.array([[0.1234567, -0.0456789, 0.1], [0.1234567, -0.0456789, 0.1], [0.2000004, 0.0000016, 0.2]])
    path = str(tmp_path / "cap.csv")
    mocap.write_capture(path, t, {"FSS1": pose}, fmt="vicon")
    b = mocap.read_capture(path, fmt="vicon")["FSS1"]
    assert b.x == pytest.approx(pose[:, 0], abs=0.6e-6)
    assert b.y == pytest.approx(pose[:, 1], abs=0.6e-6)
    assert b.yaw == pytest.approx(pose[:, 2], abs=math.radians(0.6e-4))


def test_an_unreadable_capture_is_an_error_saying_why(tmp_path):
    with pytest.raises(FileFormatError) as e:
        mocap.read_capture(str(tmp_path / "none.csv"))
    assert "cannot read capture: No such file or directory" in str(e.value) and "%s" not in str(e.value)


def test_a_vicon_column_names_its_subject():
    # Vicon's 'Subject:Segment': the body is the subject, with or without a segment
    assert mocap._body_name("Global Angle FSS1:root") == "FSS1"
    assert mocap._body_name(" FSS2 ") == "FSS2"
