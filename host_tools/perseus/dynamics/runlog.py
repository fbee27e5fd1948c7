"""The trajectory phase of a run log, for the dynamics (predict.py, analyse_run.py,
make sim's FSS line). Host-side.

The log is read by the one run-log reader, perseus/runlog.py, strictly: a row
that is damaged or missing (a cycle gap, a truncated line, an end line that
does not count the rows) is an error naming the file and the line, as it is
for export_run.py, so every tool takes the same files. Only the trajectory
phase (smooth 2 or step 3) drives the model: its present positions are what
the arm really did, on the log's own time line (run_ms()).
"""
from dataclasses import dataclass

import numpy as np

from .. import runlog as strict
from ..errors import FileFormatError

PHASE_SMOOTH, PHASE_STEP = 2, 3
TRAJECTORY_PHASES = strict.TRAJECTORY_PHASES
CONTROL_PERIOD_MS = 10          # the cycle numbers write_runlog gives (control_hz 100)


@dataclass
class RunLog:
    """The trajectory phase of one run."""
    t_s: np.ndarray            # time from the phase's start, s
    goal: np.ndarray           # (n, 4) file counts R0 R1 R2 GRIP
    present: np.ndarray        # (n, 4) file counts
    mode: str                  # 'smooth' or 'step'
    source: str
    complete: bool             # the end line was there
    dropped: int               # samples the device said it dropped

    @property
    def duration_s(self):
        """Time of the last trajectory-phase sample."""
        return float(self.t_s[-1])


def read_runlog(path):
    """Read a run log (strictly, perseus.runlog); its trajectory phase as a RunLog."""
    log = strict.read(path)
    idx = [i for i, r in enumerate(log.rows) if r["phase"] in TRAJECTORY_PHASES]
    if len(idx) < 2:
        raise FileFormatError("run log has no trajectory phase (phase 2 smooth or 3 step) with at least 2 samples",
                              source=path)
    ms = np.asarray(log.run_ms(), float)[idx]
    rows = [log.rows[i] for i in idx]
    goal = np.array([[r[c] for c in ("goal_r0", "goal_r1", "goal_r2", "goal_grip")] for r in rows], float)
    present = np.array([[r[c] for c in ("present_r0", "present_r1", "present_r2", "present_grip")] for r in rows],
                       float)
    phases = [r["phase"] for r in rows]
    mode = "step" if phases.count(PHASE_STEP) > phases.count(PHASE_SMOOTH) else "smooth"
    return RunLog(t_s=(ms - ms[0]) / 1000.0, goal=goal, present=present, mode=mode, source=path,
                  complete=log.end is not None, dropped=(log.end or {}).get("dropped", 0))


def write_runlog(path, t_ms, goal, present, name="SIM", mode="smooth", sent=False):
    """Write a run log of a trajectory phase in the device's format (tests and examples):
    cycle numbers from t_ms at the 10 ms control period, so missing times are a gap."""
    phase = PHASE_STEP if mode == "step" else PHASE_SMOOTH
    cols = strict.SENT_COLUMNS if sent else strict.BASE_COLUMNS
    with open(path, "w") as f:
        f.write("# PERSEUS run log R00001: trajectory %s, mode %s\n" % (name, mode))
        f.write(",".join(cols) + "\n")
        for k, t in enumerate(t_ms):
            row = [int(t), int(round(t / CONTROL_PERIOD_MS)), phase] + [int(v) for v in goal[k]] + \
                  [int(v) for v in present[k]] + [15]
            if sent:
                row.append(1)
            f.write(",".join(str(v) for v in row) + "\n")
        f.write("# end: %d samples, 0 dropped, 0 write errors\n" % len(t_ms))
