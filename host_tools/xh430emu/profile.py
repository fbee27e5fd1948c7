"""The actuator's profile generator: piecewise constant-acceleration motion.

Units inside the emulator: counts, counts/s, counts/s^2, seconds.
Register units (e-manual): velocity 0.229 rev/min, acceleration 214.577 rev/min^2.

Motor limits used where the e-manual says "as fast as the motor can"
(Profile Velocity 0, Profile Acceleration 0, stops): the XH430-W210-R's
no-load speed at 12 V, 50 rev/min, and an acceleration of 2.0e5 rev/min^2,
i.e. full speed in 15 ms (a stated modelling choice, not a datasheet value).
"""

import math

COUNTS_PER_REV = 4096
VEL_UNIT = 0.229 * COUNTS_PER_REV / 60.0            # counts/s per velocity unit (15.63)
ACC_UNIT = 214.577 * COUNTS_PER_REV / 3600.0        # counts/s^2 per accel unit (244.1)
MOTOR_MAX_VEL = 50.0 * COUNTS_PER_REV / 60.0        # 3413 counts/s
MOTOR_MAX_ACC = 2.0e5 * COUNTS_PER_REV / 3600.0     # 227 556 counts/s^2

# Moving Status bits 4-5: velocity profile type.
PROFILE_STEP = 0
PROFILE_RECTANGLE = 1
PROFILE_TRIANGLE = 2
PROFILE_TRAPEZOID = 3


class Trajectory(object):
    """A motion: segments (t_start, duration, p0, v0, a), then rest at the end."""

    __slots__ = ("segments", "kind", "t_start", "t_end", "p_end")

    def __init__(self, t_start, p_start, segments, kind=PROFILE_STEP):
        self.segments = segments
        self.kind = kind
        self.t_start = t_start
        if segments:
            ts, dur, p0, v0, a = segments[-1]
            self.t_end = ts + dur
            if math.isinf(dur):
                self.p_end = None
            else:
                self.p_end = p0 + v0 * dur + 0.5 * a * dur * dur
        else:
            self.t_end = t_start
            self.p_end = p_start

    def at(self, t):
        """(position, velocity) at time t."""
        segs = self.segments
        if not segs:
            return self.p_end, 0.0
        if t <= segs[0][0]:
            return segs[0][2], segs[0][3]
        for ts, dur, p0, v0, a in segs:
            if t < ts + dur:
                dt = t - ts
                return p0 + v0 * dt + 0.5 * a * dt * dt, v0 + a * dt
        return self.p_end, 0.0

    def done(self, t):
        """True once the profile has finished (never for velocity mode)."""
        return t >= self.t_end


def hold(t, p):
    """Standing still at p."""
    return Trajectory(t, p, [], PROFILE_STEP)


def _append(segs, t, p, v, a, dur):
    """Add one segment and return the state at its end."""
    if dur > 1e-12:
        segs.append((t, dur, p, v, a))
    return t + dur, p + v * dur + 0.5 * a * dur * dur, v + a * dur


def _velocity_segments(segs, t, p, v, goal, vmax, amax, depth=0):
    """Segments that reach goal at rest from (p, v); returns whether vmax was hit."""
    d_signed = goal - p
    if abs(d_signed) < 1e-9 and abs(v) < 1e-9:
        return True
    s = 1.0 if d_signed > 0 else -1.0
    if abs(d_signed) < 1e-9:
        s = -1.0 if v > 0 else 1.0
    u = v * s
    d = abs(d_signed)
    if depth < 3 and (u < 0 or u * u / (2 * amax) > d + 1e-9):
        # moving away, or too fast to stop in time: stop first, then come back
        dur = abs(v) / amax
        t, p, v = _append(segs, t, p, v, -amax if v > 0 else amax, dur)
        return _velocity_segments(segs, t, p, 0.0, goal, vmax, amax, depth + 1)
    u = max(u, 0.0)
    if u > vmax:
        t, p, v = _append(segs, t, p, v, -amax * s, (u - vmax) / amax)
        u = vmax
        vp = vmax
    else:
        vp = min(vmax, math.sqrt(amax * d + 0.5 * u * u))
        t, p, v = _append(segs, t, p, v, amax * s, (vp - u) / amax)
    d_done = abs(p - (goal - s * d))
    d_brake = vp * vp / (2 * amax)
    cruise = max(0.0, d - d_done - d_brake)
    if vp > 0:
        t, p, v = _append(segs, t, p, v, 0.0, cruise / vp)
        t, p, v = _append(segs, t, p, v, -amax * s, vp / amax)
    # land exactly on the goal despite rounding
    if segs:
        ts, dur, p0, v0, a = segs[-1]
        end = p0 + v0 * dur + 0.5 * a * dur * dur
        if abs(end - goal) > 1e-6 and abs(end - goal) < 1.0:
            segs[-1] = (ts, dur, p0 + (goal - end), v0, a)
    return vp >= vmax - 1e-9


