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


PTRJ = ("PTRJ 1\nname P\nactuators 1 2 3 4\nunits ms count\nwaypoints 3\n"
        "0 2048 2048 2048 1\n500 2300 1900 2100 800\n1250 2048 2048 2048 1\nend\n")


def _plotted(monkeypatch, tmp_path):
    """plot_trajectory on a 3-waypoint file, and the figure it drew."""
    from perseus import trajectory
    figs = []
    real = plot.plt.figure

    def keep(*args, **kwargs):
        figs.append(real(*args, **kwargs))
        return figs[-1]
    monkeypatch.setattr(plot.plt, "figure", keep)
    plot.plot_trajectory(trajectory.read(PTRJ), str(tmp_path / "p.png"))
    return figs[0]


def test_the_joints_and_the_gripper_have_their_own_panels(monkeypatch, tmp_path):
    fig = _plotted(monkeypatch, tmp_path)
    by_axis = {ax.get_ylabel(): [ln.get_label() for ln in ax.get_lines()] for ax in fig.axes}
    assert [l for l in by_axis["joint angle (deg)"] if "PCHIP" in l] == ["R0 (PCHIP)", "R1 (PCHIP)", "R2 (PCHIP)"]
    assert [l for l in by_axis["gripper (deg)"] if "PCHIP" in l] == ["GRIP (PCHIP)"]


def test_the_waypoint_markers_are_at_the_waypoints_times_in_seconds(monkeypatch, tmp_path):
    fig = _plotted(monkeypatch, tmp_path)
    ax = [a for a in fig.axes if a.get_ylabel() == "joint angle (deg)"][0]
    markers = [ln for ln in ax.get_lines() if ln.get_marker() not in (None, "None", "") and len(ln.get_xdata()) == 3]
    assert len(markers) == 3
    for ln in markers:
        assert list(ln.get_xdata()) == pytest.approx([0.0, 0.5, 1.25])


def test_the_top_view_is_centred_on_the_arms_root_and_holds_the_arm(monkeypatch, tmp_path):
    fig = _plotted(monkeypatch, tmp_path)
    ax = [a for a in fig.axes if a.get_xlabel() == "x along the face (m)"][0]
    lo, hi = ax.get_xlim()
    assert lo == pytest.approx(-hi) and hi > 0
    for ln in ax.get_lines():
        x = ln.get_xdata()
        if ln.get_label() == "gripper tip path" or ln.get_marker() == "o":
            assert lo <= min(x) and max(x) <= hi
