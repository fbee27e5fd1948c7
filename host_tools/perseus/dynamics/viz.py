"""Top-down pictures of a prediction: the spacecraft's path and an animation.

matplotlib with the Agg backend (no display); GIF through pillow, MP4 through
ffmpeg when it is installed.
"""
import math
import shutil

import numpy as np

from .params import load_params


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _to_world(pose, pts):
    """Points (n, 2) of a body frame to the world, pose = (x, y, yaw CCW rad)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    pts = np.asarray(pts, float)
    return np.stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]], axis=1)


def square(pose, side):
    """Closed outline (5, 2) of a square body."""
    h = side / 2
    return _to_world(pose, [(-h, -h), (h, -h), (h, h), (-h, h), (-h, -h)])


def arm_points(p, base_pose, joints_rad):
    """Mount, R0, R1, R2 and tip in the world (5, 2)."""
    a = np.cumsum(joints_rad)
    pts = [(0.0, p.base.mount_offset_m), (0.0, p.base.mount_offset_m + p.arm.root_offset_m)]
    for L, ai in zip([link.length_m for link in p.arm.links], a):
        x, y = pts[-1]
        pts.append((x + L * math.sin(ai), y + L * math.cos(ai)))
    return _to_world(base_pose, pts)


def segments(res):
    """Index ranges [(start, stop)] of the result's continuous pieces (a toro coast that
    restarts from a changed state is a second piece: no line is drawn across it)."""
    cuts = [0] + list(getattr(res, "seams", []) or []) + [len(res.t)]
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


def _side2(res, p):
    return p.end_mass.side_m if res.scenario in ("free", "toro") else p.fss2.side_m


def _frame(ax, res, k, p, static):
    """Draw the bodies at sample k."""
    ax.plot(*square(res.v1[k], p.base.side_m).T, color="tab:blue", lw=1.5)
    arm = arm_points(p, res.v1[k], res.joints[k])
    ax.plot(arm[:, 0], arm[:, 1], "-o", color="tab:orange", lw=2, ms=3)
    if res.v2 is not None:
        ax.plot(*square(res.v2[k], _side2(res, p)).T, color="tab:red", lw=1.5)
    for seg in static:
        ax.plot(seg[:, 0], seg[:, 1], color="k", lw=3)


def _static(res, p):
    """Fixed things: the rail as a segment at the gripper's start."""
    if res.scenario != "rail":
        return []
    arm = arm_points(p, res.v1[0], res.joints[0])
    tip, before = arm[-1], arm[-2]
    d = (tip - before) / max(np.linalg.norm(tip - before), 1e-9)
    n = np.array([-d[1], d[0]])
    return [np.stack([tip - 0.3 * n, tip + 0.3 * n])]


def _limits(res, p):
    pts = [res.v1[:, :2], res.com]
    if res.v2 is not None:
        pts.append(res.v2[:, :2])
    allp = np.concatenate(pts)
    pad = 0.25 + 0.45
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    c, r = (lo + hi) / 2, max(hi - lo) / 2
    return (c[0] - r, c[0] + r), (c[1] - r, c[1] + r)


def plot_path(res, path, params=None, title=None):
    """A PNG: the bodies at start and end, V1's, V2's and the system CoM's paths."""
    p = params or load_params()
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    static = _static(res, p)
    for k, alpha in ((0, 0.35), (-1, 1.0)):
        ax.plot(*square(res.v1[k], p.base.side_m).T, color="tab:blue", lw=1.2, alpha=alpha)
        if res.v2 is not None:
            ax.plot(*square(res.v2[k], _side2(res, p)).T, color="tab:red", lw=1.2, alpha=alpha)
        arm = arm_points(p, res.v1[k], res.joints[k])
        ax.plot(arm[:, 0], arm[:, 1], "-", color="tab:orange", lw=2, alpha=alpha)
    for seg in static:
        ax.plot(seg[:, 0], seg[:, 1], color="k", lw=3, label="rail")
    for n, (a, b) in enumerate(segments(res)):
        first = n == 0
        ax.plot(res.v1[a:b, 0], res.v1[a:b, 1], color="tab:blue", label="V1 (PERSEUS FSS) centre" if first else None)
        if res.v2 is not None:
            ax.plot(res.v2[a:b, 0], res.v2[a:b, 1], color="tab:red",
                    label=("end mass centre" if res.scenario == "toro" else "V2 centre") if first else None)
        ax.plot(res.com[a:b, 0], res.com[a:b, 1], "--", color="k", lw=1, label="system CoM" if first else None)
        if not first:
            ax.plot(res.com[a, 0], res.com[a, 1], "x", color="k", ms=6, label="coast restarted (joints reset)")
    ka = int(np.searchsorted(res.t, res.actuation_end_s))
    ax.plot(res.v1[ka, 0], res.v1[ka, 1], "o", color="tab:blue", ms=4, label="end of actuation")
    xl, yl = _limits(res, p)
    ax.set_xlim(*xl)
    ax.set_ylim(*yl)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    tot = res.total
    ax.set_title(title or "%s (%s): V1 dX %+.3f m, dY %+.3f m, rotation %+.1f deg in %.1f s" % (
        res.scenario, res.mode, tot["v1_dx_m"], tot["v1_dy_m"], tot["v1_rot_deg"], tot["dt_s"]), fontsize=9)
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


