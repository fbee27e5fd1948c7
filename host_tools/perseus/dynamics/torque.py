"""Can the servos do it? Joint torques by inverse dynamics against the XH430's
torque-speed curve. Host-side (gen_traj.py check/gen, predict.py); the device
cannot do inverse dynamics, so the verdict travels in the file as a comment
line (torque_comment()).

The motion checked is the plan: each joint's PCHIP curve of the file
(docs/trajectory-format.md), in rad, with its first and second derivative.
The torques are what the servos must give for the joints to follow it exactly,
from MuJoCo's inverse dynamics (mj_inverse) on the model of model.py (the
rotor inertia included, as armature), in one of two settings:

    free   the base floats, the gripper holds the other FSS (the end mass):
           the base's motion follows from the joints' (no force on it), found
           by integrating the base's equations with the joints prescribed
    rail   the gripper holds a fixed rail while its goal is closed: the base is
           then carried by the joints (its pose follows from the tip staying
           put) and the rail's wrench on the tip is solved with the torques;
           after the gripper opens the tip keeps pushing on the rail as long
           as the contact force needed is a push, then the base floats free
           (the push maneuver's separation)

A static FSS resting on the table holds like a rail; a floating FSS held by
the gripper is the `free` setting with that FSS as the end mass.

Available torque (params.json "servo"): a DC gear motor's torque falls
linearly from stall at zero speed to nothing at the no-load speed,
tau_max(w) = stall * (1 - |w| / w_no_load), when the motor drives (torque and
speed the same sign); braking (opposite signs) the full stall torque is
assumed available.
"""
import binascii
import math
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np

from .. import units
from .model import build_model
from .params import load_params

RAD_PER_COUNT = 2.0 * math.pi / units.COUNTS_PER_REV
DT_S = 0.005                  # inverse-dynamics sample step
MAX_SAMPLES = 20000           # a long file is sampled coarser
# The goals are whole counts and the servo reads one count (0.088 deg): a motion
# within one count of the plan is the plan as far as the servo can tell. The
# PCHIP curve through counts has acceleration ripple below that (the swing
# preset's exact PCHIP needs 8.3/11.5/14.6 N m on a rail, its one-count smooth
# version 3.0/4.2/5.3 N m), which the servo cannot follow and so never demands.
RESOLUTION_COUNTS = 1.0
SETTINGS = ("free", "rail")
COMMENT_TAG = "torque-check"  # the file's verdict line starts with '# torque-check'


def available_torque(params, speed_rad_s, torque_sign=1.0):
    """The servo's torque at a joint speed (N m, >= 0): the linear curve when
    driving (torque along the speed), the stall torque when braking."""
    sv = params.servo
    w = np.asarray(speed_rad_s, float)
    s = np.asarray(torque_sign, float)
    driving = np.clip(sv.stall_torque_nm * (1.0 - np.abs(w) / sv.no_load_speed_rad_s), 0.0, None)
    return np.where(s * w > 0, driving, sv.stall_torque_nm)


@dataclass
class JointPeak:
    """One joint's figures over the maneuver."""
    joint: str
    peak_torque_nm: float
    peak_torque_t_s: float
    peak_speed_rad_s: float
    worst_fraction: float          # max over time of |required| / available
    worst_t_s: float
    worst_required_nm: float
    worst_available_nm: float
    worst_setting: str

    @property
    def margin(self):
        """1 - worst fraction: what is left under the curve (negative: beyond it)."""
        return 1.0 - self.worst_fraction

    def to_dict(self):
        d = dict(self.__dict__)
        d["margin"] = self.margin
        return d


