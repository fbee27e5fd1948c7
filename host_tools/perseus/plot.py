"""Figures (matplotlib, Agg): a trajectory's channels over time and the arm
in the plane; the workspace map."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt                     # noqa: E402
from matplotlib.patches import Rectangle             # noqa: E402
import numpy as np                                   # noqa: E402

from . import kinematics, units                      # noqa: E402
from .workspace import workspace                     # noqa: E402

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")


def _body(ax, geo):
    """Draw the spacecraft body box."""
    ax.add_patch(Rectangle((geo.body_xmin, geo.body_ymin), geo.body_xmax - geo.body_xmin,
                           geo.body_ymax - geo.body_ymin, facecolor="0.85", edgecolor="0.3",
                           hatch="//", label="spacecraft body"))


# R0-R2 often move alike (the swing preset moves them together): a line style,
# width and marker each, so lines on top of one another stay distinguishable
STYLES = ({"ls": "-", "lw": 2.6, "marker": "o"}, {"ls": "--", "lw": 2.0, "marker": "s"},
          {"ls": ":", "lw": 2.0, "marker": "^"}, {"ls": "-", "lw": 1.6, "marker": "D"})


def _lines(fig):
    """(axis label, line label, style) of every labelled line: what a test can check."""
    out = []
    for ax in fig.axes:
        for ln in ax.get_lines():
            if not ln.get_label().startswith("_"):
                out.append((ax.get_ylabel(), ln.get_label(),
                            (ln.get_linestyle(), ln.get_color(), ln.get_linewidth(), ln.get_marker())))
    return out


def plot_trajectory(traj, path, violations=(), snapshots=9, geo=kinematics.GEOMETRY):
    """Write a PNG: joint angles over time (the gripper in its own panel, off the
    limit lines), and the arm at several instants. Returns the labelled lines."""
    fig = plt.figure(figsize=(13, 6.5))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.3, 1], height_ratios=[3, 1])
    ax_t = fig.add_subplot(gs[0, 0])
    ax_g = fig.add_subplot(gs[1, 0], sharex=ax_t)
    ax_xy = fig.add_subplot(gs[:, 1])
    t_end = max(traj.duration_ms, 1)
    tq = np.linspace(0, t_end, 600)
    curve = traj.curve(tq)
    tw = np.asarray(traj.t_ms) / 1000.0
    for ch in range(4):
        ax = ax_t if ch < 3 else ax_g
        st = STYLES[ch]
        ax.plot(tq / 1000, units.count_to_deg(ch, curve[:, ch]), color=COLORS[ch], ls=st["ls"], lw=st["lw"],
                label=f"{units.CHANNELS[ch]} (PCHIP)")
        ax.plot(tw, units.count_to_deg(ch, traj.channel(ch)), st["marker"], ms=4, color=COLORS[ch],
                mfc="none" if ch else COLORS[ch])
    ax_t.axhline(90, color="r", ls=(0, (1, 3)), lw=1)
    ax_t.axhline(-90, color="r", ls=(0, (1, 3)), lw=1, label="joint limits (+-90)")
    for v in violations:
        if v.t_ms is not None:
            ax_t.axvline(v.t_ms / 1000, color="r", alpha=0.3)
    ax_g.set_xlabel("time (s)")
    ax_t.set_ylabel("joint angle (deg)")
    ax_g.set_ylabel("gripper (deg)")
    ax_g.set_ylim(-10, 100)
    ax_g.set_yticks([0, 90], ["0 open", "90 closed"])
    ax_t.set_title(f"{traj.name or traj.source}: {traj.n} waypoints (markers), "
                   f"{traj.duration_ms / 1000:.2f} s")
    for ax in (ax_t, ax_g):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")

    _body(ax_xy, geo)
    dense = np.linspace(0, t_end, 400)
    goals = traj.commanded(dense)
    deg = np.stack([units.joint_count_to_deg(goals[:, j]) for j in range(3)], axis=1)
    pts = kinematics.fk_deg(deg, geo)
    ax_xy.plot(pts[:, 3, 0], pts[:, 3, 1], "-", color="tab:red", lw=1.2, label="gripper tip path")
    cmap = plt.get_cmap("viridis")
    for i, tt in enumerate(np.linspace(0, t_end, snapshots)):
        g = traj.commanded(tt)
        p = kinematics.fk_deg([units.joint_count_to_deg(g[j]) for j in range(3)], geo)
        col = cmap(i / max(snapshots - 1, 1))
        ax_xy.plot(p[:, 0], p[:, 1], "-o", color=col, ms=3, lw=2,
                   label=f"t = {tt / 1000:.2f} s" if i in (0, snapshots - 1) else None)
    ax_xy.plot([geo.body_xmin - 0.1, geo.body_xmax + 0.1], [0, 0], "k-", lw=1)
    ax_xy.set_aspect("equal")
    ax_xy.set_xlim(-0.45, 0.45)
    ax_xy.set_ylim(-0.32, 0.48)
    ax_xy.set_xlabel("x along the face (m)")
    ax_xy.set_ylabel("y outward normal (m)")
    ax_xy.set_title("arm in the plane (compass convention: 0 = +y)")
    ax_xy.grid(alpha=0.3)
    ax_xy.legend(fontsize=8, loc="lower left")
    status = "SAFE" if not violations else f"UNSAFE: {len(violations)} violation(s)"
    fig.suptitle(status, color="green" if not violations else "red")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    lines = _lines(fig)
    plt.close(fig)
    return lines


def plot_goal_present(path, title, t, goal, present, plan=None):
    """Write a PNG of a run in degrees: per channel the goal sent and the present
    position (and the plan, if given), and a tracking-error panel (present - goal
    of R0-R2). t: seconds (N); goal, present: counts (N x 4), NaN where no goal
    was sent; plan: (t seconds, counts M x 4) or None. Returns the labelled lines."""
    t = np.asarray(t, dtype=float)
    goal = np.asarray(goal, dtype=float)
    present = np.asarray(present, dtype=float)
    fig, axes = plt.subplots(5, 1, figsize=(10, 11), sharex=True,
                             gridspec_kw={"height_ratios": [2, 2, 2, 1.3, 2]})
    for ch in range(4):
        ax = axes[ch]
        if plan is not None:
            ax.plot(plan[0], units.count_to_deg(ch, np.asarray(plan[1], dtype=float)[:, ch]), color="0.55",
                    lw=3.5, alpha=0.6, label="plan (file)")
        ax.plot(t, units.count_to_deg(ch, goal[:, ch]), color=COLORS[ch], lw=1.6, label="goal (sent)")
        ax.plot(t, units.count_to_deg(ch, present[:, ch]), color="k", ls="--", lw=1.0, label="present")
        name = "gripper" if ch == 3 else units.CHANNELS[ch]
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    ax = axes[4]
    for ch in range(3):
        err = units.count_to_deg(ch, present[:, ch]) - units.count_to_deg(ch, goal[:, ch])
        st = STYLES[ch]
        ax.plot(t, err, color=COLORS[ch], ls=st["ls"], lw=st["lw"] / 1.6, label=f"{units.CHANNELS[ch]}")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_ylabel("tracking error (deg)")
    ax.set_title("tracking error: present - goal", fontsize=9)
    ax.legend(fontsize=8, loc="best", ncol=3)
    ax.grid(alpha=0.3)
    ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    lines = _lines(fig)
    plt.close(fig)
    return lines


def run_series(log):
    """(t s, goal counts N x 4 with NaN before the first sent goal, present N x 4,
    trajectory start s) of a RunLog (perseus.runlog)."""
    t = np.asarray(log.run_ms(log.period_ms()), dtype=float) / 1000.0
    cols = ("r0", "r1", "r2", "grip")
    goal = np.array([[r["goal_" + c] for c in cols] for r in log.rows], dtype=float)
    present = np.array([[r["present_" + c] for c in cols] for r in log.rows], dtype=float)
    if log.has_sent:
        sent = np.array([r["sent"] for r in log.rows]) == 1
        first = int(np.argmax(sent)) if sent.any() else len(sent)
        goal[:first] = np.nan        # no goal written yet: not a position
    starts = [t[i] for i, r in enumerate(log.rows) if r["phase"] in (2, 3)]
    return t, goal, present, (starts[0] if starts else t[0] if len(t) else 0.0)


def plot_run(log, path, plan=None):
    """A run log (and the trajectory file it ran, if given) as plot_goal_present()."""
    t, goal, present, t0 = run_series(log)
    overlay = None
    if plan is not None:
        tq = np.linspace(0, max(plan.duration_ms, 1), 600)
        overlay = (t0 + tq / 1000.0, plan.curve(tq))
    return plot_goal_present(path, f"{log.log_name}: {log.trajectory} ({log.mode}), {log.result()}",
                             t, goal, present, overlay)


def plot_workspace(path, step_rad=0.15, clearance=0.03, geo=kinematics.GEOMETRY):
    """Write a PNG: gripper tip positions of every safe joint combination."""
    ok, bad, _ = workspace(step_rad, clearance=clearance, geo=geo)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    _body(ax, geo)
    ax.plot(bad[:, 0], bad[:, 1], ".", ms=1.5, color="0.7", label=f"keep-out ({len(bad)})")
    ax.plot(ok[:, 0], ok[:, 1], ".", ms=2, color="tab:blue", label=f"reachable ({len(ok)})")
    ax.plot([0], [geo.root_offset], "k^", label="R0 axis")
    ax.set_aspect("equal")
    ax.set_xlabel("x along the face (m)")
    ax.set_ylabel("y outward normal (m)")
    ax.set_title(f"PERSEUS workspace: gripper tip, joints +-90 deg every {step_rad} rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return len(ok), len(bad)