SPEED_SCALE_M_S = 0.02    # a change of 2 cm/s of a body's speed counts as a radian of a joint
TIME_SHARE = 0.3          # this share of the frames is spread by time alone (a steady coast advances)


def frame_indices(res, frames=60):
    """Sample indices for an animation, dense where things move: the frames are spaced evenly
    in the accumulated change of the scene (joint angles, the bodies' turn, changes of their
    velocity), with a share spread by time so that a steady coast still advances."""
    dt = np.diff(res.t)
    safe = np.where(dt > 0, dt, np.inf)

    def speed_change(xy):
        v = np.diff(xy, axis=0) / safe[:, None]
        dv = np.hypot(*np.diff(v, axis=0).T)
        return np.concatenate([[0.0], dv]) / SPEED_SCALE_M_S
    m = np.abs(np.diff(res.joints, axis=0)).sum(axis=1) + np.abs(np.diff(res.v1[:, 2]))
    m = m + speed_change(res.v1[:, :2])
    if res.v2 is not None:
        m = m + speed_change(res.v2[:, :2]) + np.abs(np.diff(res.v2[:, 2]))
    for k in getattr(res, "seams", []) or []:
        m[max(k - 1, 0):k + 1] = 0.0           # a restart is not a motion
    dt = np.maximum(dt, 0.0)
    total_m, total_t = float(m.sum()), float(dt.sum())
    w = (TIME_SHARE / (1 - TIME_SHARE)) * total_m / total_t if total_m > 0 and total_t > 0 else 1.0
    s = np.concatenate([[0.0], np.cumsum(m + w * dt)])
    idx = np.searchsorted(s, np.linspace(0.0, s[-1], frames))
    return list(dict.fromkeys(int(min(i, len(res.t) - 1)) for i in idx))


def animate(res, path, params=None, fps=10):
    """A GIF (pillow) or MP4 (ffmpeg) of the FSS with the arm, seen from above."""
    p = params or load_params()
    plt = _mpl()
    from matplotlib import animation
    lower = path.lower()
    if lower.endswith(".mp4"):
        if not shutil.which("ffmpeg"):
            raise RuntimeError("an MP4 animation needs ffmpeg, which is not installed; ask for a .gif")
        writer = animation.FFMpegWriter(fps=fps)
    elif lower.endswith(".gif"):
        writer = None
    else:
        raise ValueError("animation file must end in .gif or .mp4: %s" % path)
    frames = frame_indices(res)
    xl, yl = _limits(res, p)
    fig, ax = plt.subplots(figsize=(4.5, 4.5), dpi=80)
    ax.set_xlim(*xl)
    ax.set_ylim(*yl)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    for seg in _static(res, p):
        ax.plot(seg[:, 0], seg[:, 1], color="k", lw=3)
    trail, = ax.plot([], [], color="tab:blue", lw=0.8)
    base, = ax.plot([], [], color="tab:blue", lw=1.5)
    arm, = ax.plot([], [], "-o", color="tab:orange", lw=2, ms=3)
    other, = ax.plot([], [], color="tab:red", lw=1.5)
    side2 = _side2(res, p)
    title = ax.set_title("", fontsize=8)

    def draw(k):
        start = max([a for a, b in segments(res) if a <= k] or [0])
        trail.set_data(res.v1[start:k + 1, 0], res.v1[start:k + 1, 1])
        base.set_data(*square(res.v1[k], p.base.side_m).T)
        pts = arm_points(p, res.v1[k], res.joints[k])
        arm.set_data(pts[:, 0], pts[:, 1])
        if res.v2 is not None:
            other.set_data(*square(res.v2[k], side2).T)
        phase = "actuation" if res.t[k] <= res.actuation_end_s + 1e-9 else "coast"
        title.set_text("%s (%s) t = %.2f s, %s" % (res.scenario, res.mode, res.t[k], phase))
        return trail, base, arm, other, title
    if writer is None:
        # GIF: draw the axes once, then only the moving artists on a copy of it
        # (a full redraw per frame costs ten times as much, in the tick labels)
        from PIL import Image
        for a in (trail, base, arm, other, title):
            a.set_animated(True)
        fig.canvas.draw()
        bg = fig.canvas.copy_from_bbox(fig.bbox)
        images = []
        for k in frames:
            fig.canvas.restore_region(bg)
            for a in draw(k):
                ax.draw_artist(a)
            fig.canvas.blit(fig.bbox)
            rgba = np.asarray(fig.canvas.buffer_rgba())
            images.append(Image.fromarray(rgba[..., :3].copy()).convert("P", palette=Image.ADAPTIVE, colors=64))
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    else:
        anim = animation.FuncAnimation(fig, draw, frames=frames)
        anim.save(path, writer=writer, dpi=70)
    plt.close(fig)
    return len(frames)
