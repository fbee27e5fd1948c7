"""A simulated run written as the lab would record it: the arm's run log and a
motion capture of the spacecraft (for tests of analyse_run.py and for trying
the tools without a table)."""
import os

import numpy as np

from .. import units
from .mocap import write_capture
from .runlog import write_runlog
from .simulate import CONTROL_PERIOD_S, Drive, simulate


def simulated_run(traj, scenario, coast_s, out_dir, fmt="perseus", noise_m=0.0, noise_deg=0.0, drop=0.0,
                  lead_s=1.5, names=("V1", "V2"), seed=1, params=None, sent=False):
    """Simulate traj in scenario; write runlog.csv and capture.csv in out_dir.

    Returns (result, runlog path, capture path)."""
    res = simulate(Drive.from_trajectory(traj, "smooth"), scenario, coast_s, params)
    t_log = np.arange(0.0, res.actuation_end_s + 1e-9, CONTROL_PERIOD_S)
    goal = traj.commanded(t_log * 1000.0)
    present = np.zeros_like(goal)
    for c in range(3):
        deg = np.degrees(np.interp(t_log, res.t, res.joints[:, c]))
        present[:, c] = [units.joint_deg_to_count(x) for x in deg]
    present[:, 3] = goal[:, 3]
    os.makedirs(out_dir, exist_ok=True)
    log_path = os.path.join(out_dir, "runlog.csv")
    write_runlog(log_path, np.round(t_log * 1000.0), goal, present, sent=sent)
    poses = {names[0]: res.v1}
    if res.v2 is not None and scenario != "free":
        poses[names[1]] = res.v2
    cap_path = os.path.join(out_dir, "capture.csv")
    write_capture(cap_path, res.t, poses, fmt=fmt, noise_m=noise_m, noise_deg=noise_deg, drop=drop, seed=seed,
                  lead_s=lead_s)
    return res, log_path, cap_path
