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


def test_a_runs_plan_is_drawn_from_the_runs_start_to_its_end(monkeypatch, tmp_path):
    from perseus import runlog, trajectory
    text = ("# PERSEUS run log R00003: trajectory P, mode smooth\n"
            "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,"
            "health,sent\n0,0,1,0,0,0,0,2048,2048,2048,1,15,0\n"
            + "".join("%d,%d,2,2048,2048,2048,1,2048,2048,2048,1,15,1\n" % (10 * k, k) for k in range(1, 20))
            + "# end: 20 samples, 0 dropped, 0 write errors\n")
    log = runlog.parse(text)
    plan = trajectory.read(PTRJ)
    drawn = {}
    monkeypatch.setattr(plot, "plot_goal_present", lambda path, title, t, goal, present, overlay: drawn.update(
        overlay=overlay))
    plot.plot_run(log, str(tmp_path / "r.png"), plan)
    t0 = plot.run_series(log)[3]
    ts, counts = drawn["overlay"]
    assert (ts[0], ts[-1]) == pytest.approx((t0, t0 + 1.25))
    assert counts[0] == pytest.approx([2048, 2048, 2048, 1])


def test_the_arm_snapshots_label_the_first_and_the_last_instant(monkeypatch, tmp_path):
    """Of the 9 snapshots (0 to 1.25 s) only the first and the last carry a time label."""
    fig = _plotted(monkeypatch, tmp_path)
    ax = [a for a in fig.axes if a.get_xlabel() == "x along the face (m)"][0]
    arms = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert len(arms) == 9
    assert [ln.get_label() for ln in arms if not ln.get_label().startswith("_")] == ["t = 0.00 s", "t = 1.25 s"]
    assert arms[0].get_label() == "t = 0.00 s" and arms[-1].get_label() == "t = 1.25 s"
