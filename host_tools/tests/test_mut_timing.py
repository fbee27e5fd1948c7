"""The host's time scalings (perseus.timing) on what `make mutants` found
untested (docs/testing.md): only derivatives 0..2 of a PCHIP curve exist, and
the quintic's peak acceleration the ramps are sized by is the curve's own."""
import numpy as np
import pytest

from perseus import timing


def test_a_pchip_derivative_above_the_second_is_refused():
    t, c = [0.0, 1.0, 2.0], [0.0, 10.0, 5.0]
    assert timing.pchip_eval(t, c, 0.5, derivative=2) == pytest.approx(timing.pchip_eval(t, c, 0.5, 2))
    with pytest.raises(ValueError, match="derivative must be 0, 1 or 2"):
        timing.pchip_eval(t, c, 0.5, derivative=3)


def test_the_quintics_peak_rate_and_acceleration_are_the_curves_own():
    s = np.linspace(0.0, 1.0, 200001)
    ds = s[1] - s[0]
    q = timing.quintic(s)
    rate = np.gradient(q, ds)
    acc = np.gradient(rate, ds)
    assert np.max(np.abs(rate)) == pytest.approx(timing.QUINTIC_PEAK_RATE, rel=1e-6)
    assert np.max(np.abs(acc[10:-10])) == pytest.approx(timing.QUINTIC_PEAK_ACCEL, rel=1e-5)
