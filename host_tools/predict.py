#!/usr/bin/env python3
"""What will this maneuver do to the floating spacecraft?

  predict.py TRAJ|@thesis-push --scenario NAME [--mode smooth|step] [--coast S]
             [--from-log RUNLOG.csv] [--timestep-check] [--band [N]] [--plot PNG]
             [--animate GIF|MP4] [--json]

TRAJ is any trajectory file the arm takes (PTRJ or legacy). Scenarios
(docs/dynamics.md): toro (the thesis' own TORO computation, Table 7; it uses
the thesis' initial state, TRAJ is only checked), free, rail, static-fss,
floating-fss (MuJoCo, the joints as the XH430s follow the trajectory in smooth
mode, or, with --from-log, the joint positions of a real run log).

Prints the columns of the thesis' Table 6 per phase (actuation, coast) and in
total, and for a trajectory also the base's peak angular acceleration and
jerk in smooth and in step mode. --json prints exactly one JSON object:

  {"scenario": ..., "phases": [{"name": "actuation"|"coast", "dt_s", "v1_dx_m",
   "v1_dy_m", "v1_rot_deg", "v2_dx_m", "v2_dy_m", "com_dx_m", "com_dy_m",
   "joints_end_deg": [r0, r1, r2]}], "total": {the same keys without joints_end_deg}}

Parameters: host_tools/perseus/dynamics/params.json, or the file named by the
environment variable PERSEUS_DYN_PARAMS. Exit 0 on success, 2 on bad input.
"""
import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

from perseus import trajectory as trj  # noqa: E402
from perseus.errors import PerseusError  # noqa: E402
from perseus.dynamics.params import load_params  # noqa: E402
from perseus.dynamics.runlog import read_runlog  # noqa: E402
from perseus.dynamics.scenarios import NAMED_INPUTS, SCENARIOS, predict, toro_in_world  # noqa: E402
from perseus.dynamics.simulate import ScenarioError  # noqa: E402


class UsageError(Exception):
    """A bad argument: exit 2 with this message."""


def _fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def table_text(res):
    """The Table 6 columns as a text table."""
    head = "%-10s %7s %9s %9s %9s %9s %9s %9s %9s  %s" % (
        "phase", "dT s", "V1 dX m", "V1 dY m", "V1 rot", "V2 dX m", "V2 dY m", "CoM dX m", "CoM dY m", "joints end (deg)")
    lines = [head, "-" * len(head)]
    for row in res.phases + [res.total]:
        j = row.get("joints_end_deg")
        lines.append("%-10s %7.3f %9.4f %9.4f %8.2f° %9s %9s %9.4f %9.4f  %s" % (
            row["name"], row["dt_s"], row["v1_dx_m"], row["v1_dy_m"], row["v1_rot_deg"],
            _fmt(row["v2_dx_m"], ".4f"), _fmt(row["v2_dy_m"], ".4f"), row["com_dx_m"], row["com_dy_m"],
            "" if j is None else " ".join("%.2f" % x for x in j)))
    return "\n".join(lines)


def peaks_text(smooth, step):
    """Step against smooth: the base's peak angular acceleration and jerk."""
    lines = ["base peaks in the actuation (%.0f ms moving average):   smooth        step" % 20]
    for key, label in (("ang_acc_rad_s2", "angular acceleration (rad/s²)"), ("ang_jerk_rad_s3", "angular jerk (rad/s³)"),
                       ("lin_acc_m_s2", "linear acceleration (m/s²)"), ("lin_jerk_m_s3", "linear jerk (m/s³)")):
        a, b = smooth.peaks[key], step.peaks[key]
        lines.append("  %-52s %10.3f  %10.3f  (step/smooth %.1fx)" % (label, a, b, b / a if a else float("inf")))
    return "\n".join(lines)


def parse_args(argv):
    p = argparse.ArgumentParser(prog="predict.py", description="predict what a maneuver does to the FSS")
    p.add_argument("traj", metavar="TRAJ", help="trajectory file (PTRJ or legacy), or a named input: "
                   + ", ".join("@" + n for n in NAMED_INPUTS) + " (the thesis' 11-state push, run in step mode)")
    p.add_argument("--mode", choices=("smooth", "step"), default=None,
                   help="how the arm runs TRAJ (default smooth; a named input's own mode)")
    p.add_argument("--timestep-check", action="store_true",
                   help="run again at half the time step and give each figure's difference as its error")
    p.add_argument("--scenario", required=True, choices=SCENARIOS, metavar="NAME",
                   help="one of: " + ", ".join(SCENARIOS))
    p.add_argument("--coast", type=float, default=18.0, metavar="S", help="coast after the actuation, s (default 18)")
    p.add_argument("--from-log", metavar="RUNLOG.csv", help="drive the joints with a run log's present positions")
    p.add_argument("--plot", metavar="PNG", help="top-down plot of the spacecraft's path")
    p.add_argument("--animate", metavar="GIF|MP4", help="animation of the FSS with the arm")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--params", metavar="OVERLAY.json",
                   help="a parameter overlay (identify.py -o): its values replace params.json's")
    p.add_argument("--band", nargs="?", type=int, const=24, default=None, metavar="N",
                   help="also run N (default 24) Latin-hypercube variations of the assumed parameters "
                        "(params.json ranges): each figure as nominal [low, high], and its sensitivities")
    a = p.parse_args(argv)
    if not (math.isfinite(a.coast) and 0 <= a.coast <= 600):
        raise UsageError("--coast: must be between 0 and 600 s, got %s" % a.coast)
    if a.animate and not a.animate.lower().endswith((".gif", ".mp4")):
        raise UsageError("--animate: the file must end in .gif or .mp4, got %s" % a.animate)
    if a.plot and not a.plot.lower().endswith(".png"):
        raise UsageError("--plot: the file must end in .png, got %s" % a.plot)
    if a.from_log and a.scenario == "toro":
        raise UsageError("--from-log: the toro scenario uses the thesis' own joint motion, not a log")
    if a.band is not None and (a.scenario == "toro" or not 4 <= a.band <= 200):
        raise UsageError("--band: 4 to 200 runs of a MuJoCo scenario (not toro), got %s" % a.band)
    return a