@dataclass
class TorqueReport:
    """The torque check of one trajectory."""
    joints: List[JointPeak]
    settings: tuple
    stall_nm: float
    no_load_rad_s: float
    series: Dict[str, dict] = field(default_factory=dict)    # setting -> {"t", "tau", "qd"}
    separation_s: Dict[str, float] = field(default_factory=dict)

    @property
    def worst(self):
        """The joint closest to (or furthest beyond) the curve."""
        return max(self.joints, key=lambda j: j.worst_fraction)

    @property
    def feasible(self):
        return self.worst.worst_fraction <= 1.0

    def verdict(self):
        """'FEASIBLE ...' or 'INFEASIBLE: joint R2 at t = 0.75 s needs 14.6 N m, the servo gives 2.3 N m'."""
        w = self.worst
        if self.feasible:
            return ("FEASIBLE: every joint within the servo's torque-speed curve (worst %s at %.0f %% "
                    "of it, %s, t = %.3f s)" % (w.joint, 100 * w.worst_fraction, w.worst_setting, w.worst_t_s))
        return ("INFEASIBLE: joint %s at t = %.3f s (%s) needs %.2f N m, the servo gives %.2f N m at that "
                "speed (%.0f %% of the curve)" % (w.joint, w.worst_t_s, w.worst_setting, w.worst_required_nm,
                                                  w.worst_available_nm, 100 * w.worst_fraction))

    def text(self):
        """Per-joint table and the verdict."""
        lines = ["torque check (inverse dynamics, settings %s; XH430 curve %.2f N m stall, %.2f rad/s no load):"
                 % ("/".join(self.settings), self.stall_nm, self.no_load_rad_s),
                 "  joint  peak torque     at     peak speed  of curve  margin  setting"]
        for j in self.joints:
            lines.append("  %-5s %8.3f N m %7.3f s %8.3f rad/s %7.0f %% %6.0f %%  %s" % (
                j.joint, j.peak_torque_nm, j.peak_torque_t_s, j.peak_speed_rad_s, 100 * j.worst_fraction,
                100 * j.margin, j.worst_setting))
        lines.append(self.verdict())
        return "\n".join(lines)

    def to_dict(self):
        return {"feasible": self.feasible, "verdict": self.verdict(), "settings": list(self.settings),
                "stall_torque_nm": self.stall_nm, "no_load_speed_rad_s": self.no_load_rad_s,
                "separation_s": dict(self.separation_s),
                "joints": [j.to_dict() for j in self.joints]}


def planned_motion(traj, dt_s=DT_S, resolution_counts=RESOLUTION_COUNTS):
    """(t, q, qd, qdd, gripper counts) of the plan in rad, rad/s, rad/s^2: per joint the
    smoothest curve (a quintic smoothing spline) within resolution_counts of the file's
    PCHIP curve (0: the PCHIP curve itself)."""
    from scipy.interpolate import UnivariateSpline
    dur = traj.duration_ms / 1000.0
    dt = max(dt_s, dur / MAX_SAMPLES)
    n = int(math.floor(dur / dt + 1e-9)) + 1
    t = np.arange(n) * dt
    tm = t * 1000.0
    c = traj.curve(tm)
    q = (c[:, :3] - units.JOINT_ZERO) * RAD_PER_COUNT
    if resolution_counts <= 0 or n < 8:
        qd = traj.curve(tm, 1)[:, :3] * RAD_PER_COUNT
        qdd = traj.curve(tm, 2)[:, :3] * RAD_PER_COUNT
        return t, q, qd, qdd, c[:, 3]
    qs, qd, qdd = np.zeros_like(q), np.zeros_like(q), np.zeros_like(q)
    bound = resolution_counts * RAD_PER_COUNT
    for i in range(3):
        rms = bound / 2.0
        for _ in range(8):
            sp = UnivariateSpline(t, q[:, i], k=5, s=n * rms * rms)
            fit = sp(t)
            if np.max(np.abs(fit - q[:, i])) <= bound:
                break
            rms /= 2.0
        else:
            sp = None
        if sp is None:
            qs[:, i] = q[:, i]
            qd[:, i] = traj.curve(tm, 1)[:, i] * RAD_PER_COUNT
            qdd[:, i] = traj.curve(tm, 2)[:, i] * RAD_PER_COUNT
        else:
            qs[:, i], qd[:, i], qdd[:, i] = fit, sp.derivative(1)(t), sp.derivative(2)(t)
    return t, qs, qd, qdd, c[:, 3]


