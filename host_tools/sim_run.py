#!/usr/bin/env python3
"""`make sim`: the main job of the arm, in simulation.

Starts the emulated XH430 chain and the real firmware built for Linux,
generates the push maneuver, uploads it over TCP with authentication, runs it
smoothly, and prints a summary (planned and actual duration, waypoints
passed, stops between waypoints, largest tracking error) measured on the
emulator's record, with a plot of commanded against actual motion.
Everything started is stopped again; exit 0 only if all of it succeeded.

  sim_run.py [--build build/native] [--out sim_out] [--preset push|swing] [--mode smooth|step]
  sim_run.py --serve [--tcp-port N]     (`perseus sim --serve`: keep a simulated arm up)

The output folder is the tool's own: it makes it (with a marker file,
.perseus-sim) and refuses a non-empty folder it did not make; it replaces
only its own files there. --serve keeps the emulator and the firmware
running, prints the arm's address and key file, and stops both on Ctrl-C.

Exit codes: 0 ok; 1 the run failed; 2 bad input (flags, the output folder, no build).
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import threading
import time

import shutil

from perseus import trajectory as trj
from perseus.stopsignals import stop_on_signals
from perseus.simarm import SimArm, SimError

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MARKER = ".perseus-sim"

JOINT_IDS = (1, 2, 3)
REST_CPS = 20.0       # below this a joint counts as at rest (counts per second)
REST_WINDOW_S = 0.05  # speed is measured over this window: the goal stream is 10 ms steps


def log(msg):
    print("sim: " + msg, flush=True)


def run_tool(args, timeout, lines=None):
    """Runs a host tool, echoing its output (also appended to `lines` if given)."""
    p = subprocess.run([sys.executable] + args, capture_output=True, text=True, timeout=timeout)
    for line in (p.stdout + p.stderr).splitlines():
        print("    " + line)
        if lines is not None:
            lines.append(line)
    return p.returncode


def device_waypoints(lines):
    """The device's own count from its `run finished` report (push_traj.py's
    "arm: run finished: ... waypoints=P/N" line): "P/N", or None if absent."""
    for line in lines:
        m = re.match(r"arm: run \w+: .*\bwaypoints=(\d+/\d+)", line)
        if m:
            return m.group(1)
    return None


def read_record(path):
    """The emulator's time series: {id: [(t, goal, present, velocity)]}."""
    series = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            series.setdefault(int(row["id"]), []).append(
                (float(row["t"]), int(row["goal_position"]), int(row["present_position"]),
                 int(row["present_velocity"])))
    for rows in series.values():
        rows.sort()
    return series


def goal_writes(path):
    """(t, {id: goal}) of every Goal Position sync write the emulator received."""
    out = []
    with open(path) as f:
        for row in csv.DictReader(f):
            if row["instruction"] != "sync_write" or row.get("address") != "116":
                continue
            vals = json.loads(row["values"])
            out.append((float(row["t"]), {int(k): int(v) for k, v in vals.items()}))
    return out


def crossing(ts, vs, level, rising):
    """First time the series crosses level (linear between samples), or None."""
    for k in range(1, len(ts)):
        a, b = vs[k - 1], vs[k]
        if (rising and a < level <= b) or (not rising and a > level >= b):
            return ts[k - 1] + (ts[k] - ts[k - 1]) * (level - a) / float(b - a)
    return None


