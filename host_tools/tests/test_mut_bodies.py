"""The arm's rigid bodies (perseus.dynamics.bodies) on what `make mutants`
found untested (docs/testing.md): a plate's in-plane inertia."""
import pytest

from perseus.dynamics import bodies


def test_a_square_plates_inertia_is_that_of_a_box():
    # a box a x a x t of mass m: Izz = m (a^2 + a^2) / 12, Ixx = Iyy = m (a^2 + t^2) / 12
    m, a, t = 1.5, 0.30, 0.02
    izz = m * (a * a + a * a) / 12
    assert bodies.plate_inertia(m, izz, t) == pytest.approx((m * (a * a + t * t) / 12, m * (a * a + t * t) / 12, izz))