def plan_velocity_based(t, p, v, goal, vmax, amax, kind_hint=None):
    """Trapezoid (or triangle) from the present state to goal at rest."""
    vmax = max(1e-6, vmax)
    segs = []
    hit = _velocity_segments(segs, t, p, v, goal, vmax, amax)
    if kind_hint is not None:
        kind = kind_hint
    else:
        kind = PROFILE_TRAPEZOID if hit else PROFILE_TRIANGLE
    traj = Trajectory(t, p, segs, kind)
    traj.p_end = goal if segs else p
    return traj


def plan_time_based(t, p, v, goal, total_s, accel_s):
    """Time-based profile: reach goal total_s after t, accelerating for accel_s."""
    if total_s <= 0:
        return plan_velocity_based(t, p, v, goal, MOTOR_MAX_VEL, MOTOR_MAX_ACC, PROFILE_STEP)
    ta = min(accel_s, total_s / 2.0)
    d = goal - p
    vp = (d - v * ta / 2.0) / (total_s - ta)
    if vp * d < 0 and abs(d) > 1e-9:
        return plan_velocity_based(t, p, v, goal, MOTOR_MAX_VEL, MOTOR_MAX_ACC)
    if abs(vp) > MOTOR_MAX_VEL:
        # the motor cannot keep the time: stretch the cruise to its speed limit
        vp = math.copysign(MOTOR_MAX_VEL, d)
        total_s = ta + (d - v * ta / 2.0) / vp
    segs = []
    tt, pp, vv = t, p, v
    if ta > 0:
        tt, pp, vv = _append(segs, tt, pp, vv, (vp - v) / ta, ta)
        tt, pp, vv = _append(segs, tt, pp, vp, 0.0, total_s - 2 * ta)
        tt, pp, vv = _append(segs, tt, pp, vp, -vp / ta, ta)
        kind = PROFILE_TRAPEZOID if total_s - 2 * ta > 1e-9 else PROFILE_TRIANGLE
    else:
        tt, pp, vv = _append(segs, tt, pp, vp, 0.0, total_s)
        kind = PROFILE_RECTANGLE
    traj = Trajectory(t, p, segs, kind)
    traj.p_end = goal
    return traj


def plan_velocity_mode(t, p, v, v_goal, amax):
    """Velocity control: ramp to v_goal, then keep turning."""
    segs = []
    dv = v_goal - v
    tt, pp, vv = _append(segs, t, p, v, math.copysign(amax, dv) if dv else 0.0, abs(dv) / amax)
    segs.append((tt, float("inf"), pp, v_goal, 0.0))
    return Trajectory(t, p, segs, PROFILE_TRAPEZOID)


def plan_stop(t, p, v, amax=MOTOR_MAX_ACC):
    """Brake to rest as hard as the motor can."""
    segs = []
    if abs(v) > 1e-9:
        _append(segs, t, p, v, -amax if v > 0 else amax, abs(v) / amax)
    traj = Trajectory(t, p, segs, PROFILE_STEP)
    return traj