def run(a, out=None):
    """Everything after the arguments; returns the exit status."""
    out = out or sys.stdout
    base_path = os.environ.get("PERSEUS_DYN_PARAMS") or None
    if a.params:
        from perseus.dynamics.identify import read_overlay
        from perseus.dynamics.params import with_values
        values = read_overlay(a.params)
        try:
            params = with_values(values, base_path)
        except (KeyError, IndexError, TypeError):
            raise UsageError("--params: %s names a number params.json does not have (%s)" % (
                a.params, ", ".join(sorted(values)))) from None
    else:
        params = load_params(base_path)
    if a.traj.startswith("@"):
        if a.traj[1:] not in NAMED_INPUTS:
            raise UsageError("TRAJ: unknown named input %s (known: %s)" % (
                a.traj, ", ".join("@" + n for n in NAMED_INPUTS)))
        build, named_mode = NAMED_INPUTS[a.traj[1:]]
        traj = build()
        mode = a.mode or named_mode
    else:
        traj = trj.read(a.traj)
        mode = a.mode or "smooth"
    log = read_runlog(a.from_log) if a.from_log else None
    res = predict(a.scenario, traj=traj, runlog=log, coast_s=a.coast, mode=mode, params=params)
    band = None
    if a.band is not None:
        from perseus.dynamics.band import run_band
        from perseus.dynamics.simulate import Drive
        drive = Drive.from_runlog(log) if log else Drive.from_trajectory(traj, mode)
        band = run_band(drive, a.scenario, a.coast, os.environ.get("PERSEUS_DYN_PARAMS") or None, a.band)
    ts_err = None
    if a.timestep_check and a.scenario != "toro":
        from perseus.dynamics.model import TIMESTEP_S
        fine = predict(a.scenario, traj=traj, runlog=log, coast_s=a.coast, mode=mode, params=params,
                       timestep_s=TIMESTEP_S / 2)
        ts_err = {"timestep_ms": TIMESTEP_S * 1000, "half_step_ms": TIMESTEP_S * 500}
        for key in ("v1_dx_m", "v1_dy_m", "v1_rot_deg", "com_dx_m", "com_dy_m"):
            ts_err[key] = abs(res.total[key] - fine.total[key])
    pic = toro_in_world(res, params) if a.scenario == "toro" else res
    if a.plot:
        from perseus.dynamics.viz import plot_path
        plot_path(pic, a.plot, params)
    if a.animate:
        from perseus.dynamics.viz import animate
        animate(pic, a.animate, params)
    if a.json:
        obj = res.to_json()
        if ts_err is not None:
            obj["timestep_error"] = ts_err
        if band is not None:
            from perseus.dynamics.band import band_json
            obj["band"] = band_json(band)
        out.write(json.dumps(obj) + "\n")
        for w in res.saturation_warnings():
            print("predict.py: " + w, file=sys.stderr)
        return 0
    src = ("run log %s (%s)" % (a.from_log, log.mode)) if log else ("trajectory %s (%s mode)" % (a.traj, res.mode))
    if a.traj.startswith("@") and not log:
        src += ", %d states" % traj.n
    if a.scenario == "toro":
        src = "the thesis' TORO model (Appendix D/E; TRAJ not used)"
    print("scenario %s, %s, coast %.1f s" % (a.scenario, src, a.coast), file=out)
    print("assumptions:", file=out)
    for line in res.assumptions:
        print("  - " + line, file=out)
    print(table_text(res), file=out)
    for w in res.saturation_warnings():
        print(w, file=out)
    if band is not None:
        from perseus.dynamics.band import band_text
        print(band_text(band), file=out)
    if ts_err is not None:
        print("time-step error (total, %g ms against %g ms): V1 dX %.4f m, dY %.4f m, rotation %.2f°, "
              "CoM dX %.4f m, dY %.4f m" % (ts_err["timestep_ms"], ts_err["half_step_ms"], ts_err["v1_dx_m"],
                                           ts_err["v1_dy_m"], ts_err["v1_rot_deg"], ts_err["com_dx_m"],
                                           ts_err["com_dy_m"]), file=out)
    if res.release_s is not None:
        print("gripper released the %s at %.3f s, last contact at %.3f s" % (
            "rail" if a.scenario == "rail" else "other FSS", res.release_s, res.contact_lost_s), file=out)
    if a.scenario != "toro" and not log and mode == "smooth":
        step = predict(a.scenario, traj=traj, coast_s=0.0, mode="step", params=params)
        print(peaks_text(res, step), file=out)
    print("computed in %.2f s" % res.wall_s, file=out)
    if a.plot:
        print("plot: %s" % a.plot, file=out)
    if a.animate:
        print("animation: %s" % a.animate, file=out)
    return 0


def main(argv=None):
    try:
        a = parse_args(argv)
        return run(a)
    except UsageError as e:
        print("predict.py: error: %s" % e, file=sys.stderr)
        return 2
    except (PerseusError, ScenarioError) as e:
        print("predict.py: error: %s" % e, file=sys.stderr)
        return 2
    except RuntimeError as e:
        print("predict.py: error: %s" % e, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
