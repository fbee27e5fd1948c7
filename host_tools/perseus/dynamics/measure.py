"""Table 6 from a motion capture: align it with the run, measure the phases.

The run starts at the first sample of the run log's trajectory phase. The
capture has its own clock, so the two are aligned on the motion's onset: the
time V1 first moves ONSET_M away from where it rested, in the capture and in
the prediction driven by the same run log; the difference is the capture time
of the run's start (or give it with --start).

A value at a phase boundary is a straight-line fit to the valid frames
within WINDOW_S of it, evaluated at the boundary (noise; unlike a median it
does not lag a moving body where the window is one-sided, at the end of the
capture), interpolated across lost frames if the nearest valid frames are at
most MAX_LOST_S apart; a boundary inside a longer loss of tracking is an
error that says where.
"""
import math

import numpy as np

from ..errors import FileFormatError

ONSET_M = 0.010
ONSET_SMOOTH = 9           # frames averaged before the threshold is looked for (noise)
REST_S = 0.3
WINDOW_S = 0.05
MAX_LOST_S = 0.5


def _unwrap_valid(b):
    yaw = b.yaw.copy()
    v = b.valid()
    yaw[v] = np.unwrap(yaw[v])
    return yaw


def value_at(body, t, source="capture"):
    """(x, y, yaw) of a body at time t: windowed median, or interpolation over lost frames."""
    v = body.valid()
    if not v.any():
        raise FileFormatError("rigid body %s was never tracked" % body.name, source=source)
    tv = body.t[v]
    yaw = _unwrap_valid(body)[v]
    xs, ys = body.x[v], body.y[v]
    near = np.abs(tv - t) <= WINDOW_S
    if near.sum() >= 3 and np.ptp(tv[near]) > 0:
        dt = tv[near] - t
        A = np.stack([np.ones_like(dt), dt], axis=1)
        return np.array([np.linalg.lstsq(A, c[near], rcond=None)[0][0] for c in (xs, ys, yaw)])
    if near.any():
        return np.array([np.mean(xs[near]), np.mean(ys[near]), np.mean(yaw[near])])
    k = int(np.searchsorted(tv, t))
    if k == 0 or k == len(tv):
        if (k == 0 and tv[0] - t <= MAX_LOST_S) or (k == len(tv) and t - tv[-1] <= MAX_LOST_S):
            j = 0 if k == 0 else -1
            return np.array([xs[j], ys[j], yaw[j]])
        raise FileFormatError("rigid body %s is not tracked at %.2f s of the capture (tracked %.2f-%.2f s)" % (
            body.name, t, tv[0], tv[-1]), source=source)
    if tv[k] - tv[k - 1] > MAX_LOST_S:
        raise FileFormatError("rigid body %s lost tracking from %.2f s to %.2f s of the capture, across a phase "
                              "boundary at %.2f s" % (body.name, tv[k - 1], tv[k], t), source=source)
    w = (t - tv[k - 1]) / (tv[k] - tv[k - 1])
    return np.array([a[k - 1] + w * (a[k] - a[k - 1]) for a in (xs, ys, yaw)])


def onset(t, xy, threshold=ONSET_M, rest_s=REST_S):
    """First time a path (valid samples) is `threshold` away from its resting start."""
    ok = np.all(np.isfinite(xy), axis=1)
    t, xy = t[ok], xy[ok]
    if len(t) < 2:
        return None
    n = min(ONSET_SMOOTH, len(t))
    kernel = np.ones(n) / n
    xy = np.stack([np.convolve(np.pad(c, (n // 2, n - 1 - n // 2), mode="edge"), kernel, mode="valid")
                   for c in xy.T], axis=1)
    rest = xy[t <= t[0] + rest_s]
    p0 = np.median(rest, axis=0)
    dist = np.hypot(*(xy - p0).T)
    far = np.nonzero(dist > threshold)[0]
    if not len(far):
        return None
    k = int(far[0])
    if k == 0:
        return float(t[0])
    w = (threshold - dist[k - 1]) / (dist[k] - dist[k - 1])
    return float(t[k - 1] + w * (t[k] - t[k - 1]))


def measured_rows(v1, v2, t_start, t_act, t_end, m1, m2, joints_end=None, source="capture"):
    """Table 6 rows (actuation, coast) and the total from the capture."""
    bounds = [("actuation", t_start, t_start + t_act)]
    if t_end > t_start + t_act + 1e-6:
        bounds.append(("coast", t_start + t_act, t_end))
    rows = []
    for name, a, b in bounds + [("total", t_start, t_end)]:
        p1a, p1b = value_at(v1, a, source), value_at(v1, b, source)
        row = {"name": name, "dt_s": round(b - a, 6), "v1_dx_m": float(p1b[0] - p1a[0]),
               "v1_dy_m": float(p1b[1] - p1a[1]), "v1_rot_deg": float(math.degrees(p1b[2] - p1a[2])),
               "v2_dx_m": None, "v2_dy_m": None, "com_dx_m": None, "com_dy_m": None}
        if v2 is not None:
            p2a, p2b = value_at(v2, a, source), value_at(v2, b, source)
            row["v2_dx_m"] = float(p2b[0] - p2a[0])
            row["v2_dy_m"] = float(p2b[1] - p2a[1])
            ca = (m1 * p1a[:2] + m2 * p2a[:2]) / (m1 + m2)
            cb = (m1 * p1b[:2] + m2 * p2b[:2]) / (m1 + m2)
            row["com_dx_m"], row["com_dy_m"] = float(cb[0] - ca[0]), float(cb[1] - ca[1])
        if name != "total" and joints_end is not None:
            row["joints_end_deg"] = joints_end[name]
        rows.append(row)
    return rows[:-1], rows[-1]


def implied_force(total, mass):
    """External force (N) that moves the CoM by the total drift from rest at constant acceleration."""
    if total.get("com_dx_m") is None or not total["dt_s"] > 0:
        return None
    d = math.hypot(total["com_dx_m"], total["com_dy_m"])
    return mass * 2.0 * d / total["dt_s"] ** 2