class _Model:
    """A MuJoCo model of one setting with the constraint solver off: mj_inverse gives M qacc + bias."""

    def __init__(self, setting, q_start_deg, p):
        import mujoco
        self.mj = mujoco
        scenario = "free" if setting == "free" else "rail"
        self.m = build_model(scenario, q_start_deg, p)
        self.m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.d = mujoco.MjData(self.m)
        self.jq = [self.m.joint(j.name).qposadr[0] for j in p.joints]
        self.jv = [self.m.joint(j.name).dofadr[0] for j in p.joints]
        self.bq = self.m.joint("base_x").qposadr[0]
        self.bv = [self.m.joint(n).dofadr[0] for n in ("base_x", "base_y", "base_yaw")]
        self.tip = self.m.body(p.arm.links[-1].name).id

    def set(self, base_q, base_v, q, qd):
        d = self.d
        d.qpos[self.bq:self.bq + 3] = base_q
        d.qvel[self.bv] = base_v
        d.qpos[self.jq] = q
        d.qvel[self.jv] = qd

    def inverse(self, base_a, qdd):
        """Generalized forces (nv,) for these accelerations at the set state."""
        self.d.qacc[:] = 0.0
        self.d.qacc[self.bv] = base_a
        self.d.qacc[self.jv] = qdd
        self.mj.mj_inverse(self.m, self.d)
        return self.d.qfrc_inverse.copy()

    def base_accel(self, qdd):
        """The base's acceleration when nothing acts on it (qfrc_inverse linear in qacc)."""
        f0 = self.inverse(np.zeros(3), qdd)
        M = np.zeros((self.m.nv, self.m.nv))
        self.mj.mj_fullM(self.m, self.d, M)
        return np.linalg.solve(M[np.ix_(self.bv, self.bv)], -f0[self.bv])

    def _planar(self, fn, *args):
        jp = np.zeros((3, self.m.nv))
        jr = np.zeros((3, self.m.nv))
        fn(self.m, self.d, jp, jr, *args)
        return np.vstack([jp[:2], jr[2:3]])

    def carried(self, base_q, q, qd, qdd):
        """Base velocity and acceleration that keep the tip body still, and the tip Jacobian
        (3 x nv: x, y, rotation about z): J qvel = 0 and J qacc + Jdot qvel = 0."""
        mj, m, d = self.mj, self.m, self.d
        self.set(base_q, np.zeros(3), q, qd)
        mj.mj_forward(m, d)
        J = self._planar(mj.mj_jacBody, self.tip)
        Jb, Jj = J[:, self.bv], J[:, self.jv]
        bv = -np.linalg.solve(Jb, Jj @ qd)
        d.qvel[self.bv] = bv
        mj.mj_forward(m, d)
        Jdot = self._planar(mj.mj_jacDot, d.xpos[self.tip].copy(), self.tip)
        ba = -np.linalg.solve(Jb, Jj @ qdd + Jdot @ d.qvel)
        return bv, ba, J


def _carried_base(p, q, q0):
    """Base pose (x, y, yaw CCW) that keeps the tip body where it was at q0 (rows of q)."""
    lengths = [link.length_m for link in p.arm.links]
    y0 = p.base.mount_offset_m + p.arm.root_offset_m

    def joint3(qq):
        a = np.cumsum(qq, axis=-1)
        x = lengths[0] * np.sin(a[..., 0]) + lengths[1] * np.sin(a[..., 1])
        y = y0 + lengths[0] * np.cos(a[..., 0]) + lengths[1] * np.cos(a[..., 1])
        return np.stack([x, y], axis=-1), a[..., 2]
    p0, a0 = joint3(np.asarray(q0, float))
    pq, aq = joint3(np.asarray(q, float))
    yaw = aq - a0             # tip body's world angle (CCW) = yaw - sum(q) stays -sum(q0)
    c, s = np.cos(yaw), np.sin(yaw)
    x = p0[0] - (c * pq[..., 0] - s * pq[..., 1])
    y = p0[1] - (s * pq[..., 0] + c * pq[..., 1])
    return np.stack([x, y, yaw], axis=-1)