def analyse(traj, series, writes, gripper_offset=1024):
    """Summary figures of the trajectory phase, from the emulator's record only.

    Timing: for every joint that travels, the times its commanded goal (as the
    emulator received it) crosses 10 % and 90 % of its travel, against the
    same crossings of the planned PCHIP curve; their ratio scales the planned
    duration (a goal stream rounded to counts sits on its end values for a
    while, so the first and last change would understate it).
    Stops: a joint's speed (present position over 50 ms) below 5 % of its
    peak, strictly between the first and last waypoint (8 % margin at each
    end, where the motion starts and ends at rest by design)."""
    import numpy as np
    planned = traj.t_ms[-1]
    fine = np.arange(0, planned + 1, 1.0)
    curve = traj.curve(fine)
    ratios, offsets = [], []
    for c, i in enumerate(JOINT_IDS):
        c0, c1 = traj.counts[0][c], traj.counts[-1][c]
        if abs(c1 - c0) < 100:
            continue
        rising = c1 > c0
        lo, hi = c0 + 0.1 * (c1 - c0), c0 + 0.9 * (c1 - c0)
        p10 = crossing(list(fine), list(curve[:, c]), lo, rising)
        p90 = crossing(list(fine), list(curve[:, c]), hi, rising)
        wt = [t * 1000.0 for t, g in writes if i in g]
        wv = [g[i] for t, g in writes if i in g]
        a10, a90 = crossing(wt, wv, lo, rising), crossing(wt, wv, hi, rising)
        if None in (p10, p90, a10, a90):
            continue
        ratios.append((a90 - a10) / (p90 - p10))
        offsets.append(a10 - p10)
    if not ratios:
        return None
    ratio = sum(ratios) / len(ratios)
    t0 = (sum(offsets) / len(offsets)) / 1000.0
    t1 = t0 + planned * ratio / 1000.0
    margin = 0.08 * (t1 - t0)
    stops, worst = 0, 0
    for c, i in enumerate(JOINT_IDS):
        rows = series.get(i, [])
        ts = np.array([r[0] for r in rows])
        ps = np.array([r[2] for r in rows], dtype=float)
        gs = np.array([r[1] for r in rows], dtype=float)
        grid = np.arange(t0 + margin, t1 - margin, 0.01)
        if len(ts) < 2 or len(grid) < 3:
            continue
        pos = np.interp(grid, ts, ps)
        speed = np.abs(np.interp(grid + REST_WINDOW_S, ts, ps) - pos) / REST_WINDOW_S
        peak = max(speed.max(), 1.0)
        rest = speed < max(REST_CPS, 0.05 * peak)
        stops += int(rest[0]) + int(np.sum(rest[1:] & ~rest[:-1]))
        inside = (ts >= t0) & (ts <= t1)
        if inside.any():
            worst = max(worst, int(np.max(np.abs(gs[inside] - ps[inside]))))
    final = {}
    for c, i in enumerate((1, 2, 3, 4)):
        rows = series.get(i, [])
        final[i] = rows[-1][2] - (traj.counts[-1][c] + (gripper_offset if c == 3 else 0)) if rows else None
    return {"t0": t0, "t1": t1, "actual_ms": planned * ratio, "stops": stops,
            "max_tracking": worst, "final_error": final}


def plot(path, traj, series, t0, title, t_from=None):
    """The emulator's record in degrees: goal and present per channel, the
    planned curve, and the tracking error (perseus.plot.plot_goal_present)."""
    import numpy as np
    from perseus import plot as pplot
    grid = sorted({r[0] for r in series.get(1, []) if t_from is None or r[0] >= t_from})
    goal = np.full((len(grid), 4), np.nan)
    present = np.full((len(grid), 4), np.nan)
    for c, i in enumerate((1, 2, 3, 4)):
        rows = [r for r in series.get(i, []) if t_from is None or r[0] >= t_from]
        if not rows or not grid:
            continue
        off = 1024 if c == 3 else 0     # the gripper's Homing Offset: bus counts to file counts
        ts = [r[0] for r in rows]
        goal[:, c] = np.interp(grid, ts, [r[1] - off for r in rows])
        present[:, c] = np.interp(grid, ts, [r[2] - off for r in rows])
    tq = np.linspace(0, traj.t_ms[-1], 600)
    return pplot.plot_goal_present(path, title, np.asarray(grid) - t0, goal, present,
                                   (tq / 1000.0, traj.curve(tq)))


