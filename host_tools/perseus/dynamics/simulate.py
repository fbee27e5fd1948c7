"""Run a scenario in MuJoCo: the joints driven as the servos would, then a coast.

The joints follow either a trajectory, as the firmware and the XH430 would
execute it, or the present positions of a real run log:

    smooth  the firmware streams the PCHIP goal, rounded to counts, once per
            control period (10 ms), as it does on the device
    step    the original behaviour: one waypoint's goal at a time, the next
            only once every joint is within step_tolerance counts
    log     the present positions the arm logged, interpolated
    sent    the goals a run log says were sent, each held until the next
            (identify.py: the servo model against the logged present positions)

Each goal goes through the XH430's profile generator (velocity and
acceleration limited at the motor's limits, the "as fast as possible" profile)
and then its position loop: a PD servo with the stall torque as its limit
(params.json "servo"). MuJoCo integrates everything else, contacts included.

The results are the columns of the thesis' Table 6 per phase and in total.
"""
import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from .. import units
from .model import CONTACT_SCENARIOS, INTEGRATOR, SCENARIOS, TIMESTEP_S, build_model
from .params import load_params
from .torque import available_torque

CONTROL_PERIOD_S = 0.010       # the firmware's control cycle at control_hz 100 (docs/configuration.md)
STEP_TOLERANCE_COUNTS = 10     # the device's step_tolerance default
STEP_TIMEOUT_S = 3.0           # the device's step_timeout_ms default
COAST_SAMPLE_S = 0.010         # record every 10 ms in the coast
# Without contacts (RK4, see model.py) the coast may take 5 ms steps: the
# stiffest mode, a servo holding a link (about 90 rad/s), is then 0.45 rad per
# step, well inside RK4's accuracy; it makes the free 20 s push 3x cheaper.
COAST_TIMESTEP_RK4_S = 0.005
CONTACT_FORCE_N = 1e-3         # a contact pushing less than this is no contact
DERIV_WINDOW_S = 0.020         # smoothing of the base's acceleration before peaks are taken
RAD_PER_COUNT = 2.0 * math.pi / units.COUNTS_PER_REV


class ScenarioError(ValueError):
    """A scenario cannot be run on the given input (names what is wrong)."""


@dataclass
class Drive:
    """What the joints are told, as a function of the simulation state."""
    mode: str                          # smooth, step or log
    t_goal: np.ndarray                 # smooth/log: times of the goal samples (s)
    goals: np.ndarray                  # (n, 4) counts (file counts)
    duration_s: float                  # planned end of the actuation (step: upper bound)

    @classmethod
    def from_trajectory(cls, traj, mode="smooth"):
        """The firmware's execution of a trajectory (smooth or step)."""
        if mode == "smooth":
            t = np.arange(0.0, traj.duration_ms / 1000.0 + 1e-9, CONTROL_PERIOD_S)
            goals = traj.commanded(t * 1000.0).astype(float)
            return cls("smooth", t, goals, float(t[-1]))
        if mode == "step":
            goals = np.asarray(traj.counts, float)
            return cls("step", np.zeros(len(goals)), goals, STEP_TIMEOUT_S * len(goals))
        raise ScenarioError("mode must be smooth or step, not %r" % mode)

    @classmethod
    def from_runlog(cls, log):
        """The joint positions a real run logged."""
        return cls("log", np.asarray(log.t_s, float), np.asarray(log.present, float), float(log.t_s[-1]))

    def start_deg(self):
        """Joint angles of the first goal (deg)."""
        return [units.joint_count_to_deg(c) for c in self.goals[0, :3]]


def _joint_rad(counts):
    return (np.asarray(counts, float) - units.JOINT_ZERO) * RAD_PER_COUNT