def inverse_dynamics(traj, setting, params=None, dt_s=DT_S, resolution_counts=RESOLUTION_COUNTS):
    """Required joint torques (n, 3) of the plan in one setting: dict t, tau, qd, separation_s."""
    if setting not in SETTINGS:
        raise ValueError("unknown torque-check setting %r (expected one of %s)" % (setting, ", ".join(SETTINGS)))
    p = params or load_params()
    t, q, qd, qdd, grip = planned_motion(traj, dt_s, resolution_counts)
    mdl = _Model(setting, np.degrees(q[0]), p)
    tau = np.zeros_like(q)
    release = units.gripper_deg_to_count(p.gripper.release_deg)
    separation = None
    base_q = np.zeros(3)
    base_v = np.zeros(3)
    if setting == "rail":
        bq = _carried_base(p, q, q[0])
        # the face normal of the rail, pointing from the rail toward the arm
        a_start = float(np.sum(q[0]))
        normal = -np.array([math.sin(a_start), math.cos(a_start)])
    k = 0
    n = len(t)
    if setting == "rail":
        for k in range(n):
            bv, ba, J = mdl.carried(bq[k], q[k], qd[k], qdd[k])
            f = mdl.inverse(ba, qdd[k])
            w = np.linalg.solve(J[:, mdl.bv].T, f[mdl.bv])      # the rail's wrench on the tip
            if grip[k] < release:
                # open: the rail can only push (world force along the normal toward the arm)
                if float(w[:2] @ normal) <= 0.0:
                    separation = float(t[k])
                    base_q, base_v = bq[k].copy(), bv.copy()
                    break
            tau[k] = f[mdl.jv] - J[:, mdl.jv].T @ w
        else:
            k = n
    start = k
    if start < n:
        # the base floats: integrate it (RK4 in the base's state, joints prescribed; at the
        # half step the joints' state is the mean of the two samples)
        def deriv(bqs, bvs, jq, jqd, jqdd):
            mdl.set(bqs, bvs, jq, jqd)
            return bvs, mdl.base_accel(jqdd)
        for k in range(start, n):
            mdl.set(base_q, base_v, q[k], qd[k])
            a = mdl.base_accel(qdd[k])
            f = mdl.inverse(a, qdd[k])
            tau[k] = f[mdl.jv]
            if k + 1 < n:
                dt = t[k + 1] - t[k]
                half = (0.5 * (q[k] + q[k + 1]), 0.5 * (qd[k] + qd[k + 1]), 0.5 * (qdd[k] + qdd[k + 1]))
                k1v, k1a = base_v, a
                k2v, k2a = deriv(base_q + 0.5 * dt * k1v, base_v + 0.5 * dt * k1a, *half)
                k3v, k3a = deriv(base_q + 0.5 * dt * k2v, base_v + 0.5 * dt * k2a, *half)
                k4v, k4a = deriv(base_q + dt * k3v, base_v + dt * k3a, q[k + 1], qd[k + 1], qdd[k + 1])
                base_q = base_q + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                base_v = base_v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    return {"t": t, "tau": tau, "qd": qd, "separation_s": separation}


