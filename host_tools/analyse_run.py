#!/usr/bin/env python3
"""What did the maneuver do to the spacecraft? Motion capture against prediction.

  analyse_run.py CAPTURE.csv RUNLOG.csv [--format perseus|vicon] [--map MAP.json]
                 [--v1 NAME] [--v2 NAME] [--v1-com DX,DY] [--v2-com DX,DY]
                 [--scenario NAME] [--coast S] [--start S | --sync LOG_S=CAPTURE_S] [--json]

CAPTURE is a motion-capture export with a time column and x, y, yaw per rigid
body (layouts and the column mapping: docs/dynamics.md, "Motion capture";
--format vicon reads Vicon's CSV export). RUNLOG is the arm's run log of the
same run. The two are aligned on the run's start (a sync mark --sync, the
capture time --start, or else the motion's onset). Frames no FSS can produce
(a marker flip, two bodies swapped, a jump) are repaired or dropped, and
said (perseus/dynamics/cleanup.py). Displacements are in V1's start frame
(the prediction's axes); --v1-com/--v2-com move a rigid body's origin to the
FSS's centre of mass. Prints the thesis'
Table 6 columns for the measured motion and, beside them, the prediction of
--scenario driven by the run log's joint positions (default floating-fss when
--v2 is given, else rail), and the external force that the measured centre of
mass drift implies (two bodies only). Exit 0, or 2 on bad input.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

from perseus import units  # noqa: E402
from perseus.errors import PerseusError, FileFormatError  # noqa: E402
from perseus.dynamics import measure  # noqa: E402
from perseus.dynamics.mocap import pick, read_capture  # noqa: E402
from perseus.dynamics.params import load_params  # noqa: E402
from perseus.dynamics.runlog import read_runlog  # noqa: E402
from perseus.dynamics.scenarios import SCENARIOS  # noqa: E402
from perseus.dynamics.simulate import Drive, ScenarioError, simulate, table_rows  # noqa: E402

KEYS = ("v1_dx_m", "v1_dy_m", "v1_rot_deg", "v2_dx_m", "v2_dy_m", "com_dx_m", "com_dy_m")


def _pair(text, what):
    parts = text.replace("=", ",").split(",")
    try:
        vals = tuple(float(v) for v in parts)
    except ValueError:
        vals = ()
    if len(vals) != 2 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError("expected %s, got %r" % (what, text))
    return vals


def _sync(text):
    return _pair(text, "LOG_S=CAPTURE_S (two numbers of seconds)")


def _offset(text):
    return _pair(text, "DX,DY in metres")


def at_com(body, offset):
    """The body's path moved from its rigid body's origin to its CoM (offset in its own frame)."""
    from perseus.dynamics.mocap import Body
    dx, dy = offset
    if dx == 0 and dy == 0:
        return body
    c, s = np.cos(body.yaw), np.sin(body.yaw)
    return Body(body.name, body.t, body.x + c * dx - s * dy, body.y + s * dx + c * dy, body.yaw)


def in_start_frame(rows, yaw0):
    """Rows with every dX/dY turned into V1's start frame (the prediction's axes)."""
    c, s = math.cos(-yaw0), math.sin(-yaw0)
    out = []
    for r in rows:
        r = dict(r)
        for a, b in (("v1_dx_m", "v1_dy_m"), ("v2_dx_m", "v2_dy_m"), ("com_dx_m", "com_dy_m")):
            if r.get(a) is not None:
                r[a], r[b] = c * r[a] - s * r[b], s * r[a] + c * r[b]
        out.append(r)
    return out


def parse_args(argv):
    p = argparse.ArgumentParser(prog="analyse_run.py", description="measured FSS motion against the prediction")
    p.add_argument("capture", metavar="CAPTURE.csv")
    p.add_argument("runlog", metavar="RUNLOG.csv")
    p.add_argument("--format", choices=("perseus", "vicon"), default="perseus", help="capture layout (default perseus)")
    p.add_argument("--map", metavar="MAP.json", help="column mapping for the perseus layout")
    p.add_argument("--v1", default="V1", metavar="NAME", help="rigid body of the PERSEUS FSS (default V1)")
    p.add_argument("--v2", metavar="NAME", help="rigid body of the second FSS, if any")
    p.add_argument("--scenario", choices=[s for s in SCENARIOS if s != "toro"], metavar="NAME",
                   help="prediction to compare with (rail, static-fss, floating-fss, free)")
    p.add_argument("--coast", type=float, metavar="S", help="coast to measure, s (default: to the end of the capture)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--start", type=float, metavar="S", help="capture time of the run's start (default: motion onset)")
    g.add_argument("--sync", type=_sync, metavar="LOG_S=CAPTURE_S",
                   help="a sync mark: the same event on the run log's clock (s from the trajectory phase's "
                        "start) and in the capture (s); the run's start follows from it")
    p.add_argument("--v1-com", type=_offset, default=(0.0, 0.0), metavar="DX,DY",
                   help="the PERSEUS FSS's CoM in its rigid body's frame, m (default 0,0: the body's origin)")
    p.add_argument("--v2-com", type=_offset, default=(0.0, 0.0), metavar="DX,DY",
                   help="the second FSS's CoM in its rigid body's frame, m")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    a = p.parse_args(argv)
    if a.coast is not None and not (math.isfinite(a.coast) and a.coast >= 0):
        p.error("--coast must be >= 0")
    if a.map and a.format != "perseus":
        p.error("--map applies to the perseus layout only")
    return a


def analyse(a):
    """Measured and predicted rows, the force, and notes."""
    params = load_params(os.environ.get("PERSEUS_DYN_PARAMS") or None)
    bodies = read_capture(a.capture, a.format, a.map)
    v1 = pick(bodies, a.v1, a.capture)
    v2 = pick(bodies, a.v2, a.capture) if a.v2 else None
    from perseus.dynamics.cleanup import clean
    cleaned, repairs = clean([v1] if v2 is None else [v1, v2])
    v1 = at_com(cleaned[0], a.v1_com)
    v2 = at_com(cleaned[1], a.v2_com) if v2 is not None else None
    log = read_runlog(a.runlog)
    scenario = a.scenario or ("floating-fss" if v2 is not None else "rail")
    t_cap_end = float(v1.t[-1])
    notes = list(repairs)
    # the prediction, driven by what the joints really did, long enough for the whole capture
    t_act = log.duration_s
    pred_coast = a.coast if a.coast is not None else max(0.0, t_cap_end - t_act)
    pred = simulate(Drive.from_runlog(log), scenario, pred_coast, params)
    if a.sync is not None:
        t_start = a.sync[1] - a.sync[0]
        notes.append("aligned on the sync mark: run log %.3f s = capture %.3f s" % a.sync)
    elif a.start is None:
        t_on_pred = measure.onset(pred.t, pred.v1[:, :2])
        t_on_cap = measure.onset(v1.t, np.stack([v1.x, v1.y], axis=1))
        if t_on_pred is None or t_on_cap is None:
            raise FileFormatError("cannot find the motion's start in the %s (V1 never moves %.0f mm); give --start" % (
                "prediction" if t_on_pred is None else "capture", 1000 * measure.ONSET_M), source=a.capture)
        t_start = t_on_cap - t_on_pred
        notes.append("aligned on the onset of V1's motion: capture %.3f s, prediction %.3f s after the run's start "
                     "(wrong where the motion does not look like the prediction: give --sync)" % (t_on_cap, t_on_pred))
    else:
        t_start = a.start
    if t_start < 0 or t_start + t_act > t_cap_end:
        raise FileFormatError("the capture (%.2f s long) does not cover the run's actuation (%.2f s from %.2f s)" % (
            t_cap_end, t_act, t_start), source=a.capture)
    coast = a.coast if a.coast is not None else max(0.0, t_cap_end - t_start - t_act)
    t_end = min(t_cap_end, t_start + t_act + coast)
    coast = t_end - t_start - t_act
    m1 = params.base.mass_kg + sum(link.mass_kg for link in params.arm.links)
    m2 = params.fss2.mass_kg
    j_end = {"actuation": [units.joint_count_to_deg(c) for c in log.present[-1, :3]],
             "coast": [units.joint_count_to_deg(c) for c in log.present[-1, :3]]}
    meas_phases, meas_total = measure.measured_rows(v1, v2, t_start, t_act, t_end, m1, m2, j_end, a.capture)
    # in V1's start frame, the prediction's axes (its +y the rigid body's +y at the start)
    yaw0 = float(measure.value_at(v1, t_start, a.capture)[2])
    meas_phases = in_start_frame(meas_phases, yaw0)
    meas_total = in_start_frame([meas_total], yaw0)[0]
    keep = pred.t <= t_act + coast + 1e-9
    p_phases, p_total = table_rows(pred.t[keep], pred.v1[keep], None if pred.v2 is None else pred.v2[keep],
                                   pred.com[keep], pred.joints[keep], pred.actuation_end_s)
    force = measure.implied_force(meas_total, m1 + m2) if v2 is not None else None
    if not log.complete:
        notes.append("the run log has no end line (cut by a reset?)")
    lost = 1.0 - float(v1.valid().mean())
    if lost > 0:
        notes.append("V1 untracked in %.1f %% of the frames" % (100 * lost))
    return {"scenario": scenario, "capture_start_s": t_start,
            "measured": {"phases": meas_phases, "total": meas_total},
            "predicted": {"phases": p_phases, "total": p_total},
            "external_force_n": force, "notes": notes}


def _cell(v, spec):
    return "n/a" if v is None else format(v, spec)


def text(out):
    lines = ["scenario %s; run start at %.3f s of the capture" % (out["scenario"], out["capture_start_s"])]
    head = "%-10s %-9s %7s %9s %9s %8s %9s %9s %9s %9s" % (
        "phase", "", "dT s", "V1 dX m", "V1 dY m", "V1 rot", "V2 dX m", "V2 dY m", "CoM dX m", "CoM dY m")
    lines += [head, "-" * len(head)]
    meas = out["measured"]["phases"] + [out["measured"]["total"]]
    pred = out["predicted"]["phases"] + [out["predicted"]["total"]]
    for m, p in zip(meas, pred):
        for label, r in (("measured", m), ("predicted", p)):
            lines.append("%-10s %-9s %7.3f %9.4f %9.4f %7.2f° %9s %9s %9s %9s" % (
                r["name"] if label == "measured" else "", label, r["dt_s"], r["v1_dx_m"], r["v1_dy_m"], r["v1_rot_deg"],
                _cell(r["v2_dx_m"], ".4f"), _cell(r["v2_dy_m"], ".4f"), _cell(r["com_dx_m"], ".4f"),
                _cell(r["com_dy_m"], ".4f")))
    f = out["external_force_n"]
    lines.append("external force implied by the measured CoM drift (constant, from rest): %s" % (
        "n/a (needs two bodies)" if f is None else "%.1f mN" % (1000 * f)))
    lines += ["note: " + n for n in out["notes"]]
    return "\n".join(lines)


def main(argv=None):
    try:
        a = parse_args(argv)
        out = analyse(a)
    except (PerseusError, ScenarioError) as e:
        print("analyse_run.py: error: %s" % e, file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(out))
    else:
        print(text(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