@dataclass
class Result:
    """Series and phase figures of one simulated run."""
    scenario: str
    mode: str
    t: np.ndarray
    v1: np.ndarray                     # (n, 3) base x, y (m), yaw (rad, CCW)
    v2: Optional[np.ndarray]           # (n, 3) second body, or None
    com: np.ndarray                    # (n, 2) system centre of mass
    joints: np.ndarray                 # (n, 3) rad
    actuation_end_s: float
    release_s: Optional[float] = None
    contact_lost_s: Optional[float] = None
    peaks: dict = field(default_factory=dict)
    saturation: dict = field(default_factory=dict)   # joint -> {"s": time at the limit, "first_s"}
    assumptions: List[str] = field(default_factory=list)
    phases: List[dict] = field(default_factory=list)
    total: dict = field(default_factory=dict)
    wall_s: float = 0.0
    geometry: dict = field(default_factory=dict)

    def to_json(self, series_hz=50.0):
        """The --json object of predict.py: the figures, and the FSS poses as a time
        series at series_hz (issue 24 §5: a viewer or a comparison with a capture needs
        the motion, not three poses)."""
        return {"scenario": self.scenario, "assumptions": self.assumptions, "phases": self.phases,
                "total": self.total, "saturation": self.saturation, "series": self.series(series_hz)}

    def series(self, rate_hz=50.0):
        """{"rate_hz", "t_s", "v1": [[x m, y m, yaw deg]], "v2": same or None}, sampled at
        rate_hz from the simulation's own samples (the nearest one at or after each instant)."""
        t = np.asarray(self.t, dtype=float)
        if len(t) == 0:
            return {"rate_hz": rate_hz, "t_s": [], "v1": [], "v2": None}
        at = np.arange(t[0], t[-1] + 1e-9, 1.0 / rate_hz)
        idx = np.minimum(np.searchsorted(t, at - 1e-9), len(t) - 1)

        def poses(b):
            return [[round(float(b[i, 0]), 6), round(float(b[i, 1]), 6), round(math.degrees(float(b[i, 2])), 4)]
                    for i in idx]
        return {"rate_hz": rate_hz, "t_s": [round(float(t[i]), 6) for i in idx], "v1": poses(self.v1),
                "v2": None if self.v2 is None else poses(self.v2)}

    def saturation_warnings(self):
        """One line per joint whose servo ran at its torque limit, with for how long."""
        return ["WARNING: servo %s at its torque limit for %.3f s (from t = %.3f s): the joints do not "
                "follow the trajectory there" % (j, v["s"], v["first_s"])
                for j, v in self.saturation.items() if v["s"] > 0]


def phase_row(name, t0, t1, t, v1, v2, com, joints=None):
    """One row of Table 6 columns between times t0 and t1 (sample indices found by time)."""
    i0 = int(np.searchsorted(t, t0 - 1e-9))
    i1 = int(np.searchsorted(t, t1 - 1e-9))
    i1 = min(i1, len(t) - 1)
    row = {"name": name, "dt_s": round(float(t[i1] - t[i0]), 6),
           "v1_dx_m": float(v1[i1, 0] - v1[i0, 0]), "v1_dy_m": float(v1[i1, 1] - v1[i0, 1]),
           "v1_rot_deg": float(math.degrees(v1[i1, 2] - v1[i0, 2])),
           "v2_dx_m": None if v2 is None else float(v2[i1, 0] - v2[i0, 0]),
           "v2_dy_m": None if v2 is None else float(v2[i1, 1] - v2[i0, 1]),
           "com_dx_m": float(com[i1, 0] - com[i0, 0]), "com_dy_m": float(com[i1, 1] - com[i0, 1])}
    if joints is not None:
        row["joints_end_deg"] = [float(math.degrees(x)) for x in joints[i1]]
    return row


def table_rows(t, v1, v2, com, joints, actuation_end_s):
    """Phases (actuation, coast if any) and the total."""
    phases = [phase_row("actuation", t[0], actuation_end_s, t, v1, v2, com, joints)]
    if t[-1] > actuation_end_s + 1e-6:
        phases.append(phase_row("coast", actuation_end_s, t[-1], t, v1, v2, com, joints))
    total = phase_row("total", t[0], t[-1], t, v1, v2, com)
    return phases, total


def _smoothed_derivative(t, y, window_s):
    """d/dt of y after a moving average over window_s (uniform sampling)."""
    if len(t) < 3:
        return np.zeros_like(y)
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(window_s / dt)))
    if n > 1 and len(y) > n + 1:
        # odd reflection at both ends keeps a straight line straight (no edge artefacts)
        left = 2.0 * y[0] - y[n:0:-1]
        right = 2.0 * y[-1] - y[-2:-n - 2:-1]
        padded = np.concatenate([left, y, right])
        ys = np.convolve(padded, np.ones(n) / n, mode="same")[n:-n]
    else:
        ys = y
    return np.gradient(ys, dt)