def torque_check(traj, params=None, settings=SETTINGS, dt_s=DT_S, resolution_counts=RESOLUTION_COUNTS):
    """The torque check of a trajectory over the settings: a TorqueReport."""
    p = params or load_params()
    sv = p.servo
    series = {s: inverse_dynamics(traj, s, p, dt_s, resolution_counts) for s in settings}
    joints = []
    for i, jp in enumerate(p.joints):
        best = None
        peak_tau, peak_t, peak_w = 0.0, 0.0, 0.0
        for s, r in series.items():
            tau, w, t = r["tau"][:, i], r["qd"][:, i], r["t"]
            k = int(np.argmax(np.abs(tau)))
            if abs(tau[k]) > peak_tau:
                peak_tau, peak_t = float(abs(tau[k])), float(t[k])
            peak_w = max(peak_w, float(np.max(np.abs(w))))
            avail = available_torque(p, w, np.sign(tau))
            with np.errstate(divide="ignore", invalid="ignore"):
                frac = np.where(avail > 0, np.abs(tau) / np.where(avail > 0, avail, 1.0),
                                np.where(np.abs(tau) > 1e-9, np.inf, 0.0))
            kk = int(np.argmax(frac))
            cand = (float(frac[kk]), float(t[kk]), float(abs(tau[kk])), float(avail[kk]), s)
            if best is None or cand[0] > best[0]:
                best = cand
        joints.append(JointPeak(jp.name, peak_tau, peak_t, peak_w, best[0], best[1], best[2], best[3], best[4]))
    return TorqueReport(joints=joints, settings=tuple(settings), stall_nm=sv.stall_torque_nm,
                        no_load_rad_s=sv.no_load_speed_rad_s, series=series,
                        separation_s={s: r["separation_s"] for s, r in series.items()
                                      if r["separation_s"] is not None})


def waypoint_crc(traj):
    """CRC-32 of the waypoint rows as the file writes them ('t c0 c1 c2 c3' joined by LF)."""
    text = "\n".join("%d %d %d %d %d" % ((t,) + tuple(row)) for t, row in zip(traj.t_ms, traj.counts))
    return binascii.crc32(text.encode("ascii")) & 0xFFFFFFFF


def torque_comment(report, traj):
    """The verdict as one PTRJ comment line's text (after '# '), at most 94 bytes:

        torque-check ok worst R2 43% crc 1a2b3c4d

    'ok' or 'FAIL', the joint and its share of the servo's curve, and the CRC-32
    of the waypoint rows the verdict is for (waypoint_crc)."""
    w = report.worst
    return "%s %s worst %s %d%% crc %08x" % (COMMENT_TAG, "ok" if report.feasible else "FAIL", w.joint,
                                              int(math.ceil(100 * w.worst_fraction)), waypoint_crc(traj))


def fit_scale(make_traj, fraction, params=None, settings=SETTINGS, max_scale=20.0):
    """The smallest time scale k >= 1 at which make_traj(k) keeps every joint under
    `fraction` of the curve: (k, its TorqueReport). Torques of a scaled motion fall
    about as 1/k^2, so k is found by a few corrections from that guess and a last
    bisection; ValueError if even max_scale is not enough."""
    p = params or load_params()

    def worst(k):
        r = torque_check(make_traj(k), p, settings)
        return r.worst.worst_fraction, r

    f1, r1 = worst(1.0)
    if f1 <= fraction:
        return 1.0, r1
    lo, hi, hi_r = 1.0, None, None
    k = 1.0
    f = f1
    for _ in range(6):
        k = min(max_scale, k * math.sqrt(f / fraction) * 1.01)
        f, r = worst(k)
        if f <= fraction:
            hi, hi_r = k, r
            break
        lo = k
        if k >= max_scale:
            raise ValueError("no timing up to %.0f times as long keeps every joint under %.0f %% of the servo's "
                             "curve (%.0f %% at %.0f times)" % (max_scale, 100 * fraction, 100 * f, max_scale))
    if hi is None:
        raise ValueError("the torque fit did not converge")
    # tighten: bisection on [lo, hi] to within 2 %
    while hi / lo > 1.02:
        mid = math.sqrt(lo * hi)
        f, r = worst(mid)
        if f <= fraction:
            hi, hi_r = mid, r
        else:
            lo = mid
    return hi, hi_r
