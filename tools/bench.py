#!/usr/bin/env python3
"""`make bench`: the PERSEUS performance benchmarks, one table.

  bench.py [--build build/native] [--out bench_out] [--repeat 3]
           [--only rate,smooth,stop,upload,m3cpu,m3] [--bauds 57600,1000000,...]
           [--no-fuzz] [--fuzz-seconds 10] [--campaign-runs 20] [--soak N]
           [--doc docs/performance.md] [--strict]

Every figure is measured on the real firmware (perseus-native) against the
emulated XH430 chain with bus timing on (tests_hil_sim/rig.py), or on the
Cortex-M3 build, and printed beside its limit or baseline as a ratio. The
references are independent of the firmware under test:

  rate    control-cycle rate at each baud (control_hz asked at 1000, the
          firmware lowers it to Chain::max_rate_hz) against the bus limit
          from the Protocol 2.0 packet layouts and the servo count
          (bus_limit_hz; the bytes the emulator saw are shown beside)
  smooth  the push maneuver: stops; duration from the emulator's record
          against the plan; largest / RMS error of the present position
          against the trajectory file's own curve; RMS jerk (step mode beside)
  stop    `stop` sent -> the hold written (the last goal write), in control
          cycles; a stop after which no goal is written at all fails
  upload  a 1000-waypoint file: bytes on the wire against the payload, and
          the upload timed over the USB console on a pseudo-terminal paced at
          115 200 baud against the bytes' own time on that line
  m3cpu   App::control_cycle counted in Thumb-2 instructions: the Due
          build's flags, the unicorn ARM emulator (tools/m3_count.py):
          worst control cycle in M3 cycles, longest loop() call with the
          largest upload, stacks
  m3      flash and RAM of the Cortex-M3 image (scripts/m3_image.sh)
  vdueupload  the Due image in the virtual Due: the 1 024-waypoint upload over the
          virtual WiFi, simulated time from its last byte to the verdict against
          0.5 s (tools/virtual_due/upload_check.py; skipped without the SAM sources)
  vduebudget  the Due image in the virtual Due: the control interrupt's longest entry
          to exit per cycle kind (what the cycle before and this one put on the bus)
          over every workload of tools/virtual_due/budget.py, at the cost model's high
          bound (the verdict, against 8 400 cycles) and its low bound; and the steady
          cycle's first start bit against the period's assumption (skipped without
          the SAM sources)
  simrate the exchange rate at 1 M and 3 M, Sync Read and Fast Sync Read, on
          the simulated-clock rig (tests_hil_sim/simclock_rig.py: the firmware's
          clock moved by the wire model, not the host) against 0.9 x the bus
          limit, or the 1 kHz asked where the bus carries more
  busread bytes per cycle and the bus limit of the periodic exchange with
          Sync Read and with Fast Sync Read, at 57 600, 1 M, 2 M and 3 M
  fuzz    scripts/fuzz.sh SECONDS, if present (--no-fuzz skips it): SECONDS per
          target (default 10; six targets, so about a minute with the build)
  campaign  tests_hil_sim/campaign.py --runs N (--campaign-runs; 200 = the full campaign)
  soak    tests_hil_sim/campaign.py --soak N (--soak; 500 = the full soak)
  stopcrowd  the stop property (tests_hil_sim/test_loop_stop_property.py) for
          --stop-rounds rounds (default 10; make test runs 2): 16 hostile
          clients, the operator's session, upload, run and UDP stop each round

Verdicts: ok, MISS (a performance target missed), FAIL (the measurement did
not run, read zero where zero cannot be a measurement, or a correctness
check broke: an undetected fault, a campaign problem, an inconclusive run, a
soak run that did not finish, a fuzz crash; a part that raised is a FAIL of
its own). Exit status: 1 on any FAIL (and with --strict on any MISS), 2 bad
flags, else 0; the closing line counts the ok, MISS and FAIL verdicts. The table's heading names the
commit, the machine and the load; it is also written to OUT/table.md, and
with --doc into docs/performance.md. docs/performance.md explains each figure,
where each target comes from, and what limits it.
"""
import argparse
import csv
import importlib.util
import json
import math
import os
import platform
import random
import re
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# tests_hil_sim/ (the rigs) on PYTHONPATH: `make bench` sets it
from perseus import trajectory as trj  # noqa: E402
import sim_run  # noqa: E402  (analyse, read_record, goal_writes, crossing)
import simclock_rig  # noqa: E402  (the simulated-clock rig: part simrate)

ALL_PARTS = ("rate", "simrate", "smooth", "stop", "stopcrowd", "upload", "m3cpu", "m3", "busread", "dynamics",
             "vdueupload", "vduebudget")
DEFAULT_BAUDS = (57600, 1000000, 2000000, 4500000)
# bus_baud values PERSEUS.CFG accepts; others (4 M, 4.5 M) go by perseus-native --baud
CFG_BAUDS = (9600, 57600, 115200, 1000000, 2000000, 3000000)
SERIAL_BAUD = 115200
JOINTS = (1, 2, 3)


def log(msg):
    print("bench: " + msg, flush=True)


class BenchError(Exception):
    """A measurement could not be made (not: a target was missed)."""


# --- the table -----------------------------------------------------------------

class Row(object):
    """One figure: value beside its limit or baseline, as a ratio.

    kind: 'min' (target: value >= limit), 'max' (value <= limit), 'near'
    (|value - limit| <= tol x limit), 'must' (a correctness check that
    must hold, value <= limit: a miss is a FAIL, not a MISS), 'info' (a
    baseline, no target). A value of None (the measurement did not run) is
    a FAIL; so is 0 or less when positive=True (the default): a measured
    time, rate, count of instructions or bytes is never zero, and a zero
    means the measurement did not happen. Rows whose honest value may be 0
    (stops, crashes, problems) say positive=False."""

    def __init__(self, figure, value, unit, limit=None, kind="info", note="", fmt="%.1f", ratio=None,
                 positive=True, tol=None):
        self.figure, self.value, self.unit, self.limit = figure, value, unit, limit
        self.kind, self.note, self.fmt = kind, note, fmt
        self.positive, self.tol = positive, tol
        if ratio is None and limit not in (None, 0) and value is not None:
            ratio = float(value) / float(limit)
        self.ratio = ratio

    @property
    def verdict(self):
        if self.value is None:
            return "FAIL"
        if self.positive and not self.value > 0:
            return "FAIL"
        if self.kind == "min":
            return "ok" if self.value >= self.limit else "MISS"
        if self.kind == "max":
            return "ok" if self.value <= self.limit else "MISS"
        if self.kind == "near":
            return "ok" if abs(self.value - self.limit) <= self.tol * self.limit else "MISS"
        if self.kind == "must":
            return "ok" if self.value <= self.limit else "FAIL"
        return ""

    def cells(self):
        v = "-" if self.value is None else (self.fmt % self.value) + (" " + self.unit if self.unit else "")
        if self.limit is None:
            lim = ""
        else:
            tag = {"min": ">= ", "max": "<= ", "must": "<= "}.get(self.kind, "vs ")
            if self.kind == "near":
                tag = "%s %.0f %% of " % ("within", 100 * self.tol)
            lim = tag + (self.fmt % self.limit) + (" " + self.unit if self.unit else "")
        r = "" if self.ratio is None else ("%.1f %%" % (100.0 * self.ratio) if self.ratio < 10 else "%.1fx" % self.ratio)
        note = self.note
        if self.value is not None and self.positive and not self.value > 0:
            note = "ZERO: the measurement did not happen; " + note
        return [self.figure, v, lim, r, self.verdict, note]


def machine():
    """CPU model and count, for the table's heading."""
    model = platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "%s, %d cores" % (model, os.cpu_count() or 1)


def commit():
    """The commit measured: short hash, '+dirty' if the work tree differs from it."""
    try:
        h = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short=10", "HEAD"], capture_output=True,
                           text=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (h or "unknown") + ("+dirty" if dirty else "")


