#!/usr/bin/env python3
"""Fit the dynamics model to a measured run: release speed, table friction, servo stiffness.

  identify.py RUNLOG CAPTURE [--v1 NAME] [--format perseus|vicon] [--map MAP.json]
              [--scenario rail|static-fss|floating-fss] [--start S | --sync LOG_S=CAPTURE_S]
              [-o OVERLAY.json] [--json]

RUNLOG is the arm's run log of the run (LOGS/Rnnnnn.CSV), CAPTURE the motion
capture of the same run (as analyse_run.py reads it). Prints each estimate with
the fit's residual; -o writes them as a parameter overlay that
`predict.py --params OVERLAY.json` uses. See docs/dynamics.md "Fit the model to a measured run".

Exit 0 on success, 2 on bad input.
"""
import argparse
import json
import os
import sys

from perseus.errors import PerseusError
from perseus.dynamics.identify import identify, write_overlay
from perseus.dynamics.mocap import pick, read_capture
from perseus.dynamics.runlog import read_runlog  # noqa: E402


def _sync(text):
    try:
        a, b = (float(v) for v in text.split("="))
    except ValueError:
        raise argparse.ArgumentTypeError("expected LOG_S=CAPTURE_S (two numbers of seconds), got %r" % text) from None
    return a, b


def parse_args(argv):
    p = argparse.ArgumentParser(prog="identify.py", description="fit the dynamics model to a measured run")
    p.add_argument("runlog", metavar="RUNLOG")
    p.add_argument("capture", metavar="CAPTURE")
    p.add_argument("--v1", default="V1", help="the PERSEUS FSS's name in the capture (default V1)")
    p.add_argument("--format", choices=("perseus", "vicon"), default="perseus")
    p.add_argument("--map", metavar="MAP.json", help="column mapping of another CSV layout")
    p.add_argument("--scenario", choices=("rail", "static-fss", "floating-fss"), default="rail")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--start", type=float, metavar="S", help="capture time of the run's start (default: from the motion's onset)")
    g.add_argument("--sync", type=_sync, metavar="LOG_S=CAPTURE_S",
                   help="a sync mark: the same event on the run log's clock (s from the trajectory phase's start) "
                        "and in the capture (s), as analyse_run.py --sync")
    p.add_argument("-o", "--output", metavar="OVERLAY.json", help="write the parameter overlay for predict.py --params")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p.parse_args(argv)


def text(fit):
    c = fit["coast"]
    lines = ["fit of the %s model to the run (capture start %.3f s):" % (fit["scenario"], fit["capture_start_s"]),
             "  release speed   %.4f m/s at the contact loss (%.3f s)" % (fit["release_speed_m_s"], fit["contact_lost_s"]),
             "  friction        %.4f N  (coast %.1f-%.1f s: %.4f m/s, deceleration %.5f m/s², "
             "residual %.2f mm RMS over %d frames)" % (fit["friction_n"], c["from_s"], c["to_s"], c["v0_m_s"],
                                                      c["decel_m_s2"], 1000 * c["residual_rms_m"], c["frames"]),
             "  stiffness       %.2f N m/rad  (joints' residual %.2f counts RMS against the logged present positions)"
             % (fit["stiffness_nm_per_rad"], fit["joint_residual_rms_counts"])]
    lines += ["  note: " + n for n in fit["notes"]]
    return "\n".join(lines)


def main(argv=None):
    try:
        a = parse_args(argv)
        log = read_runlog(a.runlog)
        v1 = pick(read_capture(a.capture, a.format, a.map), a.v1, a.capture)
        start = a.sync[1] - a.sync[0] if a.sync else a.start
        fit = identify(log, v1, a.scenario, os.environ.get("PERSEUS_DYN_PARAMS") or None, start)
        if a.output:
            write_overlay(a.output, fit, {"runlog": a.runlog, "capture": a.capture})
        if a.json:
            print(json.dumps(fit))
        else:
            print(text(fit))
            if a.output:
                print("overlay: %s (predict.py --params %s)" % (a.output, a.output))
        return 0
    except (PerseusError, ValueError) as e:
        print("identify.py: error: %s" % e, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