def base_peaks(t, v1, actuation_end_s):
    """Peak angular acceleration and jerk of the base (and linear ones) in the actuation."""
    sel = t <= actuation_end_s + 1e-9
    tt = t[sel]
    out = {}
    for key, col in (("ang", 2), ("x", 0), ("y", 1)):
        vel = _smoothed_derivative(tt, v1[sel, col], DERIV_WINDOW_S)
        acc = _smoothed_derivative(tt, vel, DERIV_WINDOW_S)
        jerk = _smoothed_derivative(tt, acc, DERIV_WINDOW_S)
        out[key] = (float(np.max(np.abs(acc))), float(np.max(np.abs(jerk))))
    lin_acc = math.hypot(out["x"][0], out["y"][0])
    return {"ang_acc_rad_s2": out["ang"][0], "ang_jerk_rad_s3": out["ang"][1],
            "lin_acc_m_s2": max(out["x"][0], out["y"][0]), "lin_jerk_m_s3": max(out["x"][1], out["y"][1]),
            "lin_acc_norm_bound_m_s2": lin_acc}


class _Profile:
    """The XH430's profile generator toward a goal: velocity and acceleration limited."""

    def __init__(self, q, vmax, amax):
        self.q = np.array(q, float)
        self.v = np.zeros_like(self.q)
        self.vmax, self.amax = vmax, amax

    def step(self, goal, dt):
        e = goal - self.q
        want = np.sign(e) * np.minimum(self.vmax, np.sqrt(2.0 * self.amax * np.abs(e)))
        self.v += np.clip(want - self.v, -self.amax * dt, self.amax * dt)
        nq = self.q + self.v * dt
        # never overshoot the goal in one step
        over = np.sign(goal - nq) != np.sign(e)
        nq[over] = goal[over]
        self.v[over] = 0.0
        self.q = nq
        return self.q


FOOTPRINT_GRID = 8             # points per side of the footprint friction's quadrature
FOOTPRINT_V_EPS = 1e-3         # m/s: below this slip speed the friction grows linearly (regularised)


def footprint_points(side_m, n=FOOTPRINT_GRID):
    """(n*n, 2) midpoints of an n x n grid over a square footprint, about its centre."""
    c = (np.arange(n) + 0.5) / n * side_m - side_m / 2
    gx, gy = np.meshgrid(c, c)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def footprint_friction(force_n, pts_body, yaw, v_xy, omega, v_eps=FOOTPRINT_V_EPS):
    """Coulomb friction of a sliding square footprint under uniform pressure: (Fx, Fy, Mz).

    Each patch of the footprint feels force_n / patches against its own sliding velocity
    v + omega x r, so the force opposes the sliding (never more than force_n, in any
    direction) and the torque comes from the same patches: a body that slides fast
    feels little friction torque, one that spins in place the full 0.38 side force_n."""
    c, s = math.cos(yaw), math.sin(yaw)
    r = pts_body @ np.array([[c, s], [-s, c]])
    u = np.stack([v_xy[0] - omega * r[:, 1], v_xy[1] + omega * r[:, 0]], axis=1)
    speed = np.hypot(u[:, 0], u[:, 1])
    f = -(force_n / len(r)) * u / np.maximum(speed, v_eps)[:, None]
    return float(f[:, 0].sum()), float(f[:, 1].sum()), float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))


def _replay(m, qs, moving, masses, v2q, end_mass_id):
    """System CoM (n, 2) and the second body's pose (n, 3) or None, from recorded qpos."""
    import mujoco
    d = mujoco.MjData(m)
    com = np.zeros((len(qs), 2))
    v2 = np.zeros((len(qs), 3)) if (v2q is not None or end_mass_id is not None) else None
    other = m.body("fss2").id if v2q is not None else end_mass_id
    for k, q in enumerate(qs):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        com[k] = masses @ d.xipos[moving, :2] / masses.sum()
        if other is not None:
            R = d.xmat[other]
            v2[k] = (d.xpos[other][0], d.xpos[other][1], math.atan2(R[3], R[0]))
    if v2 is not None:
        v2[:, 2] = np.unwrap(v2[:, 2])
    return com, v2


