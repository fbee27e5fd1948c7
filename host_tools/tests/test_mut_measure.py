"""Table 6's measurement from a capture (perseus.dynamics.measure) on what
`make mutants` found untested (docs/testing.md): a value interpolated across
lost frames, the motion's onset between two frames, and the centre of mass's
displacement of two bodies."""
import math

import numpy as np
import pytest

from perseus.dynamics import measure
from perseus.dynamics.mocap import Body


def test_a_value_across_lost_frames_is_interpolated_between_the_frames_around_it():
    t = np.arange(0, 3, 0.01)
    x = 0.1 * t
    x[100:140] = np.nan                              # 1.00-1.39 s lost (0.4 s, under MAX_LOST_S)
    b = Body("V1", t, x, np.zeros_like(t), np.zeros_like(t))
    assert measure.value_at(b, 1.2)[0] == pytest.approx(0.12, abs=1e-9)


def test_the_onset_is_interpolated_between_the_frames_around_the_threshold():
    # at rest for 1 s, then 8 mm/s: 10 mm away at 2.25 s, between the frames at 2.2 and 2.3 s
    t = np.round(np.arange(0, 4, 0.1), 6)
    xy = np.stack([np.where(t > 1.0, 0.008 * (t - 1.0), 0.0), np.zeros_like(t)], axis=1)
    assert measure.onset(t, xy, threshold=0.010) == pytest.approx(2.25, abs=1e-6)


def test_the_centre_of_mass_moves_by_the_mass_weighted_mean_of_the_bodies():
    t = np.arange(0, 4, 0.01)
    v1 = Body("V1", t, 0.5 + 0.05 * t, -0.2 + 0.0 * t, np.zeros_like(t))     # V1 drifts along x
    v2 = Body("V2", t, 1.0 + 0.0 * t, 0.3 - 0.02 * t, np.zeros_like(t))      # V2 along -y
    rows, total = measure.measured_rows(v1, v2, 0.5, 1.0, 3.5, 10.0, 30.0)
    assert total["com_dx_m"] == pytest.approx(0.05 * 3.0 * 10 / 40, abs=1e-9)
    assert total["com_dy_m"] == pytest.approx(-0.02 * 3.0 * 30 / 40, abs=1e-9)
    assert [r["name"] for r in rows] == ["actuation", "coast"]
    assert rows[0]["com_dx_m"] == pytest.approx(0.05 * 1.0 * 10 / 40, abs=1e-9)


def test_a_capture_ending_with_the_actuation_has_no_coast_row():
    t = np.arange(0, 4, 0.01)
    v1 = Body("V1", t, 0.05 * t, np.zeros_like(t), np.zeros_like(t))
    rows, total = measure.measured_rows(v1, None, 0.5, 1.0, 1.5, 10.0, 30.0)
    assert [r["name"] for r in rows] == ["actuation"] and total["dt_s"] == 1.0
    rows, _ = measure.measured_rows(v1, None, 0.5, 1.0, 1.6, 10.0, 30.0)
    assert [r["name"] for r in rows] == ["actuation", "coast"] and rows[1]["dt_s"] == pytest.approx(0.1)


def test_a_value_just_past_the_last_frame_is_the_last_frames():
    t = np.arange(0, 3, 0.01)
    x = 0.1 * t
    x[t > 2.0] = np.nan                                 # lost after 2.0 s, for under MAX_LOST_S
    b = Body("V1", t, x, np.zeros_like(t), np.zeros_like(t))
    assert measure.value_at(b, 2.3)[0] == pytest.approx(0.1 * t[x == x][-1], abs=1e-12)
