"""The figures' drawing helpers (perseus.plot) on what `make mutants` found
untested (docs/testing.md): the spacecraft body box spans the geometry's box."""
import matplotlib.pyplot as plt
import pytest

from perseus import kinematics, plot


def test_the_body_box_is_drawn_over_the_geometrys_extent():
    geo = kinematics.Geometry(body_xmin=-0.3, body_xmax=0.2, body_ymin=-0.5, body_ymax=-0.1)
    fig, ax = plt.subplots()
    try:
        plot._body(ax, geo)
        assert len(ax.patches) == 1
        box = ax.patches[0]
        assert box.get_label() == "spacecraft body"
        assert box.get_xy() == pytest.approx((-0.3, -0.5))
        assert (box.get_width(), box.get_height()) == pytest.approx((0.5, 0.4))
    finally:
        plt.close(fig)
