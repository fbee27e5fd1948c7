"""The link-crossing test (perseus.kinematics.segments_intersect) on what `make
mutants` found untested (docs/testing.md): its side tolerance scales with the
two links' lengths only, not with where they are."""
import numpy as np

from perseus import kinematics as K


def _cross(shift):
    # a-b: 1 m along x; c-d: 100 m, at a slope of 2e-4, crossing a-b at its middle.
    # c and d sit 0.01 m off a-b's line (beyond 1e-5 * 100 m), a and b 1e-4 m off c-d's
    # (1e-4 * 100 m = 0.01 beyond 1e-5 * 1 m * 100 m): a crossing, by a factor of 10
    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    c, d = np.array([0.5 - 50.0, -0.01]), np.array([0.5 + 50.0, 0.01])
    s = np.array(shift, float)
    return bool(K.segments_intersect(a + s, b + s, c + s, d + s))


def test_a_crossing_is_one_wherever_the_links_are():
    assert _cross((0.0, 0.0)) is True
    assert _cross((100.0, 0.0)) is True
    assert _cross((-40.0, 75.0)) is True


def test_a_crossing_within_the_tolerance_is_none_wherever_the_links_are():
    a, b = np.array([100.0, 0.0]), np.array([101.0, 0.0])
    c, d = np.array([100.5 - 50.0, -0.0005]), np.array([100.5 + 50.0, 0.0005])   # 5e-4 m < 1e-5 * 100 m
    assert not K.segments_intersect(a, b, c, d)
    assert not K.segments_intersect(a - 100.0, b - 100.0, c - 100.0, d - 100.0)