LOADS = []   # load averages (1 min) sampled at the start of every part


def load_text():
    if not LOADS:
        LOADS.append(os.getloadavg()[0])
    return "%.1f-%.1f" % (min(LOADS), max(LOADS))


def heading():
    return "PERSEUS benchmark at commit %s (%s, load average %s during the run)" % (
        commit(), machine(), load_text())


def print_table(rows, failures):
    head = ["figure", "measured", "limit / baseline", "ratio", "", "note"]
    body = [r.cells() for r in rows]
    widths = [max(len(str(x[i])) for x in [head] + body) for i in range(5)]
    line = lambda cells: "  ".join(str(c).ljust(widths[i]) if i < 5 else str(c) for i, c in enumerate(cells))
    print()
    print(heading())
    print(line(head).rstrip())
    print("  ".join("-" * w for w in widths) + "  ----")
    for cells in body:
        print(line(cells).rstrip())
    for name, why in failures:
        print("%s: FAILED: %s" % (name, why))
    print()


TABLE_BEGIN = "<!-- bench table: written by tools/bench.py --doc; do not edit by hand -->"
TABLE_END = "<!-- end of bench table -->"


def markdown_table(rows, failures, argv):
    """The whole table as Markdown, its heading naming the commit, the machine and the load."""
    out = ["**%s**, `bench.py %s`, %s." % (heading(), " ".join(argv), time.strftime("%Y-%m-%d %H:%M UTC",
                                                                                    time.gmtime())),
           "", "| figure | measured | limit / baseline | ratio | | note |", "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        out.append("| " + " | ".join(str(c).replace("|", "/") for c in r.cells()) + " |")
    for name, why in failures:
        out.append("| %s | - | | | FAIL | %s |" % (name, why.replace("|", "/")))
    return "\n".join(out) + "\n"


def json_rows(rows, failures):
    """The table as data: {"rows": [{figure, measured, target, ratio, verdict, ...}]}.
    verdict is "ok", "MISS" or null (no target); a row that FAILed (not measured, or
    a correctness check broke) says "MISS" where it has a target, null where it has
    none, and "failed": true either way, so the three-valued verdict is kept."""
    out = []
    for r in rows:
        v = r.verdict
        failed = v == "FAIL"
        if failed:
            v = "MISS" if r.limit is not None else None
        out.append({"figure": r.figure, "measured": r.value, "unit": r.unit, "target": r.limit,
                    "target_kind": r.kind if r.limit is not None else None, "ratio": r.ratio,
                    "verdict": v or None, "failed": failed, "note": r.note})
    for name, why in failures:
        out.append({"figure": name, "measured": None, "unit": "", "target": None, "target_kind": None,
                    "ratio": None, "verdict": None, "failed": True, "note": why})
    return {"heading": heading(), "rows": out}


def write_doc(path, table):
    """Replaces the table between the markers in path (docs/performance.md)."""
    with open(path) as f:
        text = f.read()
    if TABLE_BEGIN not in text or TABLE_END not in text:
        raise BenchError("%s has no bench table markers" % path)
    a = text.index(TABLE_BEGIN) + len(TABLE_BEGIN)
    b = text.index(TABLE_END)
    with open(path, "w") as f:
        f.write(text[:a] + "\n" + table + text[b:])


# --- trajectories ----------------------------------------------------------------

def swing_trajectory(duration_ms, period_ms=2000, step_ms=250, name="BENCH"):
    """A long slow PTRJ trajectory that starts where the rig's arm rests
    (joints at 2048, gripper open at 1) and moves every channel all the
    time: the joints swing on 1 - cos (at rest at both ends, links within
    +-31 degrees of north), the gripper closes and opens slowly."""
    duration_ms = int(math.ceil(duration_ms / float(period_ms))) * period_ms
    w = 2 * math.pi / period_ms
    ts = list(range(0, duration_ms + 1, step_ms))
    counts = []
    for t in ts:
        x = 1 - math.cos(w * t)
        counts.append([int(round(2048 + 350 * x)), int(round(2048 - 175 * x)), int(round(2048 - 100 * x)),
                       int(round(1 + 125 * (1 - math.cos(w * t / 2))))])
    return trj.Trajectory(t_ms=ts, counts=counts, name=name)


def dense_trajectory(n=1000, step_ms=20, name="UP1000"):
    """n waypoints step_ms apart, the same gentle swing (the upload test)."""
    t = swing_trajectory(n * step_ms, period_ms=4000, step_ms=step_ms, name=name)
    return trj.Trajectory(t_ms=t.t_ms[:n], counts=t.counts[:n], name=name)


def ptrj_bytes(traj):
    """The file with its torque check's line (perseus.dynamics.torque, as perseus gen writes it):
    the firmware runs a smooth trajectory only with one (torque_check = require)."""
    from perseus.dynamics import torque
    report = torque.torque_check(traj)
    return trj.write_ptrj(traj, comments=["benchmark trajectory, tools/bench.py",
                                          torque.torque_comment(report, traj)]).encode()


# --- the rig ---------------------------------------------------------------------

def make_rig(workdir, binary, baud=1000000, control_hz=100, config=None):
    """A Rig at this baud: the card's bus_baud when it is allowed there, else
    perseus-native --baud."""
    import rig
    cfg = {"return_delay_us": 0}
    cfg.update(config or {})
    fw_baud = None
    if baud not in CFG_BAUDS:
        cfg["bus_baud"] = None    # not written; --baud sets it
        fw_baud = baud
    if os.path.isdir(workdir):
        shutil.rmtree(workdir)
    os.makedirs(workdir)
    return rig.Rig(workdir, baud=baud, control_hz=control_hz, binary=binary, config=cfg, firmware_baud=fw_baud)


def start_rig(r, attempts=3, **kw):
    """r.start(), again on a bring-up the loaded host spoiled (a reply missed
    before the chain was up says nothing about the figure); a BenchError at last."""
    for attempt in range(attempts):
        try:
            return r.start(**kw)
        except (AssertionError, RuntimeError) as e:
            why = str(e).strip().splitlines()[-1]
            r.stop()
            if attempt + 1 == attempts:
                raise BenchError("the rig did not come up in %d attempts: %s" % (attempts, why))
            log("rig start failed (%s); again" % why)


def status_fields(link):
    """`status` as one dict of its key=value words."""
    rep = link.command("status")
    out = {}
    for line in rep.data:
        for m in re.finditer(r"(\w+)=(\S+)", line):
            out.setdefault(m.group(1), m.group(2))
    return out


def wait_event(link, pattern, timeout):
    rx = re.compile(pattern)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ev = link.read_event(timeout=max(0.05, deadline - time.monotonic()))
        if ev is not None and ev.kind == "*" and rx.search(ev.text):
            return ev.text
    raise BenchError("no event matching %r within %.0f s" % (pattern, timeout))


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


# --- rate --------------------------------------------------------------------------

def rate_once(binary, work, baud, window_s=3.0):
    r = make_rig(os.path.join(work, "rate_%d" % baud), binary, baud=baud, control_hz=1000)
    traj = swing_trajectory(int((window_s + 3.0) * 1000))
    try:
        start_rig(r)
        # the read the servos offer: Fast Sync Read from firmware 45 (e-manual)
        fw_min = min(r.chain.actuator(i).read("firmware_version") for i in r.ids)
        link = r.link()
        link.upload("BENCH", ptrj_bytes(traj), timeout=30)
        link.command("run BENCH smooth", timeout=10)
        wait_event(link, r"^run started", 15)
        time.sleep(0.5)    # past the start; the goals move every cycle from here
        s0, t0 = status_fields(link), time.monotonic()
        time.sleep(window_s)
        s1, t1 = status_fields(link), time.monotonic()
        link.command("stop")
        link.close()
    finally:
        r.stop()
    rate_hz = int(s1["rate_hz"])
    d_cyc = int(s1["cycles"]) - int(s0["cycles"])
    d_exch = int(s1["exchanges"]) - int(s0["exchanges"])
    d_busy = int(s1["busy_cycles"]) - int(s0["busy_cycles"])
    # the emulator's record: sync reads in the window, bytes of each cycle
    base = r.record_path[:-4]
    ins = read_csv(base + ".instructions.csv")
    reps = read_csv(base + ".replies.csv")
    reads = [float(x["t_wire"]) for x in ins if x["instruction"] in ("sync_read", "fast_sync_read") and t0 <= float(x["t_wire"]) <= t1]
    if len(reads) < 3:
        raise BenchError("at %d baud the record shows %d sync reads in the window" % (baud, len(reads)))
    # bytes between consecutive sync reads: instruction and reply raw bytes
    lo, hi = reads[0], reads[-1]
    b_out = sum(len(x["raw"]) // 2 for x in ins if lo <= float(x["t_wire"]) < hi)
    b_in = sum(len(x["raw"]) // 2 for x in reps if lo <= float(x["t_wire"]) < hi and x["fate"] == "sent")
    writes = sum(1 for x in ins if x["instruction"] == "sync_write" and lo <= float(x["t_wire"]) < hi)
    # how late the emulator put its replies on the pty against its wire model (host scheduling)
    late = [float(x["t_sent"]) - float(x["t_wire"]) for x in reps if lo <= float(x["t_wire"]) < hi]
    n = len(reads) - 1
    gaps = sorted(b - a for a, b in zip(reads, reads[1:]))
    median_hz = 1.0 / statistics.median(gaps)
    rdt_us = 0.0    # return_delay_us = 0 on the card (the firmware writes it to every actuator)
    per_cycle_bits = 10.0 * (b_out + b_in) / n
    replies_per_cycle = sum(1 for x in reps if lo <= float(x["t_wire"]) < hi) / float(n)
    # the target's bus limit from the packet layouts and the servo count, for the
    # read the chain's servos offer (Fast Sync Read from firmware 45): not from
    # the bytes the firmware sent; those give the wire figure beside it
    read = "fast" if fw_min >= 45 else "sync"
    limit_hz = bus_limit_hz(baud, read, servos=len(r.ids), rdt_us=rdt_us)
    wire_hz = 1.0 / (per_cycle_bits / baud + replies_per_cycle * rdt_us * 1e-6)
    return {"read": read, "wire_limit_hz": wire_hz,"baud": baud, "rate_hz": rate_hz, "achieved_hz": n / (hi - lo), "median_hz": median_hz,
            "fw_exchange_hz": d_exch / (t1 - t0), "cycles_hz": d_cyc / (t1 - t0), "busy": d_busy,
            "bytes_out": b_out / float(n), "bytes_in": b_in / float(n), "writes_per_cycle": writes / float(n),
            "late_us": 1e6 * statistics.median(late) if late else 0.0,
            "limit_hz": limit_hz}


def bench_rate(binary, work, bauds, repeat):
    rows = []
    for baud in bauds:
        runs = []
        for k in range(repeat):
            res = rate_once(binary, work, baud)
            log("rate %d baud run %d: %.1f Hz exchanges (asked %d Hz), bus limit %.0f Hz, %.1f+%.1f bytes/cycle, "
                "%d busy cycles" % (baud, k + 1, res["achieved_hz"], res["rate_hz"], res["limit_hz"],
                                    res["bytes_out"], res["bytes_in"], res["busy"]))
            runs.append(res)
        med = lambda key: statistics.median(x[key] for x in runs)
        ach, lim, typ = med("achieved_hz"), med("limit_hz"), med("median_hz")
        fw = runs[0]["rate_hz"]
        label = "%g M" % (baud / 1e6) if baud >= 1000000 else "%d" % baud
        note = "firmware rate %d Hz (%.0f %% of the limit); median cycle %.0f Hz; bus limit from the %s " \
               "packet layouts; %.0f+%.0f B/cycle on the wire (%.0f Hz at those bytes), " \
               "%.2f goal writes/cycle, %d busy cycles, emulator replies %.0f us late (median)" % (
                   fw, 100.0 * fw / lim, typ, "Fast Sync Read" if runs[0]["read"] == "fast" else "Sync Read",
                   med("bytes_out"), med("bytes_in"), med("wire_limit_hz"), med("writes_per_cycle"),
                   int(med("busy")), med("late_us"))
        rows.append(Row("exchange rate @ %s baud (Python rig, host timing)" % label, ach, "Hz", lim, "min" if baud == 1000000 else "info",
                        note, "%.0f"))
        if baud == 1000000:
            rows[-1].limit = 0.9 * lim      # the target: 90 % of the bus limit
            rows[-1].ratio = ach / lim
            rows[-1].note = "limit 90 %% of bus limit %.0f Hz; ratio vs the bus limit; " % lim + note
    return rows


# --- smoothness ----------------------------------------------------------------

def jerk_rms(series, t0, t1, smooth_s=0.05):
    """RMS over the joints of the third derivative of present position
    (counts/s^3), resampled at 100 Hz and smoothed with a 50 ms moving
    average before each derivative (the record's 200 Hz counts are steps)."""
    import numpy as np
    dt = 0.01
    grid = np.arange(t0, t1, dt)
    k = max(1, int(round(smooth_s / dt)))
    kern = np.ones(k) / k
    acc = []
    for i in JOINTS:
        rows = series.get(i, [])
        if len(rows) < 10 or len(grid) < 4 * k + 4:
            continue
        ts = np.array([r[0] for r in rows])
        ps = np.array([r[2] for r in rows], dtype=float)
        x = np.interp(grid, ts, ps)
        for _ in range(3):
            x = np.convolve(x, kern, mode="same")
            x = np.gradient(x, dt)
        cut = 2 * k    # the convolution's edges
        acc.append(x[cut:-cut])
    if not acc:
        return None
    allj = np.concatenate(acc)
    return float(np.sqrt(np.mean(allj ** 2)))


def tracking_rms(series, t0, t1):
    import numpy as np
    errs = []
    for i in JOINTS:
        for t, g, p, _v in series.get(i, []):
            if t0 <= t <= t1:
                errs.append(g - p)
    return float(np.sqrt(np.mean(np.square(errs)))) if errs else None


def target_tracking(traj, series, t0, t1):
    """Largest and RMS |present - target| over the joints in [t0, t1], the
    target being the trajectory file's own PCHIP curve at its planned time
    (t - t0 from the run's start in the record). Independent of the goals the
    firmware wrote: a firmware whose goals lag or lead the plan is seen."""
    import numpy as np
    errs = []
    for c, i in enumerate(JOINTS):
        rows = [r for r in series.get(i, []) if t0 <= r[0] <= t1]
        if not rows:
            continue
        ts = np.array([r[0] for r in rows])
        present = np.array([r[2] for r in rows], dtype=float)
        planned_ms = np.clip((ts - t0) * 1000.0, 0.0, traj.t_ms[-1])
        target = traj.curve(planned_ms)[:, c]
        errs.append(present - target)
    if not errs:
        return None, None
    e = np.concatenate(errs)
    return float(np.max(np.abs(e))), float(np.sqrt(np.mean(e ** 2)))


HOST_TIMING = ("control cycle too late", "stale feedback")   # the firmware's own word that the host ran it late


def push_once(binary, work, mode, traj_path, attempts=3):
    traj = trj.read(traj_path)
    for attempt in range(attempts):
        r = make_rig(os.path.join(work, "push_%s" % mode), binary, baud=1000000, control_hz=100)
        try:
            try:
                r.start()
            except (AssertionError, RuntimeError) as e:
                # bring-up on a loaded host can miss a reply: the rig, not the figure
                if attempt + 1 == attempts:
                    raise BenchError("push %s: the rig did not come up: %s" % (mode, str(e).splitlines()[0]))
                log("push %s: rig start failed (%s); again" % (mode, str(e).splitlines()[-1]))
                continue
            link = r.link()
            link.upload("PUSH", open(traj_path, "rb").read(), timeout=30)
            link.command("run PUSH %s" % mode, timeout=10)
            end = wait_event(link, r"^run (finished|stopped|failed) ", 120)
            link.close()
        finally:
            r.stop()
        if end.startswith("run finished") or not any(c in end for c in HOST_TIMING):
            break
        log("push %s: the loaded host ran the firmware late (%s); again" % (mode, end))
    if not end.startswith("run finished"):
        raise BenchError("push %s: %s" % (mode, end))
    dev_actual = int(re.search(r"actual_ms=(\d+)", end).group(1))
    series = sim_run.read_record(r.record_path)
    writes = sim_run.goal_writes(r.record_path[:-4] + ".instructions.csv")
    s = sim_run.analyse(traj, series, writes)
    if s is None:
        raise BenchError("push %s: the record does not show the trajectory" % mode)
    # the whole motion, first goal change to the arm at rest (step mode has no timing of its own)
    t_max, t_rms = target_tracking(traj, series, s["t0"], s["t1"])
    return {"planned_ms": traj.t_ms[-1], "device_ms": dev_actual, "record_ms": s["actual_ms"], "stops": s["stops"],
            "max_err": s["max_tracking"], "rms_err": tracking_rms(series, s["t0"], s["t1"]),
            "target_max": t_max, "target_rms": t_rms,
            "jerk": jerk_rms(series, s["t0"], s["t1"]), "t0": s["t0"], "t1": s["t1"]}


def bench_smooth(binary, work, repeat):
    path = os.path.join(work, "push.ptj")
    p = subprocess.run([sys.executable, os.path.join(ROOT, "host_tools", "gen_traj.py"), "--preset", "push", "-o", path],
                       capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise BenchError("gen_traj.py --preset push: %s" % (p.stdout + p.stderr).strip())
    res, failed = {}, []
    for mode in ("smooth", "step"):
        runs = []
        for k in range(repeat):
            try:
                x = push_once(binary, work, mode, path)
            except BenchError as e:
                # a run that did not finish is a failure of its own (its row
                # below), not a reason to drop the runs that did
                failed.append("%s run %d: %s" % (mode, k + 1, e))
                log("push %s run %d FAILED: %s" % (mode, k + 1, e))
                continue
            log("push %s run %d: device %d ms, record %.0f ms, stops %d, tracking vs goal max %d rms %.1f, "
                "vs the plan max %.0f rms %.1f, jerk %.3g" % (
                    mode, k + 1, x["device_ms"], x["record_ms"], x["stops"], x["max_err"], x["rms_err"],
                    x["target_max"], x["target_rms"], x["jerk"]))
            runs.append(x)
        if not runs:
            raise BenchError("push %s: no run finished: %s" % (mode, "; ".join(failed)))
        res[mode] = {key: statistics.median(r[key] for r in runs) for key in runs[0]}
    sm, st = res["smooth"], res["step"]
    fail_row = Row("push: runs that did not finish", len(failed), "", 0, "must",
                   "; ".join(failed) or "of %d smooth and %d step" % (repeat, repeat), "%d", positive=False)
    planned = sm["planned_ms"]
    # references independent of the firmware: the emulator's record for the
    # duration, the trajectory file's curve for the tracking; step mode (bad
    # by design: it stops at every waypoint) is only shown beside them
    return [
        Row("push smooth: stops between waypoints", sm["stops"], "", 0, "max", "step mode: %d" % st["stops"], "%d",
            positive=False),
        Row("push smooth: duration (emulator's record)", sm["record_ms"], "ms", planned, "near",
            "vs planned; the firmware's own actual_ms says %.0f ms; step mode %.0f ms" % (
                sm["device_ms"], st["record_ms"]), "%.0f", tol=0.05),
        Row("push smooth: largest error vs the plan", sm["target_max"], "counts", 200.0, "max",
            "limit: tracking_limit, where a run faults; present position vs the file's PCHIP curve at its "
            "planned time; vs the goals sent: %.0f; "
            "step mode %.0f" % (sm["max_err"], st["target_max"]), "%.0f"),
        Row("push smooth: RMS error vs the plan", sm["target_rms"], "counts", 20.0, "max",
            "same reference; vs the goals sent: %.1f; step mode %.0f" % (sm["rms_err"], st["target_rms"]), "%.1f"),
        Row("push smooth: RMS jerk (present pos.)", sm["jerk"] / 1e3, "kcount/s^3", st["jerk"] / 1e3, "info",
            "vs step mode (lower is smoother)", "%.0f"),
        fail_row,
    ]


# --- stop latency ---------------------------------------------------------------

def bench_stop(binary, work, repeat):
    r = make_rig(os.path.join(work, "stop"), binary, baud=1000000, control_hz=100)
    traj = swing_trajectory(8000)
    sends, lost = [], []
    rng = random.Random(7)
    try:
        start_rig(r)
        period_s = r.fw.period_us / 1e6
        link = r.link()
        link.upload("BENCH", ptrj_bytes(traj), timeout=30)
        for k in range(repeat):
            link.command("run BENCH smooth", timeout=10)
            wait_event(link, r"^run (started|approached)", 15)
            time.sleep(0.8 + rng.random() * 0.4)    # mid-swing, at a random phase of the cycle
            t_send = time.monotonic()
            link.command("stop", timeout=5)
            t_reply = time.monotonic()
            end = wait_event(link, r"^run (stopped|finished|failed) ", 10)
            time.sleep(0.3)
            if end.startswith("run stopped"):
                sends.append((t_send, t_reply, time.monotonic()))   # up to the next run
            else:
                # the run ended before the stop came (a fault, the loaded host):
                # there was nothing to hold; counted as a failed stop run below
                lost.append("run %d ended before the stop: %s" % (k + 1, end))
                log("stop run %d: %s" % (k + 1, lost[-1]))
        link.close()
    finally:
        r.stop()
    writes = sim_run.goal_writes(r.record_path[:-4] + ".instructions.csv")
    lat_cycles, reply_ms, after_n = [], [], []
    for k, (t_send, t_reply, t_next) in enumerate(sends):
        after = [t for t, g in writes if t_send <= t < t_next]
        if not after:
            # no goal at all after the stop: the arm was never told to hold
            raise BenchError("stop %d of %d: no goal write (no hold) reached the servos after `stop`" % (
                k + 1, len(sends)))
        lat_cycles.append((after[-1] - t_send) / period_s)
        reply_ms.append((t_reply - t_send) * 1000.0)
        after_n.append(len(after))
    if not lat_cycles:
        raise BenchError("no run was stopped mid-run: %s" % "; ".join(lost))
    med = statistics.median(lat_cycles)
    log("stop latencies (cycles): %s; replies (ms): %s" % (
        " ".join("%.2f" % x for x in lat_cycles), " ".join("%.1f" % x for x in reply_ms)))
    return [Row("stop -> hold written (last goal write)", med, "cycles", 2.0, "max",
                "median of %d at %.0f Hz, worst %.2f; writes after stop: %s; `ok stopped` after %.1f ms (median); "
                "target: docs/performance.md" % (
                    len(lat_cycles), 1.0 / period_s, max(lat_cycles), "/".join(str(n) for n in after_n),
                    statistics.median(reply_ms)), "%.2f"),
            Row("stop: runs that ended before the stop", len(lost), "", 0, "must",
                "; ".join(lost) or "of %d" % repeat, "%d", positive=False)]


# --- upload -----------------------------------------------------------------------

class CountingTransport(object):
    """Wraps a Link's transport and counts the bytes each way."""

    def __init__(self, inner):
        self.inner = inner
        self.sent = 0
        self.received = 0

    def send(self, data, timeout):
        self.sent += len(data)
        return self.inner.send(data, timeout)

    def recv(self, timeout):
        data = self.inner.recv(timeout)
        self.received += len(data)
        return data

    def close(self):
        return self.inner.close()


class PacedRelay(object):
    """Two pseudo-terminals joined by a relay that passes bytes each way no
    faster than a serial line at `baud` (10 bits a byte): a Linux pty has no
    speed of its own, so the pacing stands for the wire. The firmware's
    console is one pty's slave; the host opens the other's slave with
    pyserial, as push_traj.py --port does with the Due's USB port."""

    CHUNK = 16          # bytes per step: 1.4 ms at 115 200 baud
    CATCH_UP_S = 0.02   # how far the relay may catch up after the host woke it late

    def __init__(self, baud):
        import pty
        import threading
        import tty
        self.byte_s = 10.0 / baud
        self.fw_master, self.fw_slave = pty.openpty()
        self.host_master, self.host_slave = pty.openpty()
        for fd in (self.fw_slave, self.host_slave):
            tty.setraw(fd)
        self.host_path = os.ttyname(self.host_slave)
        self.stopping = False
        self.threads = [threading.Thread(target=self._pump, args=(a, b), daemon=True)
                        for a, b in ((self.host_master, self.fw_master), (self.fw_master, self.host_master))]
        for t in self.threads:
            t.start()

    def _pump(self, src, dst):
        import select
        t_next = time.monotonic()
        while not self.stopping:
            r, _, _ = select.select([src], [], [], 0.1)
            if not r:
                continue
            now = time.monotonic()
            # The schedule of the line: each byte takes byte_s. After an idle
            # line it starts now; after a late wake-up with bytes waiting it
            # catches up (up to CATCH_UP_S), as the wire would have been busy
            # all along. The long-run rate never exceeds the line's.
            t_next = max(t_next, now - self.CATCH_UP_S)
            if t_next > now:
                time.sleep(t_next - now)
            try:
                data = os.read(src, self.CHUNK)
            except OSError:
                return
            view = memoryview(data)
            while view:
                try:
                    n = os.write(dst, view)
                except OSError:
                    return
                view = view[n:]
            t_next += len(data) * self.byte_s

    def close(self):
        self.stopping = True
        for t in self.threads:
            t.join(1.0)
        for fd in (self.fw_master, self.fw_slave, self.host_master, self.host_slave):
            try:
                os.close(fd)
            except OSError:
                pass


def upload_over_serial(binary, work, data, repeat):
    """The same upload through the USB console over a 115 200-baud paced pty:
    [seconds] per run, timed by the host from `put` to the verdict."""
    import threading
    import rig
    from perseus.link import Link
    relay = PacedRelay(SERIAL_BAUD)

    class PtyFirmware(rig.Firmware):
        """perseus-native with its console (stdin/stdout) on the relay's pty."""

        def start(self, timeout=15.0):
            self.proc = subprocess.Popen(self.cmd, stdin=relay.fw_slave, stdout=relay.fw_slave,
                                         stderr=subprocess.PIPE, universal_newlines=True, bufsize=1)
            threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr_lines), daemon=True).start()
            deadline = time.monotonic() + timeout
            while True:
                for line in list(self.stderr_lines):
                    m = self.BANNER.search(line)
                    if m:
                        self.port, self.period_us = int(m.group(2)), int(m.group(3))
                        return self
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    raise BenchError("perseus-native on a pty console did not start: %s" % self.stderr_lines[-3:])
                time.sleep(0.05)

    r = make_rig(os.path.join(work, "upload_serial"), binary, baud=1000000, control_hz=100)
    runs = []
    plain = rig.Firmware
    rig.Firmware = PtyFirmware
    try:
        start_rig(r, wait_online=False)
        link = Link.serial(relay.host_path, SERIAL_BAUD, timeout=30)
        try:
            link.command("status", timeout=30)
            for k in range(repeat):
                t0 = time.monotonic()
                reply = link.upload("UPSER", data, timeout=120)
                runs.append(time.monotonic() - t0)
                if "waypoints=1000" not in reply.text:
                    raise BenchError("serial upload: unexpected reply %r" % reply.line)
                log("upload run %d over the 115 200-baud pty: %.3f s" % (k + 1, runs[-1]))
        finally:
            link.close()
    finally:
        rig.Firmware = plain
        r.stop()
        relay.close()
    return runs


def bench_upload(binary, work, repeat):
    traj = dense_trajectory(1000)
    data = ptrj_bytes(traj)
    r = make_rig(os.path.join(work, "upload"), binary, baud=1000000, control_hz=100)
    runs = []
    try:
        start_rig(r)
        link = r.link()
        counter = CountingTransport(link._t)
        link._t = counter
        for k in range(repeat):
            s0, r0 = counter.sent, counter.received
            t0 = time.monotonic()
            reply = link.upload("UP1000", data, timeout=60)
            dt = time.monotonic() - t0
            if "waypoints=1000" not in reply.text:
                raise BenchError("upload: unexpected reply %r" % reply.line)
            runs.append((counter.sent - s0, counter.received - r0, dt))
            log("upload run %d: %d bytes payload, %d out + %d in on the wire, %.3f s over TCP" % (
                k + 1, len(data), runs[-1][0], runs[-1][1], dt))
        link.close()
    finally:
        r.stop()
    out_b, in_b = runs[0][0], runs[0][1]
    real = statistics.median(x[2] for x in runs)
    wire_s = 10.0 * max(out_b, in_b) / SERIAL_BAUD     # full duplex: the longer direction
    serial = upload_over_serial(binary, work, data, repeat)
    serial_s = statistics.median(serial)
    return [
        Row("upload 1000 waypoints: wire bytes", out_b + in_b, "B", len(data), "info",
            "payload %d B (PTRJ text); protocol efficiency %.1f %%" % (len(data), 100.0 * len(data) / (out_b + in_b)),
            "%.0f"),
        Row("upload over a 115 200-baud pty (console)", serial_s, "s", 1.1 * wire_s, "max",
            "measured, median of %d, host's put to the verdict through a relay paced at 115 200 baud; limit: "
            "the bytes' own time on that line (%.2f s) + 10 %%; over TCP on localhost %.3f s" % (
                len(serial), wire_s, real), "%.2f"),
    ]


def bench_vdue_upload(work):
    """Issue 23 §5 on the Due image: the largest upload's verdict after its last byte."""
    import due_build
    try:
        due_build.locate()
    except due_build.SourcesMissing:
        log("vdueupload skipped: the Arduino SAM core / WiFi / SD sources are absent (no Due image)")
        return []
    out = os.path.join(ROOT, "build", "due")
    if due_build.main(["--out", out]) != 0:
        raise BenchError("make due failed")
    from virtual_due import upload_check
    os.makedirs(os.path.join(work, "vdue_upload"), exist_ok=True)
    r = upload_check.measure(os.path.join(out, "perseus-due.elf"), os.path.join(work, "vdue_upload"), 1024)
    if not r["verdict"].startswith("ok stored"):
        raise BenchError("vdueupload: the upload was refused: %s" % r["verdict"])
    c = upload_check.measure_console(os.path.join(out, "perseus-due.elf"), os.path.join(work, "vdue_upload"), 1024)
    if not c["verdict"].startswith("ok stored"):
        raise BenchError("vdueupload: the upload over the console was refused: %s" % c["verdict"])
    line_s = 10.0 * (c["bytes"] + 24) / SERIAL_BAUD   # put line + data at 10 bits a byte
    return [Row("Due image: upload 1024 waypoints, last byte to verdict", r["after_last_byte_s"], "s", 0.5, "max",
                "virtual Due, simulated time, %d B over the virtual WiFi, authenticated (checked as it arrives); "
                "put to verdict %.2f s simulated" % (r["bytes"], r["upload_s"]), "%.3f"),
            Row("Due image: the same over the 115 200-baud console, last byte to verdict", c["after_last_byte_s"],
                "s", 0.5, "max", "the console cannot be held back, the check lags it; put to verdict %.2f s "
                "simulated, the bytes' own time on the line %.2f s" % (c["upload_s"], line_s), "%.3f")]


def config_define(name):
    """A number #defined in firmware/lib/common/perseus_config.h (the figure a row judges against)."""
    with open(os.path.join(ROOT, "firmware", "lib", "common", "perseus_config.h")) as f:
        m = re.search(r"^#define %s (\d+)\b" % re.escape(name), f.read(), re.M)
    if not m:
        raise ValueError("perseus_config.h defines no %s" % name)
    return int(m.group(1))


def bench_vdue_budget(work):
    """Issue 23 §3-§4 on the Due image: the control interrupt per cycle kind over every workload
    (tools/virtual_due/budget.py), high bound judged, low bound beside it; the first start bit."""
    import due_build
    try:
        due_build.locate()
    except due_build.SourcesMissing:
        log("vduebudget skipped: the Arduino SAM core / WiFi / SD sources are absent (no Due image)")
        return []
    out = os.path.join(ROOT, "build", "due")
    if due_build.main(["--out", out]) != 0:
        raise BenchError("make due failed")
    from virtual_due import budget
    elf = os.path.join(out, "perseus-due.elf")
    worst = {"high": {}, "low": {}}
    first, first_clean = {}, {}   # the latter without the faults workload
    for bound in ("high", "low"):
        for name in budget.SCENARIOS:
            r = budget.run_scenario(elf, name, bound, work=os.path.join(work, "vdue_budget"))
            why = budget.check(name, r)
            if why:
                raise BenchError("vduebudget %s (%s bound): %s" % (name, bound, why))
            for kind, n, longest, at in r["kinds"]:
                if longest > worst[bound].get(kind, (0, ""))[0]:
                    worst[bound][kind] = (longest, name)
            if bound == "low":
                for kind, fb in r["first_bytes"].items():
                    first[kind] = max(first.get(kind, 0), fb)
                    if not budget.SCENARIOS[name].get("faults"):
                        first_clean[kind] = max(first_clean.get(kind, 0), fb)
            log("vduebudget %s, %s bound: worst %d cycles" % (name, bound, max(v[2] for v in r["kinds"])))
    rows = []
    for kind, (cyc, name) in sorted(worst["high"].items(), key=lambda kv: -kv[1][0]):
        lo = worst["low"].get(kind, (0, "-"))
        rows.append(Row("Due image: control interrupt, %s" % kind, cyc, "cycles", budget.BUDGET_CYCLES, "max",
                        "virtual Due, high bound, worst in %s; low bound %d (%s); workloads: %s" % (
                            name, lo[0], lo[1], ",".join(budget.SCENARIOS)), "%d"))
    for kind, name in (("sync write + fast sync read -> sync write + fast sync read", "PERSEUS_CYCLE_PRE_US"),
                       ("sync write + sync read -> sync write + sync read", "PERSEUS_CYCLE_PRE_SYNC_US")):
        if kind in first:
            assumed = config_define(name)
            pre = "%s %d" % (name, assumed)
            rows.append(Row("Due image: first start bit after the entry, %s" % kind.split(" -> ")[1],
                            first[kind] / 84.0, "us", assumed, "max",
                            "virtual Due, low bound, steady cycle, worst over the workloads (%.1f us without the "
                            "faults one: a corrupt reply's byte-wise decode comes first); the period assumes %s"
                            % (first_clean.get(kind, 0) / 84.0, pre), "%.1f"))
    return rows


# --- CPU cost (ARM emulator) --------------------------------------------------------

def bench_m3cpu():
    """Thumb-2 instructions under an ARM emulator (host_tools/perseus/m3emu.py)."""
    from perseus import m3emu
    try:
        return m3emu.bench_rows(Row, log=log)
    except m3emu.M3Error as e:
        raise BenchError(str(e)[-800:])


# --- footprint -----------------------------------------------------------------------

def bench_m3(work):
    script = os.path.join(ROOT, "scripts", "m3_image.sh")
    out = os.path.join(ROOT, "build", "m3-bench")
    p = subprocess.run([script, out], capture_output=True, text=True, timeout=900)
    m = re.search(r"flash (\d+) bytes .*static RAM (\d+) bytes", p.stdout)
    if p.returncode != 0 or not m:
        raise BenchError("scripts/m3_image.sh: %s" % (p.stdout + p.stderr).strip()[-600:])
    flash, ram = int(m.group(1)), int(m.group(2))
    return [Row("M3 image: flash", flash / 1024.0, "KB", 512.0, "max", "SAM3X8E flash; without the Arduino core",
                "%.1f"),
            Row("M3 image: static RAM", ram / 1024.0, "KB", 96.0, "max", "SAM3X8E SRAM; stack and Arduino core not in it",
                "%.1f")]


# The bus limit of the periodic exchange, from the Protocol 2.0 packet layouts
# (e-manual; /work/shared/spec/dynamixel-xh430.md "Packets") and the servo count
# alone, never from the bytes the firmware put on the wire:
#   instruction  FF FF FD 00 | ID | LEN(2) | INST | params | CRC(2)   10 + params
#   status       FF FF FD 00 | ID | LEN(2) | 0x55 | ERR | params | CRC(2)   11 + params
#   Sync Write   params ADDR(2) LEN(2), then per servo ID + data
#   Sync Read    params ADDR(2) LEN(2) ID x n; n status packets of the block
#   Fast Sync Read  the same request; one status packet whose header (8 bytes:
#                FF FF FD 00 FE LEN(2) 0x55) is followed per servo by ERR ID data CRC(2)
# Byte stuffing is left out (FF FF FD inside a packet: rare, and never in a goal of 0..4095).
GOAL_BYTES = 4          # Goal Position (116, 4 bytes)
FEEDBACK_BYTES = 10     # Present Current (126, 2), Velocity (128, 4), Position (132, 4): one block
BUS_SERVOS = 4          # R0, R1, R2 and the gripper


def exchange_bytes(read, servos=BUS_SERVOS, goal=GOAL_BYTES, feedback=FEEDBACK_BYTES):
    """(out, in) bytes of one periodic exchange: the Sync Write of the goals and
    the read request out; the replies in. read: 'sync' or 'fast'."""
    if read not in ("sync", "fast"):
        raise ValueError("read must be 'sync' or 'fast', got %r" % (read,))
    out = (10 + 4 + servos * (1 + goal)) + (10 + 4 + servos)
    inb = servos * (11 + feedback) if read == "sync" else 8 + servos * (4 + feedback)
    return out, inb


def bus_limit_hz(baud, read, servos=BUS_SERVOS, rdt_us=0.0, goal=GOAL_BYTES, feedback=FEEDBACK_BYTES):
    """Exchanges per second the bus carries at most: 10 bit times a byte, each
    reply (or Fast Sync Read section) after the Return Delay Time rdt_us."""
    out, inb = exchange_bytes(read, servos, goal, feedback)
    return 1.0 / ((out + inb) * 10.0 / baud + servos * rdt_us * 1e-6)


def bench_bus_read(bauds=(57600, 1000000, 2000000, 3000000), rdt_us=0, servos=BUS_SERVOS, goal=GOAL_BYTES,
                   feedback=FEEDBACK_BYTES):
    """The periodic exchange's bytes and bus limit with Sync Read and with Fast
    Sync Read, from the packet layouts (exchange_bytes; the same sums as
    Chain::exchange_*, checked against the fake bus in
    tests_native/test_chain/test_chain_budget). RDT rdt_us each."""
    rows = []
    for read, name in (("sync", "sync read"), ("fast", "fast sync read")):
        out, inb = exchange_bytes(read, servos, goal, feedback)
        rows.append(Row("exchange bytes/cycle, %s" % name, out + inb, "B", None, "info",
                        "%d out + %d in, %d servos x %d B of feedback" % (out, inb, servos, feedback), "%d"))
    for baud in bauds:
        label = "%g M" % (baud / 1e6) if baud >= 1000000 else str(baud)
        limits = [bus_limit_hz(baud, read, servos, rdt_us, goal, feedback) for read in ("sync", "fast")]
        rows.append(Row("bus limit @ %s baud, sync read" % label, limits[0], "Hz", None, "info",
                        "wire time only, RDT %d us" % rdt_us, "%.0f"))
        rows.append(Row("bus limit @ %s baud, fast sync read" % label, limits[1], "Hz", limits[0], "info",
                        "vs sync read", "%.0f"))
    return rows


# --- fuzzing and the fault campaign (other engineers' parts) ---------------------------

def run_fuzz(seconds):
    """scripts/fuzz.sh SECONDS if it exists: its summary lines and whether it passed."""
    script = os.path.join(ROOT, "scripts", "fuzz.sh")
    if not os.path.exists(script):
        return None, ["fuzz: scripts/fuzz.sh not present; skipped"], None
    log("fuzzing: scripts/fuzz.sh %d (each target %d s)" % (seconds, seconds))
    p = subprocess.run([script, str(seconds)], capture_output=True, text=True)
    lines = [l for l in p.stdout.splitlines() if l.strip()]
    # the summary table starts at its header line
    start = next((i for i, l in enumerate(lines) if l.startswith("target ")), None)
    summary = lines[start:] if start is not None else lines[-12:]
    if p.returncode != 0:
        summary += ["fuzz.sh exit %d: %s" % (p.returncode, p.stderr.strip()[-400:])]
    execs = sum(int(m.group(1)) for m in re.finditer(r"^fuzz_\w+: (\d+) executions", p.stdout, re.M))
    crashes = sum(int(m.group(1)) for m in re.finditer(r"^fuzz_\w+: \d+ executions, (\d+) crashes", p.stdout, re.M))
    targets = len(re.findall(r"^fuzz_\w+: \d+ executions", p.stdout, re.M))
    row = Row("fuzz: crashes", crashes if targets else None, "", 0, "must",
              "%d targets x %d s, %d executions (scripts/fuzz.sh %d)" % (targets, seconds, execs, seconds), "%d",
              positive=False)
    return p.returncode == 0, summary, row


def run_campaign(build, work, runs):
    """The fault campaign's hook: tests_hil_sim/campaign.py, if present.
    Its bench_rows(build_dir, workdir) is used when it has one (rows as dicts
    with figure, value, unit, limit, kind, note, or plain summary lines);
    otherwise run_campaign(runs, seed=1) and its detected / survived counts."""
    path = os.path.join(ROOT, "tests_hil_sim", "campaign.py")
    if not os.path.exists(path) or runs <= 0:
        return [], []
    spec = importlib.util.spec_from_file_location("campaign", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows, lines = [], []
    hook = getattr(mod, "bench_rows", None)
    if hook is not None:
        for item in hook(build, os.path.join(work, "campaign")) or []:
            if isinstance(item, dict):
                rows.append(Row(item["figure"], item.get("value"), item.get("unit", ""), item.get("limit"),
                                item.get("kind", "info"), item.get("note", ""), item.get("fmt", "%.1f")))
            else:
                lines.append(str(item))
        return rows, lines
    if not hasattr(mod, "run_campaign"):
        return [], ["campaign: tests_hil_sim/campaign.py has neither bench_rows() nor run_campaign(); skipped"]
    log("fault campaign: %d runs, seed 1 (tests_hil_sim/campaign.py)" % runs)
    quiet = []
    res = mod.run_campaign(runs, 1, binary=os.path.join(build, "perseus-native"), log=lambda *a: quiet.append(a))
    tried = sum(r[1] for r in res.rows)
    det, need = sum(r[2] for r in res.rows), sum(r[4] for r in res.rows)
    inconclusive = sum(r[5] for r in res.rows)
    # correctness, not performance: every one must hold ('must': a miss is a FAIL)
    rows.append(Row("fault campaign: faults not detected", need - det, "", 0, "must",
                    "%d of %d detected; %d runs, seed 1 (campaign.py --runs %d --seed 1)" % (det, need, tried, runs),
                    "%d", positive=False))
    rows.append(Row("fault campaign: problems", len(res.problems), "", 0, "must",
                    "every broken invariant (safe stop, limits, store, liveness: %d runs) and detection "
                    "problem (a fault named wrongly, a false alarm)" % (tried - sum(r[3] for r in res.rows)),
                    "%d", positive=False))
    rows.append(Row("fault campaign: runs left inconclusive", inconclusive, "", 0, "must",
                    "host timing even after the retries: the run says nothing, so it is not a pass",
                    "%d", positive=False))
    lines += ["campaign: " + l for l in res.table().splitlines()]
    lines += ["campaign: PROBLEM run %d seed=%d %s: %s" % (o.index, o.seed, o.kind, p) for o, p in res.problems]
    return rows, lines


def bench_stop_crowd(rounds):
    """The stop property for `rounds` rounds (a seed per run of the bench): every
    round's UDP stop acknowledged within 1 s with 16 hostile clients at work."""
    env = dict(os.environ, PERSEUS_STOP_ROUNDS=str(rounds),
               PERSEUS_STOP_SEED=str(int(time.time()) % 100000))
    t = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        os.path.join(ROOT, "tests_hil_sim", "test_loop_stop_property.py")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=60 + 60 * rounds)
    took = time.monotonic() - t
    tail = (p.stdout.strip().splitlines() or ["(no output)"])[-1]
    return [Row("stop with 16 hostile clients: failed rounds", 0 if p.returncode == 0 else rounds, "", 0, "must",
                "%d rounds, seed %s, %.0f s: %s" % (rounds, env["PERSEUS_STOP_SEED"], took, tail), "%d",
                positive=False)]


def run_soak(build, work, runs):
    """The soak (campaign.run_soak): every run must finish, nothing may grow."""
    path = os.path.join(ROOT, "tests_hil_sim", "campaign.py")
    spec = importlib.util.spec_from_file_location("campaign", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    log("soak: %d runs (tests_hil_sim/campaign.py --soak %d)" % (runs, runs))
    keep = os.path.join(work, "soak_failures")
    res = mod.run_soak(runs, binary=os.path.join(build, "perseus-native"), log=lambda *a: None, keep_dir=keep)
    sm = res.summary()
    failed = sm["failed"]
    rows = [Row("soak: runs that did not finish", failed, "", 0, "must",
                "%d of %d finished; %d host-timing retries; %.0f s; records of the failures in %s" % (
                    sm["finished"], sm["runs"], sm["host_timing_retries"], sm["seconds"], keep), "%d",
                positive=False),
            Row("soak: other problems (growth, store, limits)", len(res.problems) - failed, "", 0, "must",
                "VmRSS %s -> %s kB, VmHWM %s -> %s kB, open files %s -> %s" % (
                    sm["rss_kb_first"], sm["rss_kb_last"], sm["hwm_kb_first"], sm["hwm_kb_last"],
                    sm["fds_first"], sm["fds_last"]), "%d", positive=False)]
    lines = ["soak: PROBLEM %s" % p for p in res.problems]
    return rows, lines


# --- FSS dynamics: how long a prediction takes (issue 11) ------------------------------

def bench_dynamics(failures):
    """Wall time of the 20 s push prediction (2 s actuation, 18 s coast) per scenario:
    under 2 s for toro and free, under 10 s for the contact scenarios."""
    rows = []
    try:
        from perseus.dynamics.scenarios import SCENARIOS, predict
        import mujoco  # noqa: F401  (the one-off import is not part of a prediction)
        import tempfile
        path = os.path.join(tempfile.mkdtemp(prefix="bench_dyn"), "push.ptj")
        subprocess.run([sys.executable, os.path.join(ROOT, "host_tools", "gen_traj.py"), "--preset", "push", "-o", path],
                       check=True, capture_output=True)
        traj = trj.read(path)
        for name in SCENARIOS:
            t, cpu = time.perf_counter(), time.process_time()
            res = predict(name, traj=traj, coast_s=18.0)
            wall, cpu = time.perf_counter() - t, time.process_time() - cpu
            limit = 2.0 if name in ("toro", "free") else 10.0
            rows.append(Row("FSS prediction %s (20 s push)" % name, wall, "s", limit, "max", fmt="%.2f",
                            note="wall time; CPU %.2f s; V1 dY %+.3f m" % (cpu, res.total["v1_dy_m"])))
    except Exception as exc:
        failures.append(("dynamics", "%s: %s" % (type(exc).__name__, exc)))
    return rows


# --- main ------------------------------------------------------------------------------

def main(argv=None):
    p = argparse.ArgumentParser(prog="bench.py", description="PERSEUS performance benchmarks (one table)")
    p.add_argument("--build", default=os.path.join(ROOT, "build", "native"))
    p.add_argument("--out", default=os.path.join(ROOT, "bench_out"), help="work files and records (default bench_out)")
    p.add_argument("--repeat", type=int, default=3, help="runs per figure; the median is reported (default 3)")
    p.add_argument("--only", default=",".join(ALL_PARTS), help="comma list of: " + ",".join(ALL_PARTS))
    p.add_argument("--bauds", default=",".join(str(b) for b in DEFAULT_BAUDS), help="bauds of the rate figure")
    p.add_argument("--no-fuzz", action="store_true", help="skip scripts/fuzz.sh")
    p.add_argument("--fuzz-seconds", type=int, default=10,
                   help="seconds per fuzz target (default 10: about a minute for the six targets; "
                        "120 is the long run, about 12 minutes)")
    p.add_argument("--campaign-runs", type=int, default=20, help="fault campaign runs (0 skips it; default 20; "
                                                                    "the full campaign is 200)")
    p.add_argument("--soak", type=int, default=0, metavar="N", help="soak runs (default 0: none; the full soak is 500)")
    p.add_argument("--stop-rounds", type=int, default=10, metavar="N",
                   help="rounds of the stop property in stopcrowd (default 10)")
    p.add_argument("--doc", metavar="MD", help="write the table into this Markdown file between its bench-table "
                                               "markers (docs/performance.md)")
    p.add_argument("--json", metavar="PATH", help="also write the rows as JSON ({\"rows\": [...]}; - for stdout)")
    p.add_argument("--strict", action="store_true", help="a missed target fails too")
    a = p.parse_args(argv)
    parts = [x.strip() for x in a.only.split(",") if x.strip()]
    bad = [x for x in parts if x not in ALL_PARTS]
    if bad or a.repeat < 1:
        p.error("unknown part(s) %s (expected %s), --repeat >= 1" % (",".join(bad), ",".join(ALL_PARTS)))
    if a.fuzz_seconds < 1 and not a.no_fuzz:
        # libFuzzer takes 0 as "no time limit": the bench would never end
        p.error("--fuzz-seconds must be 1 or more (got %d); --no-fuzz skips the fuzzers" % a.fuzz_seconds)
    try:
        bauds = [int(x) for x in a.bauds.split(",") if x.strip()]
    except ValueError:
        p.error("--bauds must be numbers, e.g. 57600,1000000")
    build = os.path.abspath(a.build)
    binary = os.path.join(build, "perseus-native")
    if any(x in parts for x in ("rate", "simrate", "smooth", "stop", "upload")) and not os.path.exists(binary):
        log("%s is not built: run `make native` first" % binary)
        return 1
    work = os.path.abspath(a.out)
    os.makedirs(work, exist_ok=True)
    os.environ["PERSEUS_BUILD"] = build

    started = time.monotonic()
    rows, failures, extra = [], [], []
    jobs = [("rate", lambda: bench_rate(binary, work, bauds, a.repeat)),
            ("simrate", lambda: simclock_rig.bench_simrate(work, Row)),
            ("smooth", lambda: bench_smooth(binary, work, a.repeat)),
            ("stop", lambda: bench_stop(binary, work, max(5, a.repeat))),
            ("stopcrowd", lambda: bench_stop_crowd(a.stop_rounds)),
            ("upload", lambda: bench_upload(binary, work, a.repeat)),
            ("m3cpu", lambda: bench_m3cpu()),
            ("m3", lambda: bench_m3(work)),
            ("busread", bench_bus_read),
            ("vdueupload", lambda: bench_vdue_upload(work)),
            ("vduebudget", lambda: bench_vdue_budget(work))]
    for name, fn in jobs:
        if name not in parts:
            continue
        LOADS.append(os.getloadavg()[0])
        log("measuring %s" % name)
        t = time.monotonic()
        try:
            rows += fn()
        except Exception as exc:   # one broken measurement must not hide the others
            failures.append((name, "%s: %s" % (type(exc).__name__, exc)))
        log("%s took %.0f s" % (name, time.monotonic() - t))
    if a.campaign_runs > 0:
        log("measuring campaign")
        try:
            crow, clines = run_campaign(build, work, a.campaign_runs)
            rows += crow
            extra += clines
        except Exception as exc:
            failures.append(("campaign", "%s: %s" % (type(exc).__name__, exc)))
    if "dynamics" in parts:
        rows += bench_dynamics(failures)

    if a.soak > 0:
        LOADS.append(os.getloadavg()[0])
        log("measuring soak")
        try:
            srow, slines = run_soak(build, work, a.soak)
            rows += srow
            extra += slines
        except Exception as exc:
            failures.append(("soak", "%s: %s" % (type(exc).__name__, exc)))
    fuzz_ok = None
    if not a.no_fuzz:
        fuzz_ok, flines, frow = run_fuzz(a.fuzz_seconds)
        extra += flines
        if frow is not None:
            rows.append(frow)
        if fuzz_ok is False:
            failures.append(("fuzz", "scripts/fuzz.sh reported crashes or failed to build"))

    LOADS.append(os.getloadavg()[0])
    print_table(rows, failures)
    for line in extra:
        print(line)
    table = markdown_table(rows, failures, sys.argv[1:] if argv is None else argv)
    with open(os.path.join(work, "table.md"), "w") as f:
        f.write(table)
    if a.json:
        data = json.dumps(json_rows(rows, failures), indent=1, default=float)
        if a.json == "-":
            print(data)
        else:
            with open(a.json, "w") as f:
                f.write(data + "\n")
            log("rows written as JSON into %s" % a.json)
    if a.doc:
        write_doc(a.doc, table)
        log("table written into %s" % a.doc)
    print("bench: %.0f s in all; records and work files in %s" % (time.monotonic() - started, work))
    failed = [r for r in rows if r.verdict == "FAIL"]
    for r in failed:
        log("FAILED: %s: %s" % (r.figure, "-" if r.value is None else r.fmt % r.value))
    rc = exit_status(rows, failures, a.strict)
    print(closing_line(rows, failures, a.strict, rc))
    return rc


def verdict_counts(rows, failures):
    """(ok, MISS, FAIL): rows by verdict, a part that raised counted as one FAIL."""
    v = [r.verdict for r in rows]
    return v.count("ok"), v.count("MISS"), v.count("FAIL") + len(failures)


def exit_status(rows, failures, strict):
    """1 on any FAIL (a row, or a part that raised), and with strict on any MISS; else 0."""
    _, missed, failed = verdict_counts(rows, failures)
    return 1 if failed or (strict and missed) else 0


def closing_line(rows, failures, strict, rc):
    ok, missed, failed = verdict_counts(rows, failures)
    return "bench: %d ok, %d MISS, %d FAIL%s; exit %d" % (
        ok, missed, failed, "" if strict or not missed else " (a MISS fails only with --strict)", rc)


if __name__ == "__main__":
    from perseus.stopsignals import stop_on_signals
    stop_on_signals()   # Ctrl-C, kill or a closed terminal: the rigs' finally blocks stop their processes
    try:
        sys.exit(main())
    except KeyboardInterrupt as e:
        log("stopped by %s: no table written; the processes it started are stopped" % (e or "SIGINT"))
        sys.exit(130)
