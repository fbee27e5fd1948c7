#!/usr/bin/env python3
"""Export a run of the arm as an MCAP file for Foxglove (or any MCAP viewer).

  export_run.py RUNLOG.csv [--prediction PRED.json] [--fss-pose POSE.csv|POSE.json]
                [--result finished|stopped|failed] [--allow-gaps] -o RUN.mcap

RUNLOG.csv is the arm's run log (`log NAME`, push_traj.py --log-out; 12
columns, or 13 with `sent`). The file holds, on one time line that starts at
the log's first sample (t = 0):

  /perseus/sample         JSON (perseus.RunSample): every log row, with the goals and
                          present positions in counts and degrees (plot them)
  /arm/joint_goal         foxglove.JointStates: R0 R1 R2 GRIP goals, radians
  /arm/joint_present      foxglove.JointStates: the present positions, radians
  /tf                     foxglove.FrameTransforms: base -> link1 -> link2 -> link3 ->
                          gripper at the present positions (R0 R1 R2 and GRIP, the
                          URDF's joints), one message a sample
  /arm/model              foxglove.SceneUpdate, one message at t = 0: a box for the base,
                          each link and the gripper pad, locked to its frame
  /fss/pose, /tf_fss      foxglove.PoseInFrame (world) and foxglove.FrameTransforms
                          world -> base: the FSS pose over time, only when a
                          prediction or a motion capture is given

and the arm's URDF (host_tools/perseus/urdf.py, from the dynamics model's
parameter file) as the attachment `perseus_arm.urdf` and beside RUN.mcap as
RUN.urdf (load it as a URDF layer in the 3D panel: its links are the frames
of /tf). Metadata `perseus-run`: trajectory, mode, log_name, firmware_version,
result, samples, period_ms, columns, source, urdf_attachment, urdf_file;
`perseus-prediction` (scenario, total as JSON) when --prediction is given.

FSS pose samples are t (s), x, y (m), yaw (rad, counter-clockwise about +z) of
the base frame in the world frame, t = 0 at the start of the trajectory phase
(the first smooth or step sample; the log's start if it has none). Given as
  - --prediction: host_tools/predict.py --json. Its "fss_pose" (or "samples"),
    a list of {"t", "x", "y", "yaw"} objects or an object of four equal lists,
    if it has one; else the key poses its "phases" give: the base at t = 0 and
    at the end of each phase (actuation, coast), summing each phase's dt_s,
    v1_dx_m, v1_dy_m and v1_rot_deg (CCW, degrees);
  - --fss-pose (a motion capture, overrides the prediction's poses): the same
    JSON, or CSV with the header t,x,y,yaw.

`result` is --result if given, else what the log says: failed (a fault
phase), cut (no end line), unknown.

Exit codes: 0 written; 2 bad input (a log with gaps or a truncated line, a bad
flag or file: one line naming file and line); 3 internal error.
"""
import argparse
import csv
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

from perseus import files, runlog, units, urdf              # noqa: E402
from perseus.errors import FileFormatError, InputError, PerseusError  # noqa: E402

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 2, 3
CHANNEL_NAMES = ("R0", "R1", "R2", "GRIP")
COUNT_KEYS = ("r0", "r1", "r2", "grip")
URDF_ATTACHMENT = "perseus_arm.urdf"

SAMPLE_SCHEMA = {
    "title": "perseus.RunSample",
    "description": "One row of the PERSEUS run log (docs/configuration.md), counts and degrees",
    "type": "object",
    "properties": {
        "run_ms": {"type": "number", "description": "time since the log's first sample"},
        "t_ms": {"type": "integer", "description": "time in the current phase (the log's)"},
        "cycle": {"type": "integer"},
        "phase": {"type": "integer"},
        "phase_name": {"type": "string"},
        "goal_counts": {"type": "object"},
        "present_counts": {"type": "object"},
        "goal_deg": {"type": "object"},
        "present_deg": {"type": "object"},
        "error_counts": {"type": "object", "description": "goal - present (null: no goal sent yet)"},
        "error_deg": {"type": "object", "description": "goal - present, degrees (the tracking error)"},
        "health": {"type": "integer", "description": "bit i: channel i replied"},
        "sent": {"type": "integer", "description": "1: the goals went out this cycle (newer logs only)"},
    },
}