def fss_pose_file(device_log, path, scenario="rail", coast_s=18.0, max_samples=2000):
    """The FSS pose over time (t from the trajectory phase's start, x, y, yaw of the
    base) that the dynamics model predicts from the logged joints, as export_run's
    JSON; its path, or None (and why) if the prediction failed."""
    try:
        import json
        from perseus.dynamics.runlog import read_runlog
        from perseus.dynamics.simulate import Drive, simulate
        res = simulate(Drive.from_runlog(read_runlog(device_log)), scenario, coast_s)
        step = max(1, len(res.t) // max_samples)
        series = {"t": [round(float(x), 6) for x in res.t[::step]]}
        for k, key in enumerate(("x", "y", "yaw")):
            series[key] = [round(float(v), 7) for v in res.v1[::step, k]]
        with open(path, "w") as f:
            json.dump({"scenario": scenario, "fss_pose": series}, f)
        return path
    except Exception as exc:   # the prediction must not fail `make sim`
        log("note: no FSS motion in the MCAP: the prediction failed (%s: %s)" % (type(exc).__name__, exc))
        return None


def claim_out(out):
    """Makes out the tool's own folder, or raises ValueError for a folder it did not make."""
    if os.path.isdir(out) and os.listdir(out) and not os.path.exists(os.path.join(out, MARKER)):
        raise ValueError("--out %s holds files this tool did not make (%s): give an empty or new folder"
                         % (out, ", ".join(sorted(os.listdir(out))[:3])))
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, MARKER), "w") as f:
        f.write("made by perseus sim (host_tools/sim_run.py); it replaces only its own files here\n")
    # the simulated arm's card and records are ours: a fresh arm every time
    if os.path.isdir(os.path.join(out, "rig")):
        shutil.rmtree(os.path.join(out, "rig"))


def serve(out, binary, tcp_port):
    # Ctrl-C, kill and a closed terminal all stop the arm and its two processes (stopsignals)
    stop_on_signals()
    arm = SimArm(os.path.join(out, "rig"), binary=binary, tcp_port=tcp_port, record=False)
    try:
        arm.start()
    except SimError as e:
        log("FAILED: %s" % e)
        return 1
    except KeyboardInterrupt:
        arm.stop()
        log("stopped while the simulated arm started")
        return 0
    try:
        print("simulated arm ready: --host %s --key-file %s" % (arm.address, arm.key_file))
        print("  export PERSEUS_HOST=%s PERSEUS_KEY_FILE=%s" % (arm.address, arm.key_file))
        print("  then: perseus status, perseus push FILE --run, perseus watch ...  (Ctrl-C stops the arm)",
              flush=True)
        while arm.fw.poll() is None and arm.emu.poll() is None:
            time.sleep(0.5)
        log("FAILED: the simulated arm stopped (firmware %s, emulator %s)" % (arm.fw.poll(), arm.emu.poll()))
        return 1
    except KeyboardInterrupt:
        log("stopping the simulated arm")
        return 0
    finally:
        arm.stop()