def simulate(drive, scenario, coast_s=18.0, params=None, timestep_s=None):
    """Run `drive` in `scenario`, then coast for coast_s: a Result (timestep_s: another
    time step than the model's, for the time-step check)."""
    import time
    import mujoco
    if scenario not in SCENARIOS:
        raise ScenarioError("unknown scenario %r (expected one of %s)" % (scenario, ", ".join(SCENARIOS)))
    if coast_s < 0:
        raise ScenarioError("coast must be >= 0 s")
    started = time.perf_counter()
    p = params or load_params()
    q_start = drive.start_deg()
    m = build_model(scenario, q_start, p, timestep_s)
    d = mujoco.MjData(m)
    dt = m.opt.timestep
    jq = [m.joint(j.name).qposadr[0] for j in p.joints]
    bq = m.joint("base_x").qposadr[0]
    has_v2 = scenario in ("static-fss", "floating-fss")
    v2q = m.joint("fss2_x").qposadr[0] if has_v2 else None
    moving = [b for b in range(1, m.nbody) if m.body_mass[b] > 0 and m.body(b).name not in ("rail",)]
    masses = m.body_mass[moving]
    pad = m.geom("pad").id
    end_mass_id = m.body("end_mass").id if scenario == "free" else None
    contact = scenario in CONTACT_SCENARIOS
    grip_eq = 0 if contact else None
    release_counts = units.gripper_deg_to_count(p.gripper.release_deg)
    prof = _Profile(_joint_rad(drive.goals[0, :3]), p.servo.no_load_speed_rad_s, p.servo.max_accel_rad_s2)
    d.ctrl[:] = prof.q
    mujoco.mj_forward(m, d)
    jv = [m.joint(j.name).dofadr[0] for j in p.joints]
    # the air bearings' footprint friction on every floating body
    floating = [("base_", p.base.side_m)] + ([("fss2_", p.fss2.side_m)] if scenario == "floating-fss" else [])
    f_c = p.table.air_bearing_friction_n
    bodies = [([m.joint(pre + a).dofadr[0] for a in ("x", "y", "yaw")],
               m.joint(pre + "yaw").qposadr[0], footprint_points(side)) for pre, side in floating] if f_c > 0 else []

    def table_friction():
        for dofs, yaw_q, pts in bodies:
            fx, fy, mz = footprint_friction(f_c, pts, d.qpos[yaw_q], d.qvel[dofs[:2]], d.qvel[dofs[2]])
            d.qfrc_applied[dofs] = (fx, fy, mz)
    sat_s = np.zeros(3)
    sat_first = [None, None, None]

    def servo_limits():
        """The torque-speed curve as the actuators' force range at the joints' present speed."""
        w = d.qvel[jv]
        m.actuator_forcerange[:3, 0] = -available_torque(p, w, -1.0)
        m.actuator_forcerange[:3, 1] = available_torque(p, w, 1.0)

    def note_saturation(step_s):
        f = d.actuator_force[:3]
        lim = np.where(f >= 0, m.actuator_forcerange[:3, 1], -m.actuator_forcerange[:3, 0])
        at = np.abs(f) >= 0.999 * lim
        for i in np.nonzero(at)[0]:
            sat_s[i] += step_s
            if sat_first[i] is None:
                sat_first[i] = d.time

    rec_t, rec_q = [], []

    def record():
        rec_t.append(d.time)
        rec_q.append(d.qpos.copy())

    def pad_pushing():
        for k in range(d.ncon):
            c = d.contact[k]
            if c.geom1 == pad or c.geom2 == pad:
                f = np.zeros(6)
                mujoco.mj_contactForce(m, d, k, f)
                if f[0] > CONTACT_FORCE_N:
                    return True
        return False

    release_s = None
    last_contact_s = None
    record()
    # --- actuation -----------------------------------------------------------------------
    n_goals = len(drive.goals)
    leg = 1 if drive.mode == "step" else 0
    tol = STEP_TOLERANCE_COUNTS * RAD_PER_COUNT
    leg_started = 0.0
    end_s = drive.duration_s
    while d.time < end_s - 1e-9:
        t = d.time
        if drive.mode == "smooth":
            k = min(int(t / CONTROL_PERIOD_S + 1e-9), n_goals - 1)
            g = drive.goals[k]
        elif drive.mode == "log":
            g = np.array([np.interp(t, drive.t_goal, drive.goals[:, c]) for c in range(4)])
        elif drive.mode == "sent":
            k = max(0, min(int(np.searchsorted(drive.t_goal, t + 1e-9, side="right")) - 1, n_goals - 1))
            g = drive.goals[k]
        else:
            g = drive.goals[leg]
            if np.all(np.abs(d.qpos[jq] - _joint_rad(g[:3])) <= tol) or t - leg_started > STEP_TIMEOUT_S:
                if leg == n_goals - 1:
                    end_s = t
                    break
                leg += 1
                leg_started = t
                g = drive.goals[leg]
        d.ctrl[:] = prof.step(_joint_rad(g[:3]), dt)
        servo_limits()
        if contact:
            closed = g[3] >= release_counts
            if d.eq_active[grip_eq] and not closed:
                d.eq_active[grip_eq] = 0
                release_s = t
            if release_s is not None and pad_pushing():
                last_contact_s = t
        table_friction()
        mujoco.mj_step(m, d)
        note_saturation(dt)
        record()
    act_end = d.time
    # --- coast: the joints hold their last goal ----------------------------------------
    if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        m.opt.timestep = dt = COAST_TIMESTEP_RK4_S * (dt / TIMESTEP_S)
    n_sub = max(1, int(round(COAST_SAMPLE_S / dt)))
    n_coast = int(round(coast_s / (n_sub * dt)))
    final_goal = _joint_rad(drive.goals[-1, :3]) if drive.mode != "step" else _joint_rad(drive.goals[leg, :3])
    settled = False
    for _ in range(n_coast):
        if not settled:
            for _ in range(n_sub):
                d.ctrl[:] = prof.step(final_goal, dt)
                servo_limits()
                table_friction()
                mujoco.mj_step(m, d)
                note_saturation(dt)
            # settled: the profile is at the goal and the joints are there (a saturated
            # servo still on its way keeps its speed-dependent limit updated)
            settled = bool(np.all(prof.q == final_goal)
                           and np.all(np.abs(d.qpos[jq] - final_goal) < 2 * RAD_PER_COUNT))
        elif bodies:
            for _ in range(n_sub):
                table_friction()
                mujoco.mj_step(m, d)
        else:
            mujoco.mj_step(m, d, n_sub)
        if contact and release_s is not None and pad_pushing():
            last_contact_s = d.time
        record()
    t = np.array(rec_t)
    qs = np.array(rec_q)
    v1 = qs[:, bq:bq + 3]
    joints = qs[:, jq]
    com, v2 = _replay(m, qs, moving, masses, v2q, end_mass_id)
    phases, total = table_rows(t, v1, v2, com, joints, act_end)
    res = Result(scenario=scenario, mode=drive.mode, t=t, v1=v1, v2=v2, com=com, joints=joints,
                 actuation_end_s=act_end, release_s=release_s,
                 contact_lost_s=(last_contact_s if last_contact_s is not None else release_s),
                 peaks=base_peaks(t, v1, act_end), phases=phases, total=total,
                 saturation={j.name: {"s": round(float(sat_s[i]), 6),
                                      "first_s": None if sat_first[i] is None else round(float(sat_first[i]), 6)}
                             for i, j in enumerate(p.joints)})
    res.wall_s = time.perf_counter() - started
    res.geometry = {"q_start_deg": q_start, "scenario": scenario}
    res.assumptions = assumptions(scenario, drive.mode, p)
    return res


