"""Plots a lab reads at a glance (issue 24 §7): degrees throughout, a
tracking-error panel, plan vs run from a real run log, distinguishable lines
(the swing preset moves R0-R2 alike; the gripper sat on the +90 limit line)."""
import numpy as np

from perseus import maneuver, plot, runlog
from perseus import trajectory as trj


def swing(tmp_path, run_gen):
    out = tmp_path / "swing.ptj"
    rc, _, err = run_gen("--preset", "swing", "-o", out)
    assert rc == 0, err
    return trj.read(str(out))


def test_the_swing_plot_keeps_every_line_apart(tmp_path, run_gen):
    lines = plot.plot_trajectory(swing(tmp_path, run_gen), str(tmp_path / "s.png"))
    chans = {lab: (ax, style) for ax, lab, style in lines if "PCHIP" in lab}
    assert len(chans) == 4
    joint_styles = [chans[c + " (PCHIP)"][1] for c in ("R0", "R1", "R2")]
    assert len(set(joint_styles)) == 3
    limit_axes = {ax for ax, lab, _ in lines if "limit" in lab}
    assert chans["GRIP (PCHIP)"][0] not in limit_axes


LOG = """# PERSEUS run log R00003: trajectory PUSH, mode smooth
t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health,sent
"""


def test_a_run_log_plots_in_degrees_with_the_plan_and_the_error(tmp_path, run_gen):
    rows = [(0, 0, 1, 0, 0, 0, 0, 2048, 2048, 2048, 1, 15, 0)]
    for k in range(1, 40):
        g = 2048 + 10 * k
        rows.append((10 * k, k, 2, g, 2048, 2048, 1, g - 5, 2048, 2048, 1, 15, 1))
    text = LOG + "".join(",".join(str(v) for v in r) + "\n" for r in rows)
    text += "# end: 40 samples, 0 dropped, 0 write errors\n"
    log = runlog.parse(text)
    t, goal, present, t0 = plot.run_series(log)
    assert np.isnan(goal[0]).all()          # the first sample's unsent goal is no position
    plan = swing(tmp_path, run_gen)
    lines = plot.plot_run(log, str(tmp_path / "run.png"), plan)
    axes = {ax for ax, _, _ in lines}
    assert all("(deg)" in ax for ax in axes)
    assert "tracking error (deg)" in axes
    assert any(lab == "plan (file)" for _, lab, _ in lines)
    assert (tmp_path / "run.png").stat().st_size > 1000


def test_perseus_plot_takes_a_run_log_and_a_trajectory(tmp_path, run_gen):
    from perseus.cli import main
    rows = [(10 * k, k, 2, 2048 + k, 2048, 2048, 1, 2048 + k, 2048, 2048, 1, 15, 1) for k in range(20)]
    p = tmp_path / "R00003.csv"
    p.write_text(LOG + "".join(",".join(str(v) for v in r) + "\n" for r in rows)
                 + "# end: 20 samples, 0 dropped, 0 write errors\n")
    assert main(["plot", str(p), "-o", str(tmp_path / "a.png")]) == 0
    tr = tmp_path / "sw.ptj"
    run_gen("--preset", "swing", "-o", tr)
    assert main(["plot", str(tr), "-o", str(tmp_path / "b.png")]) == 0
    assert (tmp_path / "a.png").exists() and (tmp_path / "b.png").exists()