class UsageError(PerseusError):
    """argparse's complaint, as one of ours."""


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def parser():
    p = Parser(prog="export_run.py", description="Export a PERSEUS run log as MCAP for Foxglove.")
    p.add_argument("log", metavar="RUNLOG.csv")
    p.add_argument("-o", "--output", required=True, metavar="RUN.mcap")
    p.add_argument("--prediction", metavar="PRED.json", help="host_tools/predict.py --json output")
    p.add_argument("--fss-pose", metavar="POSE", help="FSS pose samples: CSV t,x,y,yaw or JSON")
    p.add_argument("--result", choices=("finished", "stopped", "failed"),
                   help="the run's result, if known (the log itself does not say finished/stopped)")
    p.add_argument("--allow-gaps", action="store_true",
                   help="export a log with missing samples (dropped on a slow card) instead of refusing it")
    p.add_argument("--start-time", metavar="UTC", type=start_time,
                   help="the run's real start (ISO 8601, e.g. 2026-12-24T14:05:00Z, or Unix seconds): "
                        "messages are stamped with real time instead of from 0")
    return p


def start_time(text):
    """Nanoseconds since the Unix epoch of an ISO 8601 time or a number of seconds."""
    import datetime
    try:
        return int(round(float(text) * 1e9))
    except ValueError:
        pass
    try:
        d = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise argparse.ArgumentTypeError("%r is not an ISO 8601 time or Unix seconds" % text)
    if d.tzinfo is None:
        d = d.replace(tzinfo=datetime.timezone.utc)
    return int(round(d.timestamp() * 1e9))


# --- FSS pose samples -----------------------------------------------------------

def _pose_list(obj, source):
    """[(t, x, y, yaw)] from a list of objects or an object of four lists."""
    keys = ("t", "x", "y", "yaw")
    try:
        if isinstance(obj, dict) and all(k in obj for k in keys):
            cols = [list(obj[k]) for k in keys]
            if len({len(c) for c in cols}) != 1:
                raise FileFormatError("t, x, y, yaw lists differ in length", source=source)
            rows = list(zip(*cols))
        elif isinstance(obj, list):
            rows = [tuple(o[k] for k in keys) for o in obj]
        else:
            raise FileFormatError("FSS pose samples must be a list of {t, x, y, yaw} or an object "
                                  "of t, x, y, yaw lists", source=source)
        out = [tuple(float(v) for v in r) for r in rows]
    except (KeyError, TypeError, ValueError):
        raise FileFormatError("every FSS pose sample needs numbers t, x, y, yaw", source=source) from None
    if not out:
        raise FileFormatError("no FSS pose samples", source=source)
    for a, b in zip(out, out[1:]):
        if b[0] < a[0]:
            raise FileFormatError(f"FSS pose time {b[0]} after {a[0]}: times must not go back", source=source)
    if not all(math.isfinite(v) for r in out for v in r):
        raise FileFormatError("FSS pose samples must be finite numbers", source=source)
    return out


def pose_from_json(obj, source):
    """The pose samples of a prediction or pose JSON (see the module text)."""
    if isinstance(obj, dict):
        for key in ("fss_pose", "samples", "base_pose", "pose"):
            if key in obj:
                return _pose_list(obj[key], source)
    return _pose_list(obj, source)