def assumptions(scenario, mode, p):
    """What a MuJoCo run assumes, in words (printed with every result and in --json)."""
    sv, tb, g = p.servo, p.table, p.gripper
    out = ["joints driven %s" % {"smooth": "by the PCHIP goal in counts every 10 ms (the firmware's smooth run)",
                                 "step": "one waypoint at a time, the next within %d counts (step run)"
                                         % STEP_TOLERANCE_COUNTS,
                                 "log": "by the run log's present positions",
                                 "sent": "by the run log's goals, each held until the next"}[mode],
           "servo: PD %.3g N m/rad, %.3g N m s/rad behind the XH430 profile generator, torque limited by "
           "the linear torque-speed curve %.2f N m stall to %.3g rad/s no load" % (
               sv.kp_nm_per_rad, sv.kd_nms_per_rad, sv.stall_torque_nm, sv.no_load_speed_rad_s),
           "time step %.3g ms (integrator %s)" % (1000 * TIMESTEP_S, INTEGRATOR.get(scenario, "implicitfast"))]
    # (the time step of a run with another one is said by the time-step check)
    if scenario in CONTACT_SCENARIOS:
        out.append("gripper holds (weld) while its goal is above %.0f deg, then pushes by contact, pad "
                   "friction mu %.2f" % (g.release_deg, g.friction_mu))
    if True:
        out.append("floating bodies: air-bearing Coulomb friction %.3g N, planar over the footprint against "
                   "its sliding, drag %.3g N s/m (assumed, see params.json)" % (
                       tb.air_bearing_friction_n, tb.air_drag_n_s_per_m))
    if scenario == "static-fss":
        out.append("the other FSS rests on the table: Coulomb friction mu %.2f of its weight"
                   % tb.static_fss_friction_mu)
    if scenario == "free":
        out.append("the other FSS held rigidly by the gripper (end mass), no external force")
    return out