def main(argv=None):
    p = argparse.ArgumentParser(prog="sim_run.py", description="run the push maneuver in simulation")
    p.add_argument("--build", default=os.path.join(ROOT, "build", "native"))
    p.add_argument("--out", default=os.path.join(ROOT, "sim_out"))
    p.add_argument("--preset", choices=("push", "swing"), default="push")
    p.add_argument("--mode", choices=("smooth", "step"), default="smooth")
    p.add_argument("--serve", action="store_true", help="keep a simulated arm running to practise on")
    p.add_argument("--tcp-port", type=int, default=0, help="--serve: the arm's TCP port (default: a free one)")
    a = p.parse_args(argv)

    binary = os.path.join(a.build, "perseus-native")
    if not os.path.exists(binary):
        log("error: %s is not built: run `make native` (or give --build DIR)" % binary)
        return 2
    out = os.path.abspath(a.out)
    try:
        claim_out(out)
    except OSError as e:
        log("error: --out %s: %s" % (out, e.strerror or e))
        return 2
    except ValueError as e:
        log("error: %s" % e)
        return 2
    if a.serve:
        return serve(out, binary, a.tcp_port)
    if threading.current_thread() is threading.main_thread():
        stop_on_signals()   # a killed `make sim` stops its firmware and emulator too
    traj_path = os.path.join(out, "%s.ptj" % a.preset)

    log("generating the %s maneuver" % a.preset)
    if run_tool([os.path.join(HERE, "gen_traj.py"), "--preset", a.preset, "-o", traj_path], 120) != 0:
        log("FAILED: gen_traj.py refused the maneuver")
        return 1
    traj = trj.read(traj_path)

    r = SimArm(os.path.join(out, "rig"), binary=binary)
    ok = False
    try:
        log("starting the emulated chain (4 x XH430-W210-R at 1 Mbps) and perseus-native")
        try:
            r.start()
        except SimError as e:
            log("FAILED: %s" % e)
            return 1
        log("firmware up: TCP port %d" % r.port)
        log("uploading and running over TCP (authenticated)")
        pushed = []
        rc = run_tool([os.path.join(HERE, "push_traj.py"), traj_path, "--host", r.address,
                       "--key-file", r.key_file, "--name", a.preset.upper(), "--run", "--mode", a.mode,
                       "--log-out", os.path.join(out, "device_log.csv"), "--quiet"], 180, pushed)
        ok = rc == 0
        if not ok:
            log("FAILED: push_traj.py exit code %d" % rc)
    finally:
        fw_rc = r.stop()
    if fw_rc not in (0, None):
        log("FAILED: perseus-native exited with %s" % fw_rc)
        ok = False
    if not ok:
        return 1
    # the run for Foxglove: sim_out/run.mcap (host_tools/export_run.py), with the
    # FSS motion predicted from the joints the device logged
    pose = fss_pose_file(os.path.join(out, "device_log.csv"), os.path.join(out, "fss_pose.json"))
    if run_tool([os.path.join(HERE, "export_run.py"), os.path.join(out, "device_log.csv"),
                 "--result", "finished", "-o", os.path.join(out, "run.mcap")]
                + (["--fss-pose", pose] if pose else []), 120) != 0:
        log("FAILED: export_run.py could not export the device log")
        return 1

    rec = r.record_path
    series = read_record(rec)
    writes = goal_writes(rec[:-4] + ".instructions.csv")
    s = analyse(traj, series, writes)
    if s is None:
        log("FAILED: the emulator's record does not show the trajectory from its first to its last waypoint")
        return 1
    planned = traj.t_ms[-1]
    png = os.path.join(out, "%s_motion.png" % a.preset)
    first_write = writes[0][0] if writes else None
    plot(png, traj, series, s["t0"], "%s (%s): commanded vs actual, emulated XH430 chain" % (a.preset, a.mode),
         t_from=first_write)
    finals = " ".join("%d:%+d" % (i, e) for i, e in sorted(s["final_error"].items()))
    dev = open(os.path.join(out, "device_log.csv")).read().count("\n")
    from perseus.dynamics.simhook import fss_summary  # the FSS prediction from the device log
    fss, fss_gif, _ = fss_summary(os.path.join(out, "device_log.csv"), out)
    print()
    # waypoints passed: the device's own report, not the trajectory's length
    passed = device_waypoints(pushed)
    print("summary: %s %s: planned %.3f s, actual %.3f s (%+.1f %%), waypoints passed %s (device), "
          "stops between waypoints %d, largest tracking error %d counts, final error %s%s" % (
              a.preset, a.mode, planned / 1000.0, s["actual_ms"] / 1000.0,
              100.0 * (s["actual_ms"] - planned) / planned, passed or "? (no report)",
              s["stops"], s["max_tracking"], finals, fss))
    print("files: %s (plot), %s (emulator record), %s (device log, %d lines)%s" % (
        png, rec, os.path.join(out, "device_log.csv"), dev, ", %s (FSS animation)" % fss_gif if fss_gif else ""))
    within = abs(s["actual_ms"] - planned) <= 0.05 * planned and all(abs(e) <= 10 for e in s["final_error"].values())
    if passed != "%d/%d" % (traj.n, traj.n):
        log("FAILED: the device reports waypoints %s of a %d-waypoint trajectory" % (passed, traj.n))
        return 1
    if a.mode == "smooth" and (s["stops"] or not within):
        log("FAILED: the smooth run stopped between waypoints or missed its timing/final pose")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