def pose_from_phases(pred, source):
    """Key poses of predict.py --json's phases: the base (V1) at t = 0 and at the end of each
    phase, from the phases' dt_s, v1_dx_m, v1_dy_m, v1_rot_deg (the changes over each phase)."""
    phases = pred.get("phases")
    if not isinstance(phases, list) or not phases:
        raise FileFormatError("the prediction has no phases", source=source)
    out = [(0.0, 0.0, 0.0, 0.0)]
    try:
        for ph in phases:
            t, x, y, yaw = out[-1]
            out.append((t + float(ph["dt_s"]), x + float(ph["v1_dx_m"]), y + float(ph["v1_dy_m"]),
                        yaw + math.radians(float(ph["v1_rot_deg"]))))
    except (KeyError, TypeError, ValueError):
        raise FileFormatError("every prediction phase needs numbers dt_s, v1_dx_m, v1_dy_m, v1_rot_deg",
                              source=source) from None
    return _pose_list([dict(zip(("t", "x", "y", "yaw"), r)) for r in out], source)


def read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise FileFormatError(f"cannot read: {e.strerror}", source=path) from None
    except json.JSONDecodeError as e:
        raise FileFormatError(f"not JSON: {e.msg}", line=e.lineno, source=path) from None


def read_pose_file(path):
    """--fss-pose: CSV (header t,x,y,yaw) or JSON."""
    if path.lower().endswith(".json"):
        return pose_from_json(read_json(path), path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise FileFormatError(f"cannot read: {e.strerror}", source=path) from None
    try:
        return _pose_list([{k: r[k] for k in ("t", "x", "y", "yaw")} for r in rows], path)
    except KeyError:
        raise FileFormatError("the CSV header must name t,x,y,yaw", line=1, source=path) from None


# --- the MCAP -------------------------------------------------------------------

_T0_NS = [0]   # --start-time: the run's real start; 0: the log's own time line from 0


def _ns(ms):
    return _T0_NS[0] + int(round(ms * 1e6))


def _deg(ch, count):
    return units.count_to_deg(ch, count)


def goal_sent_from(log):
    """Index of the first row whose goals went out: before it the goals are no
    position (a log's first sample holds 0 counts, -180 deg, that were never sent).
    Logs without the `sent` column: the first row with a goal other than all zeros."""
    for i, r in enumerate(log.rows):
        if (r["sent"] == 1) if log.has_sent else any(r["goal_" + k] for k in COUNT_KEYS):
            return i
    return len(log.rows)


def sample_message(log, row, run_ms, goal_sent=True):
    goal = {COUNT_KEYS[c]: row["goal_" + COUNT_KEYS[c]] for c in range(4)}
    pres = {COUNT_KEYS[c]: row["present_" + COUNT_KEYS[c]] for c in range(4)}
    gdeg = {k: _deg(c, goal[k]) for c, k in enumerate(COUNT_KEYS)}
    pdeg = {k: _deg(c, pres[k]) for c, k in enumerate(COUNT_KEYS)}
    msg = {"run_ms": run_ms, "t_ms": row["t_ms"], "cycle": row["cycle"], "phase": row["phase"],
           "phase_name": runlog.PHASES[row["phase"]],
           "goal_counts": goal, "present_counts": pres,
           "goal_deg": gdeg if goal_sent else {k: None for k in COUNT_KEYS},
           "present_deg": pdeg,
           "error_counts": {k: goal[k] - pres[k] if goal_sent else None for k in COUNT_KEYS},
           "error_deg": {k: round(gdeg[k] - pdeg[k], 4) if goal_sent else None for k in COUNT_KEYS},
           "health": row["health"]}
    if log.has_sent:
        msg["sent"] = row["sent"]
    return msg


def trajectory_start_ms(log, times):
    """Run time of the first smooth/step sample (0 if none): t = 0 of the FSS pose."""
    for r, t in zip(log.rows, times):
        if r["phase"] in runlog.TRAJECTORY_PHASES:
            return t
    return 0.0


def metadata(log, result, period, args, urdf_file):
    return {"trajectory": log.trajectory, "mode": log.mode, "log_name": log.log_name,
            "firmware_version": log.firmware or "unknown (the log names no firmware)",
            "result": result, "samples": str(len(log.rows)), "period_ms": "%g" % period,
            "columns": ",".join(log.columns), "source": os.path.basename(args.log),
            "end_line": json.dumps(log.end) if log.end else "missing (log cut)",
            "urdf_attachment": URDF_ATTACHMENT, "urdf_file": os.path.basename(urdf_file)}


def write_mcap(path, log, poses, pose_t0_ms, meta, prediction_meta, urdf_xml):
    """Writes the MCAP with the foxglove SDK (well-known schemas); returns {topic: count}."""
    import foxglove
    from foxglove import channels as fch
    from foxglove import messages as fm
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions

    ctx = foxglove.Context()
    counts = {}

    def count(topic):
        counts[topic] = counts.get(topic, 0) + 1

    def ts(ms):
        ns = _ns(ms)
        return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    def tf(parent, child, xyz, q, stamp):
        return fm.FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                                 translation=fm.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]),
                                 rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    opts = MCAPWriteOptions(compression=MCAPCompression.Lz4)
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=ctx, writer_options=opts)
    try:
        sample_ch = foxglove.Channel("/perseus/sample", schema=SAMPLE_SCHEMA, context=ctx)
        goal_ch = fch.JointStatesChannel("/arm/joint_goal", context=ctx)
        pres_ch = fch.JointStatesChannel("/arm/joint_present", context=ctx)
        tf_ch = fch.FrameTransformsChannel("/tf", context=ctx)
        params = urdf.load_params()
        origins = urdf.joint_origins(params)
        # the arm's bodies once, each locked to its frame: the 3D panel draws the arm moving
        # with /tf even before the URDF is loaded
        model_ch = fch.SceneUpdateChannel("/arm/model", context=ctx)
        entities = []
        for frame, _, _, size, centre, rgba in urdf.bodies(params):
            cube = fm.CubePrimitive(pose=fm.Pose(position=fm.Vector3(x=centre[0], y=centre[1], z=centre[2]),
                                                 orientation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                    size=fm.Vector3(x=size[0], y=size[1], z=size[2]),
                                    color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))
            entities.append(fm.SceneEntity(timestamp=ts(0.0), frame_id=frame, id=frame, frame_locked=True,
                                           cubes=[cube]))
        model_ch.log(fm.SceneUpdate(entities=entities), log_time=_ns(0.0))
        count("/arm/model")
        # the URDF where Foxglove's 3D panel loads it: a URDF layer with source "topic"
        # (it does not read an MCAP attachment)
        from perseus.armscene import DESCRIPTION_SCHEMA
        desc_ch = foxglove.Channel("/robot_description", schema=DESCRIPTION_SCHEMA, context=ctx)
        desc_ch.log({"data": urdf_xml}, log_time=_ns(0.0))
        count("/robot_description")
        times = log.run_ms(float(meta["period_ms"]))
        first_sent = goal_sent_from(log)

        for k_row, (row, t) in enumerate(zip(log.rows, times)):
            stamp, ns = ts(t), _ns(t)
            sent = k_row >= first_sent
            sample_ch.log(sample_message(log, row, t, sent), log_time=ns)
            count("/perseus/sample")
            for ch, kind in ((goal_ch, "goal_"), (pres_ch, "present_")):
                if kind == "goal_" and not sent:
                    continue
                joints = [fm.JointState(name=CHANNEL_NAMES[c],
                                        position=math.radians(_deg(c, row[kind + COUNT_KEYS[c]])))
                          for c in range(4)]
                ch.log(fm.JointStates(timestamp=stamp, joints=joints), log_time=ns)
            if sent:
                count("/arm/joint_goal")
            count("/arm/joint_present")
            angles = [math.radians(_deg(c, row["present_" + COUNT_KEYS[c]])) for c in range(4)]
            transforms = [tf(parent, child, xyz, q, stamp)
                          for (parent, child, xyz), q in zip(origins, urdf.frame_rotations(angles))]
            tf_ch.log(fm.FrameTransforms(transforms=transforms), log_time=ns)
            count("/tf")
        if poses:
            pose_ch = fch.PoseInFrameChannel("/fss/pose", context=ctx)
            fss_tf_ch = fch.FrameTransformsChannel("/tf_fss", context=ctx)
            for (pt, x, y, yaw) in poses:
                t = pose_t0_ms + pt * 1000.0
                if t < 0:
                    continue
                stamp, ns = ts(t), _ns(t)
                q = urdf.yaw_rotation(yaw)
                pose = fm.Pose(position=fm.Vector3(x=x, y=y, z=0.0),
                               orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
                pose_ch.log(fm.PoseInFrame(timestamp=stamp, frame_id="world", pose=pose), log_time=ns)
                fss_tf_ch.log(fm.FrameTransforms(transforms=[tf("world", "base", (x, y, 0.0), q, stamp)]),
                              log_time=ns)
                count("/fss/pose")
                count("/tf_fss")
        writer.attach(log_time=0, create_time=0, name=URDF_ATTACHMENT, media_type="application/xml",
                      data=urdf_xml.encode("utf-8"))
        writer.write_metadata("perseus-run", meta)
        if prediction_meta:
            writer.write_metadata("perseus-prediction", prediction_meta)
    finally:
        writer.close()
    return counts


def _write_text_atomic(path, text):
    files.write_atomic(path, text)   # the user's umask


def export(args):
    log = runlog.read(args.log, allow_gaps=args.allow_gaps)
    out = os.path.abspath(args.output)
    if not os.path.isdir(os.path.dirname(out)):
        raise InputError("-o", f"no such directory: {os.path.dirname(out)}")
    poses, prediction_meta = [], None
    if args.prediction:
        pred = read_json(args.prediction)
        if not isinstance(pred, dict):
            raise FileFormatError("a prediction is a JSON object (scenario, phases, total)",
                                  source=args.prediction)
        prediction_meta = {k: json.dumps(pred[k], sort_keys=True) for k in ("scenario", "total") if k in pred}
        prediction_meta["source"] = os.path.basename(args.prediction)
        if any(k in pred for k in ("fss_pose", "samples", "base_pose", "pose")):
            poses = pose_from_json(pred, args.prediction)
        else:
            poses = pose_from_phases(pred, args.prediction)
    if args.fss_pose:
        poses = read_pose_file(args.fss_pose)
    period = log.period_ms()
    times = log.run_ms(period)
    result = args.result or log.result()
    _T0_NS[0] = args.start_time or 0
    urdf_file = os.path.splitext(out)[0] + ".urdf"
    meta = metadata(log, result, period, args, urdf_file)
    from perseus import layout
    _write_text_atomic(os.path.splitext(out)[0] + ".layout.json", layout.arm_layout_json())
    urdf_xml = urdf.urdf_text()
    _write_text_atomic(urdf_file, urdf_xml)
    tmp = out + ".part"
    try:
        counts = write_mcap(tmp, log, poses, trajectory_start_ms(log, times), meta, prediction_meta, urdf_xml)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return log, counts, meta, urdf_file


def main(argv=None):
    try:
        a = parser().parse_args(sys.argv[1:] if argv is None else list(argv))
        log, counts, meta, urdf_file = export(a)
    except PerseusError as e:
        print(f"export_run: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # a bug: one line, not a traceback
        print(f"export_run: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_INTERNAL
    summary = ", ".join(f"{t} {n}" for t, n in sorted(counts.items()))
    print(f"wrote {a.output}: {meta['log_name']} {meta['trajectory']} {meta['mode']} result={meta['result']} "
          f"firmware={meta['firmware_version']}; messages: {summary}; URDF {urdf_file}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
