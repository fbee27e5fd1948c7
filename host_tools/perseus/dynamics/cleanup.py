"""A motion capture that does not lie silently: frames that no floating FSS can
produce are found, repaired where the cause is clear, dropped otherwise, and
every change is said (host-side; analyse_run.py and identify.py).

A frame is judged against the body's own recent motion: from the last good
frames (position, velocity, yaw, yaw rate) the next pose is predicted, and a
frame further from it than the noise plus what the largest acceleration could
do in the time between is not physical. Bounds (an FSS pushed by the arm, with
a wide margin: the model's step push peaks at 1.2 m/s^2 and 1.9 rad/s^2):

    linear  NOISE_M + A_MAX dt^2 / 2      A_MAX 3 m/s^2, NOISE_M 5 mm
    yaw     NOISE_DEG + ALPHA_MAX dt^2/2  ALPHA_MAX 20 rad/s^2, NOISE_DEG 2 deg

Repairs:
    swap   two bodies' frames exchanged (V1 where V2 should be and the other
           way round): swapped back
    flip   a symmetric marker set seen turned by 180 deg: turned back
    yaw    continuity is decided by the predicted rotation, not by the nearest
           branch (np.unwrap's rule, which a flip or a long loss of tracking
           turns into an error of whole turns)
Anything else is dropped (the frame becomes a lost frame) and counted.
"""
import math

import numpy as np

from .mocap import Body

A_MAX = 3.0
ALPHA_MAX = 20.0
NOISE_M = 0.005
NOISE_DEG = 2.0
HISTORY = 5                 # good frames back for the velocity estimate


class _Track:
    """The good frames so far of one body and its prediction."""

    def __init__(self):
        self.t, self.p, self.yaw = [], [], []

    def predict(self, t):
        if not self.t:
            return None
        k = max(0, len(self.t) - 1 - HISTORY)
        dt_h = self.t[-1] - self.t[k]
        v = (self.p[-1] - self.p[k]) / dt_h if dt_h > 0 else np.zeros(2)
        w = (self.yaw[-1] - self.yaw[k]) / dt_h if dt_h > 0 else 0.0
        dt = t - self.t[-1]
        return self.p[-1] + v * dt, self.yaw[-1] + w * dt, dt

    def add(self, t, p, yaw):
        self.t.append(t)
        self.p.append(np.asarray(p, float))
        self.yaw.append(yaw)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _fits(track, t, p, yaw):
    """(position ok, yaw as continued or None, flipped) of a frame against a track."""
    pred = track.predict(t)
    if pred is None:
        return True, yaw, False
    pp, py, dt = pred
    pos_ok = float(np.hypot(*(np.asarray(p) - pp))) <= NOISE_M + 0.5 * A_MAX * dt * dt
    tol = math.radians(NOISE_DEG) + 0.5 * ALPHA_MAX * dt * dt
    d = _wrap(yaw - py)
    if abs(d) <= tol:
        return pos_ok, py + d, False
    d2 = _wrap(yaw + math.pi - py)
    if abs(d2) <= tol:
        return pos_ok, py + d2, True
    return pos_ok, None, False


def _runs(ts):
    """'12.30-12.33 s' pieces of a sorted list of times (runs of neighbouring frames)."""
    out, start, prev = [], None, None
    for t in ts:
        if start is None:
            start = prev = t
        elif t - prev > 0.05:
            out.append((start, prev))
            start = t
        prev = t
    if start is not None:
        out.append((start, prev))
    return ", ".join("%.2f s" % a if a == b else "%.2f-%.2f s" % (a, b) for a, b in out)


def clean(bodies):
    """Clean bodies (a list of Body on one time base): (new bodies, [what was repaired]).

    With two bodies, frames whose labels are exchanged (each fits the other's track, one
    of them possibly lost) are swapped back."""
    n = len(bodies[0].t)
    t = bodies[0].t
    out = [Body(b.name, b.t.copy(), b.x.copy(), b.y.copy(), b.yaw.copy()) for b in bodies]
    tracks = [_Track() for _ in bodies]
    swapped, flipped = [], [[] for _ in bodies]
    dropped = [[] for _ in bodies]
    for k in range(n):
        poses = [(b.x[k], b.y[k], b.yaw[k]) for b in bodies]
        valid = [all(np.isfinite(v)) for v in poses]
        if len(bodies) == 2 and any(valid):
            # the frames' labels are swapped when the swapped reading explains every
            # tracked frame and the given one does not (one of the two may be lost)
            def fit(i, j):
                ok, cyaw, _ = _fits(tracks[j], t[k], poses[i][:2], poses[i][2])
                return not valid[i] or (ok and cyaw is not None)
            if fit(0, 1) and fit(1, 0) and not (fit(0, 0) and fit(1, 1)):
                poses = [poses[1], poses[0]]
                valid = [valid[1], valid[0]]
                swapped.append(float(t[k]))
        for i, b in enumerate(out):
            if not valid[i]:
                b.x[k] = b.y[k] = b.yaw[k] = math.nan
                continue
            x, y, yaw = poses[i]
            pos_ok, cyaw, flip = _fits(tracks[i], t[k], (x, y), yaw)
            if not pos_ok or cyaw is None:
                b.x[k] = b.y[k] = b.yaw[k] = math.nan
                dropped[i].append(float(t[k]))
                continue
            if flip:
                flipped[i].append(float(t[k]))
            b.x[k], b.y[k], b.yaw[k] = x, y, cyaw
            tracks[i].add(t[k], (x, y), cyaw)
    notes = []
    if swapped:
        notes.append("%s and %s were swapped in %d frame(s) (%s): swapped back" % (
            bodies[0].name, bodies[1].name, len(swapped), _runs(swapped)))
    for i, b in enumerate(bodies):
        if flipped[i]:
            notes.append("%s was seen turned by 180 deg in %d frame(s) (%s, a marker flip): turned back" % (
                b.name, len(flipped[i]), _runs(flipped[i])))
        if dropped[i]:
            notes.append("%s: %d frame(s) no FSS can produce dropped (%s)" % (b.name, len(dropped[i]),
                                                                              _runs(dropped[i])))
    return out, notes
