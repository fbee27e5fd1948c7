"""One entry point for every scenario: predict(...) -> simulate.Result."""
import math
import time

import numpy as np

from .model import SCENARIOS as MUJOCO_SCENARIOS
from .params import load_params
from .simulate import Drive, Result, ScenarioError, phase_row, simulate
from .toro import ToroOptions, run_toro

SCENARIOS = ("toro",) + MUJOCO_SCENARIOS


def toro_result(coast_s=None, params=None, options=None):
    """The TORO reproduction as a Result in the thesis' frame (x along the arm).

    The coast restarts from a changed state (joints put to zero), so the phases
    are computed separately and the total is their sum, as Table 7 does."""
    started = time.perf_counter()
    p = params or load_params()
    o = options or ToroOptions()
    if coast_s is not None:
        o.coast_s = coast_s
    model, phases = run_toro(p, o)
    rows, ts, v1s, coms, js = [], [], [], [], []
    t_off = 0.0
    for name, t, q, qd in phases:
        com = np.array([model.com(x) for x in q])
        row = phase_row(name, t[0], t[-1], t, q[:, :3], None, com, q[:, 3:])
        rows.append(row)
        ts.append(t + t_off)
        v1s.append(q[:, :3])
        coms.append(com)
        js.append(q[:, 3:])
        t_off += t[-1]
    total = {"name": "total"}
    for key in ("dt_s", "v1_dx_m", "v1_dy_m", "v1_rot_deg", "com_dx_m", "com_dy_m"):
        total[key] = float(sum(r[key] for r in rows))
    total["v2_dx_m"] = total["v2_dy_m"] = None
    total = {k: total[k] for k in rows[0] if k != "joints_end_deg"}
    res = Result(scenario="toro", mode="toro", t=np.concatenate(ts), v1=np.concatenate(v1s), v2=None,
                 com=np.concatenate(coms), joints=np.concatenate(js), actuation_end_s=float(phases[0][1][-1]),
                 phases=rows, total=total)
    res.toro_options = o
    res.assumptions = toro_assumptions(o)
    res.wall_s = time.perf_counter() - started
    return res


def toro_assumptions(o):
    """The reading of the thesis the toro run uses, in words: its figures depend on it."""
    out = ["the thesis' TORO model (Appendix D/E), not the trajectory: TRAJ is only read",
           "initial joint rates %s Table 3's" % ("as" if o.rate_scale == 1.0 else "%g times" % o.rate_scale),
           "joint torques %s" % ("Appendix E's 0.75 N m on every joint" if o.torques else
                                 "none (Appendix E's 0.75 N m not applied)"),
           "kinematics %s" % ("as printed in Appendix D" if o.kinematics == "thesis" else "consistent")]
    if o.coast_reset:
        out.append("coast restarted with the joints at zero and at rest (Table 7's note); the total is "
                   "the sum of the phases")
    return out


def toro_in_world(res, params=None):
    """A copy of a toro Result turned into the project's frame for pictures:
    thesis x (along the arm) becomes +y, thesis joint angles (CCW) become compass (CW).

    The end mass (the other FSS the thesis puts on link 3) becomes V2, drawn beyond the
    tip along link 3, and the coast's restart (the joints put back to zero: a new state,
    not a motion) is a seam the pictures do not draw a line across."""
    import copy
    p = params or load_params()
    r = copy.copy(res)
    r.v1 = np.stack([-res.v1[:, 1], res.v1[:, 0], res.v1[:, 2]], axis=1)
    r.com = np.stack([-res.com[:, 1], res.com[:, 0]], axis=1)
    r.joints = -res.joints
    r.v2 = end_mass_poses(p, r.v1, r.joints)
    r.seams = [int(k) for k in np.nonzero(np.diff(res.t) <= 0)[0] + 1]
    return r


def end_mass_poses(p, v1, joints):
    """(n, 3) pose of the end mass held at the tip: its centre side/2 beyond the tip along
    link 3, turned with it (base yaw CCW, compass joint angles CW)."""
    lengths = [link.length_m for link in p.arm.links]
    a = np.cumsum(joints, axis=1)
    bx = lengths[0] * np.sin(a[:, 0]) + lengths[1] * np.sin(a[:, 1]) + (lengths[2] + p.end_mass.side_m / 2) * np.sin(a[:, 2])
    by = (p.base.mount_offset_m + p.arm.root_offset_m + lengths[0] * np.cos(a[:, 0]) + lengths[1] * np.cos(a[:, 1])
          + (lengths[2] + p.end_mass.side_m / 2) * np.cos(a[:, 2]))
    c, s = np.cos(v1[:, 2]), np.sin(v1[:, 2])
    return np.stack([v1[:, 0] + c * bx - s * by, v1[:, 1] + s * bx + c * by, v1[:, 2] - a[:, 2]], axis=1)


def thesis_step_push():
    """The thesis' own push: the 11 states of the original generator (linear in angle, the
    gripper open from the second state), as the lab ran it in step mode; the same file as
    `gen_traj.py --preset push --timing linear --legacy --for step`."""
    from .. import maneuver as man
    from .. import trajectory as trj
    m = man.preset("push")
    m.timing = "linear"
    t = man.generate(m)
    return trj.Trajectory(t_ms=trj.legacy_times(t.n), counts=t.counts, ids=t.ids, name="push",
                          legacy=True, source="@thesis-push")


# Named inputs predict.py takes in place of a file (as @NAME): (builder, its run mode)
NAMED_INPUTS = {"thesis-push": (thesis_step_push, "step")}


def predict(scenario, traj=None, runlog=None, coast_s=18.0, mode="smooth", params=None, timestep_s=None):
    """Run one scenario: driven by the trajectory (mode smooth or step) or by a run log."""
    if scenario not in SCENARIOS:
        raise ScenarioError("unknown scenario %r (expected one of %s)" % (scenario, ", ".join(SCENARIOS)))
    if scenario == "toro":
        return toro_result(coast_s, params)
    if runlog is not None:
        drive = Drive.from_runlog(runlog)
    elif traj is not None:
        drive = Drive.from_trajectory(traj, mode)
    else:
        raise ScenarioError("a trajectory or a run log is needed")
    return simulate(drive, scenario, coast_s, params, timestep_s)
