#!/usr/bin/env python3
"""Fault campaign and soak of the full loop: the real firmware (perseus-native)
on the emulated XH430 chain (tests_hil_sim/rig.py), judged on the firmware's
events and on the emulator's record.

    .venv/bin/python tests_hil_sim/campaign.py --runs 200 --seed 1     # the campaign
    .venv/bin/python tests_hil_sim/campaign.py --soak 500              # the soak
    .venv/bin/python tests_hil_sim/campaign.py --replay 1234567 --kind drop_trip

Campaign: every run draws its own seed from the master seed (printed on the
run's line) and from it a fault kind and its parameters, so a run can be
replayed alone with --replay SEED (the rig's state differs, the fault does
not). The kinds are in KINDS. After every run these are checked (a broken one
is a "problem" and the run is not counted as survived):
  - detection: the run ends as the fault says it must (failed with the faulty
    actuator's ID and the right cause, or finished when the fault stays below
    the threshold), or the upload / auth error names the right reason;
  - safe stop: after a failed or stopped run no goal reaches the emulator
    except the single hold (the last goal before the end event), and the
    hold is where the horns were;
  - limits: every Goal Position the emulator heard (sync write or write) lies
    within the joint limits (1024..3072) and the gripper's (file 1..1025 plus
    the 1024 offset on the bus);
  - store: `list` (names, sizes, CRC-32) and `show NAME` of every stored
    trajectory equal what was uploaded, and the card's slot files hold the
    bytes;
  - liveness: every run ends within a bound, `status` answers after it, the
    firmware process is alive.
The rig is reused. A latched hardware error (which only a Reboot clears) is
cleared with the link's `reboot` command; the rig is restarted (same card)
only if that fails, and whenever the chain does not recover with `torque off`.

Soak: N short trajectories (0.3-1 s) back to back, a fresh upload every
SOAK_UPLOAD_EVERY runs, VmRSS / VmHWM / open files of the firmware process
sampled from /proc; no failure and no growth allowed.

Importable: run_campaign(runs, seed, ...) -> CampaignResult (.rows, .problems),
run_soak(n, ...) -> SoakResult (.summary(), .problems).
"""

import argparse
import hashlib
import os
import random
import re
import shutil
import struct
import sys
import tempfile
import time
import zlib

import rig
from perseus import check as pcheck
from perseus import trajectory as trj
from perseus.link import Link, LinkError, auth_response
from loop_util import END_RE, HOST_TIMING_CAUSES, fields, fixture_torque_lines, host_timing_end

# --- facts of the configuration the rig runs (perseus_config.h defaults) -------
GOAL_POSITION = 116
IDS = (1, 2, 3, 4)
CHANNEL_NAMES = ("R0", "R1", "R2", "GRIP")
GRIPPER_OFFSET = 1024
JOINT_MIN, JOINT_MAX = 1024, 3072
GRIP_MIN, GRIP_MAX = 1 + GRIPPER_OFFSET, 1025 + GRIPPER_OFFSET      # on the bus
MAX_MISSED = 3            # max_missed_replies: a 4th consecutive miss is a fault
HOME = (2048, 2048, 2048, 1)
HOLD_TOLERANCE = 60        # counts between the hold goal and the horn when it is written
HOLD_GRACE_S = 0.1         # the hold's write may reach the emulator after the end event reaches us

# Fault kinds and how often each is drawn (relative weights).
KINDS = (
    ("clean", 3),             # control: a run with no fault
    ("drop_short", 2),        # 1..3 replies of one ID lost: below the threshold, must finish
    ("drop_trip", 3),         # 4..40 lost: "no reply" on that ID
    ("corrupt_short", 2),     # 1..3 bad CRCs: must finish
    ("corrupt_trip", 3),      # 4..40 bad CRCs: "corrupt reply" on that ID
    ("latency_small", 1),     # 0.2..1.5 ms extra before every reply: must finish
    ("latency_large", 2),     # 25..80 ms: replies miss their time-out: a link fault
    ("hwerror", 3),           # overload / overheating / input voltage: "alert" on that ID
    ("remove", 3),            # unplugged mid-run (or just before), plugged back after
    ("block", 3),             # stalled horn: stall / tracking / settle / step time-out on that ID
    ("stop", 1),              # the operator's stop mid-run: stopped, hold
    ("upload_cut", 2),        # connection closed mid-transfer
    ("upload_badcrc", 2),     # put line's CRC wrong / data bytes flipped
    ("upload_invalid", 2),    # right CRC, content the store's check must refuse (or accept, as the host says)
    ("auth_wrongkey", 2),     # HMAC with a wrong key; changing commands refused
    ("auth_replay", 2),       # an old response replayed, with and without a fresh challenge
)
KIND_NAMES = tuple(k for k, _ in KINDS)
MOTION_KINDS = ("clean", "drop_short", "drop_trip", "corrupt_short", "corrupt_trip", "latency_small",
                "latency_large", "hwerror", "remove", "block", "stop")
HW_KINDS = ("overload", "overheating", "input_voltage")


def log_print(*a):
    print(*a, flush=True)


# --- trajectories --------------------------------------------------------------

def make_motion_traj(rng, name, duration_ms, n_way=None):
    """Home -> a far pose on every channel (>= 250 counts away) -> home, PCHIP-timed;
    regenerated until the host checker passes it."""
    for _ in range(50):
        n = n_way or rng.randint(5, 8)
        far = [2048 + rng.choice((-1, 1)) * rng.randint(250, 380) for _ in range(3)]
        far.append(rng.randint(300, 600))
        t_far = rng.uniform(0.40, 0.55)
        times = sorted({0, duration_ms} | {int(round(duration_ms * (k / (n - 1.0)))) for k in range(1, n - 1)})
        rows = []
        for t in times:
            u = t / float(duration_ms)
            # up to far at t_far, back home at the end (a smooth bump)
            s = u / t_far if u <= t_far else (1.0 - u) / (1.0 - t_far)
            w = 0.5 - 0.5 * __import__("math").cos(__import__("math").pi * s)
            rows.append([int(round(h + (f - h) * w)) for h, f in zip(HOME, far)])
        rows[0] = list(HOME)
        rows[-1] = list(HOME)
        t = trj.Trajectory(t_ms=list(times), counts=rows, ids=IDS, name=name)
        if not pcheck.check(t):
            return trj.write_ptrj(t, comments=["tests_hil_sim/campaign.py"] + fixture_torque_lines(t)).encode(), t
    raise RuntimeError("could not generate a trajectory that passes the checker")


def make_short_traj(rng, name, duration_ms):
    """A short excursion from home (soak): 3-4 waypoints, smaller moves."""
    for _ in range(50):
        n = rng.randint(3, 4)
        times = [int(round(duration_ms * k / (n - 1.0))) for k in range(n)]
        rows = [list(HOME)]
        for _k in range(n - 2):
            rows.append([2048 + rng.randint(-120, 120) for _ in range(3)] + [rng.randint(1, 200)])
        rows.append(list(HOME))
        t = trj.Trajectory(t_ms=times, counts=rows, ids=IDS, name=name)
        if not pcheck.check(t):
            return trj.write_ptrj(t, comments=["soak"] + fixture_torque_lines(t)).encode(), t
    raise RuntimeError("could not generate a short trajectory that passes the checker")


def text_lines(data):
    """The lines `show` gives back for a stored file."""
    lines = data.decode("ascii", "replace").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [l.rstrip("\r") for l in lines]


# --- the record ----------------------------------------------------------------

def goal_writes(record):
    """[(t, {id: value}, instruction)] of every intact Goal Position write heard."""
    out = []
    for i in record["instructions"]:
        if i.get("address") != GOAL_POSITION or not i.get("crc_ok"):
            continue
        if i.get("instruction") not in ("write", "sync_write", "bulk_write", "reg_write"):
            continue
        vals = i.get("values") or {}
        if not isinstance(vals, dict):
            vals = {i.get("id"): vals}
        out.append((i["t"], {int(k): int(v) for k, v in vals.items()}, i["instruction"]))
    out.sort(key=lambda w: w[0])
    return out


def limit_problems(writes):
    """Goal writes outside the joint or gripper limits."""
    bad = []
    for t, vals, inst in writes:
        for dxl_id, v in vals.items():
            lo, hi = (GRIP_MIN, GRIP_MAX) if dxl_id == 4 else (JOINT_MIN, JOINT_MAX)
            if not lo <= v <= hi:
                bad.append("goal %d for id %d (%s at t=%.3f) outside %d..%d" % (v, dxl_id, inst, t, lo, hi))
    return bad


def last_read_positions(record, t):
    """{id: Present Position} of each actuator's last intact reply before t
    carrying 4 bytes (the periodic read)."""
    out = {}
    for r in sorted(record["replies"], key=lambda r: r["t"]):
        if r["t"] >= t or r.get("fate") != "sent" or (r.get("error") or 0) & 0x7F:
            continue
        params = bytes.fromhex(r.get("params") or "")
        if len(params) == 4:
            out[r["id"]] = struct.unpack("<i", params)[0]
    return out


def present_at(record, dxl_id, t):
    """The emulator's present position of dxl_id at the sample nearest before t."""
    best = None
    for s in record["samples"]:
        if s[1] == dxl_id and s[0] <= t and (best is None or s[0] > best[0]):
            best = s
    return best[3] if best else None


# --- the rig -------------------------------------------------------------------

def _raise_priority():
    try:
        old = os.getpriority(os.PRIO_PROCESS, 0)
        os.setpriority(os.PRIO_PROCESS, 0, -10)
        return old
    except (OSError, AttributeError):
        return None


def _restore_priority(old):
    if old is not None:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, old)
        except OSError:
            pass


class Bench(object):
    """One rig (emulator + firmware) on one card, restartable; the expected store."""

    def __init__(self, workdir, binary=None, log=log_print):
        self.workdir = workdir
        self.binary = binary or rig.default_binary()
        self.log = log
        self.key = os.urandom(32)
        self.rig = None
        self.link = None
        self.expected = {}         # name (upper case) -> bytes uploaded and acknowledged
        self.restarts = 0
        self.fw_exits = []         # exit codes seen at restarts (SIGTERM'ed)
        self.fw_deaths = []        # firmware found dead: (when, returncode)
        self.torque_known_off = True
        self.busy_refusals = 0     # see connect()
        self.reboots = 0           # latched errors cleared with the link's `reboot`

    # rig life
    def start(self):
        last = None
        for attempt in range(3):
            self.rig = rig.Rig(self.workdir, binary=self.binary, key=self.key)
            old = _raise_priority()
            try:
                self.rig.start(timeout=30.0)
                break
            except (AssertionError, RuntimeError) as e:
                last = e
                self.rig.stop()
                self.rig = None
            finally:
                _restore_priority(old)
        if self.rig is None:
            raise RuntimeError("the rig did not come up in 3 attempts: %s" % last)
        self.link = self.connect(authenticate=True)
        self.torque_known_off = True
        return self

    def restart(self, why):
        self.log("    restart rig (%s)" % why)
        self.restarts += 1
        self.close_link()
        if self.rig.fw.proc.poll() is not None:
            self.fw_deaths.append((why, self.rig.fw.proc.returncode))
        self.fw_exits.append(self.rig.stop())
        self.start()

    def stop(self):
        self.close_link()
        if self.rig:
            self.fw_exits.append(self.rig.stop())
            self.rig = None

    def close_link(self):
        if self.link:
            self.link.close()
            self.link = None

    def relink(self):
        self.close_link()
        self.link = self.connect(authenticate=True)

    def connect(self, authenticate=False, key=None):
        """A new TCP connection. A refusal as busy while a slot is free is
        retried (finding F2: the Linux board refuses the second of two
        connections that arrive in one loop) and counted."""
        for attempt in range(10):
            l = Link.tcp("127.0.0.1", self.rig.fw.port, timeout=10.0)
            try:
                if authenticate:
                    l.authenticate(key or self.key)
                else:
                    l.command("help", timeout=10)   # a first answer: the session is ours
                return l
            except LinkError as e:
                l.close()
                if e.kind != "busy" or "all TCP sessions" not in e.text or attempt == 9:
                    raise
                self.busy_refusals += 1
                time.sleep(0.05)

    @property
    def chain(self):
        return self.rig.chain

    def alive(self):
        return self.rig.fw.proc.poll() is None

    def fw_pid(self):
        return self.rig.fw.proc.pid

    # the record
    def clear_record(self):
        self.chain.call("clear")

    def record(self):
        return self.chain.call("record")

    # the store
    def upload(self, name, data, link=None):
        rep = (link or self.link).upload(name, data, timeout=30, replace=True)
        self.expected[name.upper()] = bytes(data)
        return rep

    def store_problems(self, link=None):
        """`list`, `show` and the card against what was uploaded."""
        link = link or self.link
        out = []
        listing = link.command("list", timeout=20).data
        seen = {}
        for line in listing:
            words = line.split()
            f = fields(line)
            seen[words[0].upper()] = (int(f.get("size", -1)), f.get("crc32", "").lower())
        for name, data in sorted(self.expected.items()):
            want = (len(data), "%08x" % (zlib.crc32(data) & 0xFFFFFFFF))
            if name not in seen:
                out.append("store: %s is missing from list" % name)
                continue
            if seen[name] != want:
                out.append("store: %s listed as size=%d crc32=%s, uploaded size=%d crc32=%s" % (
                    name, seen[name][0], seen[name][1], want[0], want[1]))
            shown = link.command("show " + name, timeout=20).data
            if shown != text_lines(data):
                out.append("store: show %s differs from the upload (%d lines shown, %d uploaded)" % (
                    name, len(shown), len(text_lines(data))))
        for name in seen:
            if name not in self.expected:
                out.append("store: %s listed but never stored by the campaign" % name)
        out += self.card_problems()
        return out

    def card_problems(self):
        """The current slot file of every trajectory on the card holds the uploaded
        bytes (docs/configuration.md: TRAJ/NAME.T0|T1 = header, content, commit record)."""
        out = []
        for name, data in sorted(self.expected.items()):
            slots = []
            for ext in ("T0", "T1"):
                path = os.path.join(self.rig.card, "TRAJ", "%s.%s" % (name, ext))
                if not os.path.exists(path):
                    continue
                with open(path, "rb") as fh:
                    raw = fh.read()
                slot = parse_slot(raw)
                if slot:
                    slots.append(slot)
            if not slots:
                out.append("card: no committed slot file for %s" % name)
                continue
            seq, content = max(slots)
            if content != data:
                out.append("card: current slot of %s (version %d, %d bytes) differs from the upload (%d bytes)" % (
                    name, seq, len(content), len(data)))
        return out

    def status(self, timeout=15.0):
        """`status` on a fresh connection (the run's link may be the one under test)."""
        l = self.connect()
        try:
            return l.command("status", timeout=timeout).data
        finally:
            l.close()


# --- one run -------------------------------------------------------------------

class Outcome(object):
    def __init__(self, index, seed, kind, params):
        self.index = index
        self.seed = seed
        self.kind = kind
        self.params = params
        self.must_detect = False
        self.detected = None      # True / False (None: nothing to detect)
        self.problems = []        # broken invariants: not stopped safely, something lost, hang, death
        self.missed = []          # detection problems: not detected, or the wrong ID / cause named
        self.notes = []
        self.end = None
        self.inconclusive = False  # the host ran the firmware late; nothing said
        self.seconds = 0.0
        self.detect_ms = None      # injection to the end event
        self.hold_exact = None     # the hold equals the last positions read

    @property
    def survived(self):
        return not self.problems

    def line(self):
        det = "-" if self.detected is None else ("detected" if self.detected else "MISSED")
        s = "run %3d seed=%-10d %-15s %-52s %-8s %-7s %.1fs" % (
            self.index, self.seed, self.kind, self.params_text(), det,
            "ok" if self.survived else "PROBLEM", self.seconds)
        if self.detect_ms is not None:
            s += " detect=%dms" % self.detect_ms
        if self.inconclusive:
            s += " (host timing)"
        return s

    def params_text(self):
        return " ".join("%s=%s" % kv for kv in sorted(self.params.items()))


class Campaign(object):
    """The motion trajectories, the bench and the runs."""

    def __init__(self, bench, rng, traj_ms=(1600, 2200), n_motion=4, log=log_print):
        self.b = bench
        self.log = log
        self.motion = {}
        for k in range(n_motion):
            name = "T%d" % k
            data, t = make_motion_traj(rng, name, rng.randint(*traj_ms))
            self.motion[name] = (data, t)

    def setup(self):
        for name, (data, _t) in sorted(self.motion.items()):
            rep = self.b.upload(name, data)
            if not rep.text.startswith("stored " + name):
                raise RuntimeError("upload of %s: %s" % (name, rep.line))

    # -- helpers
    def _drain(self):
        self.b.link.events()

    def _wait_event(self, link, pattern, timeout):
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = []
        while time.monotonic() < deadline:
            ev = link.read_event(timeout=deadline - time.monotonic())
            if ev is None:
                break
            if ev.kind != "*":
                continue
            seen.append(ev.text)
            if rx.search(ev.text):
                return ev.text, seen
        return None, seen

    def _start_run(self, name, mode):
        t_cmd = time.monotonic()
        try:
            rep = self.b.link.command("run %s %s" % (name, mode), timeout=15)
            return t_cmd, rep, None
        except LinkError as e:
            return t_cmd, None, e

    def _follow(self, o, bound):
        """Events up to the end line; (end_text, t_end_rx, events)."""
        end, seen = self._wait_event(self.b.link, END_RE.pattern, bound)
        t_rx = time.monotonic()
        if end is None:
            o.problems.append("hang: no run end event within %.0f s (events %s)" % (bound, seen[-5:]))
        return end, t_rx, seen

    def _recover(self, o, restart=False, why="latched hardware error"):
        """Clear faults in the emulator; torque off (re-arms the bus watchdog at
        the next torque on); restart the rig if that fails or if asked."""
        for i in IDS:
            try:
                self.b.chain.set_latency(i, 0)
                self.b.chain.restore(i)
                self.b.chain.unblock(i)
            except Exception as e:  # noqa: BLE001
                o.notes.append("emulator reset: %s" % e)
        if restart:
            # a latched hardware error: the device's own `reboot` (every actuator
            # rebooted, the chain brought up again, torque off); a rig restart
            # only if that does not work
            try:
                rep = self.b.link.command("reboot", timeout=30)
                if rep.text.startswith("reboot: done"):
                    self.b.reboots += 1
                    self.b.torque_known_off = True
                    return
                o.notes.append("reboot answered %r" % rep.line)
            except LinkError as e:
                o.notes.append("reboot: %s" % e)
            self.b.restart("%s: %s (reboot did not clear it)" % (o.kind, why))
            return
        try:
            self.b.link.command("torque off", timeout=20)
            self.b.torque_known_off = True
        except LinkError as e:
            o.notes.append("torque off: %s" % e)
            self.b.restart("%s: torque off failed (%s)" % (o.kind, e))

    def _safe_stop(self, o, rec, t_cmd, t_end_rx):
        """After a failed/stopped run: the hold is the last goal write, nothing after."""
        # The end event and the hold's write race each other from the same
        # cycle (loop -> TCP, bus -> emulator): the hold may be heard a few ms
        # after the event arrives. Anything later than HOLD_GRACE is not a hold.
        writes = [w for w in goal_writes(rec) if w[0] >= t_cmd]
        after = [w for w in writes if w[0] > t_end_rx + HOLD_GRACE_S]
        if after:
            o.problems.append("safe stop: %d goal writes after the end event (first %s at +%.3f s)" % (
                len(after), after[0][1], after[0][0] - t_end_rx))
        before = [w for w in writes if w[0] <= t_end_rx + HOLD_GRACE_S]
        if not before:
            return
        t_hold, hold, _ = before[-1]
        # the hold is the last position read from each actuator (executor's hold())
        if o.kind not in ("latency_large",):
            last = last_read_positions(rec, t_hold)
            off = {i: (g, last.get(i)) for i, g in hold.items() if last.get(i) is not None and last[i] != g}
            if off:
                o.hold_exact = False
                o.notes.append("hold %s is not the last position read %s (the hold not sent?)" % (
                    hold, {i: v[1] for i, v in off.items()}))
            else:
                o.hold_exact = True
        for dxl_id, g in sorted(hold.items()):
            p = present_at(rec, dxl_id, t_hold)
            if p is None:
                continue
            if abs(p - g) > HOLD_TOLERANCE:
                o.notes.append("hold of id %d is %d, horn at %d" % (dxl_id, g, p))
                # the faulty actuator's last good position may be old; with
                # late replies every actuator's may be (the bus is backed up)
                if o.kind != "latency_large" and dxl_id != o.params.get("id"):
                    o.problems.append("safe stop: hold goal %d of id %d is %d counts from the horn (%d)" % (
                        g, dxl_id, abs(p - g), p))
        o.hold = hold

    # -- the kinds
    def run(self, index, seed, kind=None):
        rng = random.Random(seed)
        kind = kind or weighted_kind(rng)
        o = Outcome(index, seed, kind, {})
        t0 = time.monotonic()
        try:
            self.b.clear_record()
            self._drain()
            if kind in MOTION_KINDS:
                self._motion_run(o, rng)
            elif kind.startswith("upload_"):
                self._upload_run(o, rng)
            else:
                self._auth_run(o, rng)
        except (LinkError, OSError, RuntimeError, AssertionError) as e:
            o.problems.append("exception: %s: %s" % (type(e).__name__, e))
        self._after(o)
        o.seconds = time.monotonic() - t0
        return o

    def _after(self, o):
        """Liveness, limits and the store after every run."""
        b = self.b
        if not b.alive():
            o.problems.append("firmware died (exit %s)" % b.rig.fw.proc.returncode)
            b.restart("firmware died")
            return
        try:
            st = b.status()
            if not any(l.startswith("board=") for l in st):
                o.problems.append("status: unexpected answer %s" % st[:2])
        except LinkError as e:
            o.problems.append("status did not answer: %s" % e)
        try:
            rec = b.record()
            o.problems += limit_problems(goal_writes(rec))
        except Exception as e:  # noqa: BLE001
            o.problems.append("record: %s" % e)
        try:
            if b.link is None:
                b.relink()
            o.problems += b.store_problems()
        except LinkError as e:
            o.problems.append("store check: %s" % e)
            try:
                b.relink()
            except LinkError:
                b.restart("link lost")

    def _motion_run(self, o, rng):
        b = self.b
        name = rng.choice(sorted(self.motion))
        data, traj = self.motion[name]
        mode = "step" if rng.random() < 0.2 and o.kind in ("clean", "block", "remove", "hwerror", "stop") else "smooth"
        dxl_id = rng.choice(IDS)
        kind = o.kind
        p = o.params
        p.update(traj=name, mode=mode)
        dur = traj.duration_ms / 1000.0
        before = False
        if kind != "clean" and kind != "stop":
            p["id"] = dxl_id
        # when (after the approach) the fault goes in
        at = rng.uniform(0.05, 0.5) * dur
        if kind == "drop_short":
            p["k"] = rng.randint(1, MAX_MISSED)
        elif kind == "drop_trip":
            p["k"] = rng.randint(MAX_MISSED + 1, 40)
        elif kind == "corrupt_short":
            p["k"] = rng.randint(1, MAX_MISSED)
        elif kind == "corrupt_trip":
            p["k"] = rng.randint(MAX_MISSED + 1, 40)
        elif kind == "latency_small":
            p["ms"] = round(rng.uniform(0.2, 1.5), 2)
        elif kind == "latency_large":
            p["ms"] = rng.randint(25, 80)
        elif kind == "hwerror":
            p["hw"] = rng.choice(HW_KINDS)
        elif kind == "remove":
            before = rng.random() < 0.25
            p["when"] = "before" if before else "mid"
            p["back_after_ms"] = rng.randint(0, 500)
        elif kind == "block":
            p["overload_s"] = rng.choice((None, None, round(rng.uniform(0.1, 0.5), 2)))
        if mode == "step":
            at = rng.uniform(0.05, 0.3)      # step mode: early, while it moves to waypoint 1
        if kind != "clean":
            p["at_s"] = round(at, 3)
        must_fail = kind in ("drop_trip", "corrupt_trip", "latency_large", "hwerror", "remove", "block")
        o.must_detect = must_fail
        restart = kind == "hwerror" or (kind == "block" and p.get("overload_s"))

        if before:
            b.chain.remove(dxl_id)
            time.sleep(0.15)
        t_cmd, rep, err = self._start_run(name, mode)
        if err is not None:
            # a refused run: only right if the fault was already in place
            if before and CHANNEL_NAMES[IDS.index(dxl_id)] in (err.text.replace("gripper", "GRIP")):
                o.detected = True
            else:
                o.problems.append("run refused: %s" % err)
                o.detected = False if must_fail else None
            time.sleep(p["back_after_ms"] / 1000.0 if before else 0)
            self._recover(o, restart)
            return
        bound = 15.0 + 2 * dur + (3.0 * traj.n if mode == "step" else 0)
        if not before:
            ev, seen = self._wait_event(b.link, r"^run (approached|finished|failed|stopped|refused)\b", bound)
            if ev is None or not ev.startswith("run approached"):
                o.end = ev
                why = fields(ev or "").get("cause", "") + fields(ev or "").get("reason", "")
                if ev and END_RE.match(ev):
                    # ended before any fault went in: on a loaded host the emulator
                    # answers late (R0 first) or the firmware runs late; nothing is
                    # said about the fault (counted as host timing, run again)
                    o.inconclusive = True
                    o.notes.append("ended before the fault went in: %s" % ev)
                    self._recover(o)
                else:
                    o.problems.append("no approach: %s" % (ev or seen[-3:]))
                    self._recover(o, True, "no approach")
                return
            time.sleep(at)
            t_fault = time.monotonic()
            self._inject(o, dxl_id, rng)
        else:
            t_fault = t_cmd
        end, t_end, _seen = self._follow(o, bound)
        o.end = end
        if kind == "remove":
            time.sleep(p["back_after_ms"] / 1000.0)
            b.chain.restore(dxl_id)
        if end is None:
            self._recover(o, True, "no end event")
            return
        f = fields(end)
        outcome = END_RE.match(end).group(1)
        cause = f.get("cause", "") + f.get("reason", "")
        if outcome == "failed" and any(c in cause for c in HOST_TIMING_CAUSES) and kind != "latency_large":
            o.inconclusive = True
        time.sleep(0.25)   # anything the firmware would still write after the end shows now
        rec = b.record()
        if outcome in ("failed", "stopped"):
            self._safe_stop(o, rec, t_cmd, t_end)
        if outcome == "refused" and before:
            # the refusal, or the torque-on job's failure before it, names the actuator
            said = " ".join(_seen).replace("gripper", "GRIP")
            ok = CHANNEL_NAMES[IDS.index(dxl_id)] in said or ("ID %d " % dxl_id) in said
            o.detected = ok
            if not ok:
                o.missed.append("refused run does not name %s: %s" % (CHANNEL_NAMES[IDS.index(dxl_id)], end))
        elif must_fail:
            self._judge_failure(o, end, f, outcome, dxl_id, t_fault, t_end)
        elif kind == "stop":
            if outcome != "stopped":
                o.problems.append("stop: run ended %r" % end)
        elif not o.inconclusive:
            want = "%d/%d" % (traj.n, traj.n)
            if outcome != "finished" or f.get("waypoints") != want:
                o.missed.append("false alarm: %s must not end the run: %s" % (kind, end))
        self._recover(o, restart or (outcome == "failed" and "alert" in cause))

    def _inject(self, o, dxl_id, rng):
        c = self.b.chain
        p = o.params
        k = o.kind
        if k in ("drop_short", "drop_trip"):
            c.drop_replies(dxl_id, p["k"])
        elif k in ("corrupt_short", "corrupt_trip"):
            c.corrupt_replies(dxl_id, p["k"])
        elif k in ("latency_small", "latency_large"):
            c.set_latency(dxl_id, p["ms"] / 1000.0)
        elif k == "hwerror":
            c.raise_hardware_error(dxl_id, p["hw"])
        elif k == "remove":
            c.remove(dxl_id)
        elif k == "block":
            c.block(dxl_id, None, p.get("overload_s"))
        elif k == "stop":
            rep = self.b.link.command("stop", timeout=10)
            if not rep.text.startswith("stopped"):
                o.problems.append("stop answered %r" % rep.line)

    def _judge_failure(self, o, end, f, outcome, dxl_id, t_fault, t_end):
        kind = o.kind
        ch = CHANNEL_NAMES[IDS.index(dxl_id)]
        causes = {
            "drop_trip": ("no reply",),
            "corrupt_trip": ("corrupt reply",),
            "latency_large": ("no reply", "corrupt reply"),
            "hwerror": ("alert",),
            "remove": ("no reply",),
            "block": ("stall", "tracking error", "settle time-out", "step time-out", "alert"),
        }[kind]
        if outcome != "failed":
            o.detected = False
            o.missed.append("%s on id %d not detected: %s" % (kind, dxl_id, end))
            return
        cause = f.get("cause", "")
        right_cause = any(c in cause for c in causes)
        # the end must name the faulty actuator: "stale feedback" (channel=chain)
        # says the bus stalled but not which servo stalled it, so it is not a
        # detection (the operator is left to guess; finding F1)
        right_id = f.get("id") == str(dxl_id) and f.get("channel") == ch
        o.detected = right_cause and right_id
        o.detect_ms = int((t_end - t_fault) * 1000)
        if not o.detected and o.detect_ms < 30 and kind in ("drop_trip", "corrupt_trip", "latency_large"):
            # 4 missed cycles take >= 30 ms: this failure came before the fault could act
            # (on a loaded host the emulator answered late); nothing is said about the fault
            o.inconclusive = True
        if not o.detected:
            if o.inconclusive:
                o.notes.append("host timing before the fault was judged: %s" % end)
                o.detected = None
                return
            o.missed.append("%s on id %d reported as channel=%s id=%s cause=%r" % (
                kind, dxl_id, f.get("channel"), f.get("id"), cause))
        # from the injection to the end event (the host's clock)
        o.detect_ms = int((t_end - t_fault) * 1000)

    # -- uploads
    def _upload_target(self, rng):
        """An existing upload-target name (its file must survive) or a new one."""
        names = ["U%d" % k for k in range(4)]
        return rng.choice(names)

    def _upload_run(self, o, rng):
        b = self.b
        name = self._upload_target(rng)
        data, _t = make_motion_traj(rng, name, rng.randint(800, 2000))
        p = o.params
        p["name"] = name
        p["existing"] = name.upper() in b.expected
        o.must_detect = True
        if o.kind == "upload_cut":
            self._upload_cut(o, rng, name, data)
        elif o.kind == "upload_badcrc":
            self._upload_badcrc(o, rng, name, data)
        else:
            self._upload_invalid(o, rng, name, data)
        # the store must take a good upload afterwards (no upload left hanging)
        if rng.random() < 0.4:
            rep = b.upload(name, data)
            p["then_good"] = True
            if not rep.text.startswith("stored " + name):
                o.problems.append("good upload after %s: %s" % (o.kind, rep.line))

    def _upload_cut(self, o, rng, name, data):
        b = self.b
        b.link.command("release", timeout=10)
        up = b.connect(authenticate=True)
        crc = zlib.crc32(data) & 0xFFFFFFFF
        cut = rng.randint(0, len(data) - 1)
        o.params["cut"] = "%d/%d" % (cut, len(data))
        try:
            up.command("put %s %d %08x replace" % (name, len(data), crc), timeout=10)
            if cut:
                up._t.send(data[:cut], 10)
            time.sleep(rng.uniform(0, 0.2))
        finally:
            up.close()
        want = r"upload '%s' from tcp\d abandoned: connection lost after (\d+) of %d bytes; '%s' unchanged" % (
            re.escape(name), len(data), re.escape(name))
        ev, seen = self._wait_event(b.link, want, 15)
        if ev is None:
            o.detected = False
            o.missed.append("cut upload: no 'abandoned' event (saw %s)" % seen[-3:])
            return
        got = int(re.search(want, ev).group(1))
        o.detected = got == cut
        if got != cut:
            o.missed.append("cut upload: event says %d bytes arrived, %d were sent" % (got, cut))

    def _upload_badcrc(self, o, rng, name, data):
        b = self.b
        crc = zlib.crc32(data) & 0xFFFFFFFF
        if rng.random() < 0.5:
            said = crc ^ (1 << rng.randint(0, 31))
            sent = data
            o.params["how"] = "put-crc"
        else:
            said = crc
            sent = bytearray(data)
            for _ in range(rng.randint(1, 4)):
                i = rng.randrange(len(sent))
                sent[i] ^= 1 << rng.randint(0, 7)
            sent = bytes(sent)
            o.params["how"] = "flipped"
        real = zlib.crc32(sent) & 0xFFFFFFFF
        try:
            b.link.command("put %s %d %08x replace" % (name, len(sent), said), timeout=10)
            b.link._t.send(sent, 10)
            rep = b.link._read_reply(time.monotonic() + 15)
            o.detected = False
            o.problems.append("bad CRC accepted: %s" % rep.line)
            b.expected[name.upper()] = sent  # what the device now holds, so later checks stay meaningful
        except LinkError as e:
            want = "crc mismatch: the data has %08x, put said %08x; '%s' unchanged" % (real, said, name)
            o.detected = e.kind == "upload" and want in e.text
            if not o.detected:
                o.missed.append("bad CRC reported as %s: %s (want %r)" % (e.kind, e.text, want))

    def _upload_invalid(self, o, rng, name, data):
        """Content damaged with a CRC that matches: the host's parser and checker
        say what the device must do."""
        b = self.b
        how = rng.choice(("flip", "flip", "truncate", "beyond_limit", "count", "binary"))
        lines = data.decode().split("\n")
        if how == "flip":
            bad = bytearray(data)
            for _ in range(rng.randint(1, 3)):
                i = rng.randrange(len(bad))
                bad[i] = rng.choice(b"0123456789 #\tendxPTRJ")
            bad = bytes(bad)
        elif how == "truncate":
            bad = data[:rng.randint(1, len(data) - 5)]
        elif how == "beyond_limit":
            k = next(i for i, l in enumerate(lines) if l.strip() and l.split()[0].isdigit()) + 1
            w = lines[k].split()
            ch = rng.randint(1, 4)
            w[ch] = str(rng.choice((3500, 1000, 4095) if ch < 4 else (1100, 2000)))
            lines[k] = "  ".join(w)
            bad = "\n".join(lines).encode()
        elif how == "count":
            bad = "\n".join(l.replace("waypoints ", "waypoints 9") if l.startswith("waypoints") else l
                            for l in lines).encode()
        else:
            i = rng.randrange(len(data))
            bad = data[:i] + bytes([rng.choice((0, 0x80, 0xFF, 0x1B))]) + data[i + 1:]
        o.params["how"] = how
        host_ok = host_accepts(bad)
        o.params["host"] = "ok" if host_ok else "refuses"
        try:
            rep = b.link.upload(name, bad, timeout=30, replace=True)
            device_ok = True
            b.expected[name.upper()] = bad
        except LinkError as e:
            device_ok = False
            rep = e
            if e.kind != "upload" or ("'%s' unchanged" % name) not in e.text:
                o.problems.append("refusal names no reason / not 'unchanged': %s" % e.line)
        o.detected = device_ok == host_ok
        if not o.detected:
            o.missed.append("device %s what the host checker %s: %s" % (
                "accepted" if device_ok else "refused", "refuses" if not host_ok else "accepts",
                getattr(rep, "line", rep)))

    # -- authentication
    def _auth_run(self, o, rng):
        b = self.b
        o.must_detect = True
        b.link.command("release", timeout=10)
        rec_before = len(goal_writes(b.record()))
        target = rng.choice(sorted(self.motion))
        att = b.connect()
        try:
            if o.kind == "auth_wrongkey":
                wrong = bytearray(b.key)
                if rng.random() < 0.5:
                    wrong[rng.randrange(32)] ^= 1 << rng.randint(0, 7)
                    o.params["key"] = "one-bit-off"
                else:
                    wrong = bytearray(os.urandom(32))
                    o.params["key"] = "random"
                try:
                    att.authenticate(bytes(wrong))
                    o.problems.append("wrong key authenticated")
                    o.detected = False
                except LinkError as e:
                    o.detected = e.kind == "auth" and "wrong response" in e.text
                    if not o.detected:
                        o.missed.append("wrong key answered %s" % e.line)
                locked = True
            else:
                # a genuine exchange, then its response replayed
                good = b.connect()
                ch = good.command("auth", timeout=10).text.split()[1]
                resp = auth_response(b.key, bytes.fromhex(ch)).hex()
                good.command("auth " + resp, timeout=10)
                good.close()
                fresh = rng.random() < 0.5
                o.params["replay"] = "to-fresh-challenge" if fresh else "no-challenge"
                if fresh:
                    att.command("auth", timeout=10)
                try:
                    att.command("auth " + resp, timeout=10)
                    o.problems.append("replayed response authenticated")
                    o.detected = False
                except LinkError as e:
                    want = "wrong response" if fresh else "no challenge outstanding"
                    o.detected = e.kind == "auth" and want in e.text
                    if not o.detected:
                        o.missed.append("replay answered %s (want %r)" % (e.line, want))
                locked = fresh
            # nothing that changes anything gets through on that session
            for cmd in ("run %s" % target, "torque on", "delete %s" % target, "put X 10 00000000"):
                try:
                    rep = att.command(cmd, timeout=10)
                    o.problems.append("unauthenticated %r accepted: %s" % (cmd, rep.line))
                except LinkError as e:
                    if e.kind != "auth":
                        o.problems.append("unauthenticated %r refused as %s, not auth" % (cmd, e.line))
            if locked:
                try:
                    att.command("auth", timeout=10)
                    o.problems.append("auth not locked after a failure")
                except LinkError as e:
                    if "locked" not in e.text:
                        o.problems.append("during the back-off auth answered %s" % e.line)
            # the arm did not move
            writes = goal_writes(b.record())
            if len(writes) != rec_before:
                o.problems.append("goal writes during an unauthenticated session")
        finally:
            att.close()
        # wait out the back-off, then a success resets the shared failure count
        deadline = time.monotonic() + 10
        while True:
            try:
                l = b.connect(authenticate=True)
                l.close()
                break
            except LinkError as e:
                if "locked" not in e.text or time.monotonic() > deadline:
                    o.problems.append("right key refused after the back-off: %s" % e)
                    break
                time.sleep(0.3)


def _record(raw, magic):
    """(sequence, length, crc) of a 20-byte slot record with this magic whose own CRC checks, or None."""
    if len(raw) != 20:
        return None
    m, seq, length, crc, rcrc = struct.unpack("<4sIIII", raw)
    if m != magic or zlib.crc32(raw[:16]) & 0xFFFFFFFF != rcrc:
        return None
    return seq, length, crc


def parse_slot(raw):
    """(sequence, content) of a committed slot file, or None (docs/configuration.md:
    header record, content, commit record; or an older content + PTS1 footer)."""
    if raw[:4] == b"PTH2":
        head = _record(raw[:20], b"PTH2")
        if head is None or len(raw) != 40 + head[1] or _record(raw[-20:], b"PTC2") != head:
            return None
        content = raw[20:-20]
    else:
        foot = _record(raw[-20:], b"PTS1")
        if foot is None or foot[1] + 20 != len(raw):
            return None
        head, content = foot, raw[:-20]
    if zlib.crc32(content) & 0xFFFFFFFF != head[2]:
        return None
    return head[0], content


def host_accepts(data):
    """Would the host tools accept this file (parse and every check)?"""
    try:
        t = trj.read(bytes(data))
    except Exception:  # noqa: BLE001  (any parse error)
        return False
    try:
        return not pcheck.check(t, pcheck.Limits(ids=IDS))
    except Exception:  # noqa: BLE001
        return False


def weighted_kind(rng):
    total = sum(w for _, w in KINDS)
    x = rng.uniform(0, total)
    for k, w in KINDS:
        x -= w
        if x <= 0:
            return k
    return KINDS[-1][0]


# --- the campaign ----------------------------------------------------------------

class CampaignResult(object):
    def __init__(self, outcomes, bench_stats):
        self.outcomes = outcomes
        self.stats = bench_stats

    @property
    def rows(self):
        """[(kind, tried, detected, survived, must_detect, inconclusive)] in KINDS order."""
        out = []
        for k in KIND_NAMES:
            os_ = [o for o in self.outcomes if o.kind == k]
            if not os_:
                continue
            need = [o for o in os_ if o.must_detect and not o.inconclusive]
            out.append((k, len(os_), sum(1 for o in need if o.detected), sum(1 for o in os_ if o.survived),
                        len(need), sum(1 for o in os_ if o.inconclusive)))
        return out

    @property
    def problems(self):
        """Every broken invariant and every detection problem: [(outcome, text)]."""
        return ([(o, p) for o in self.outcomes for p in o.problems] +
                [(o, "detection: " + p) for o in self.outcomes for p in o.missed])

    def table(self):
        lines = ["%-15s %6s %9s %9s %13s" % ("fault kind", "tried", "detected", "survived", "host-timing")]
        for k, tried, det, surv, need, inc in self.rows:
            lines.append("%-15s %6d %9s %9s %13d" % (k, tried, "%d/%d" % (det, need) if need else "-",
                                                      "%d/%d" % (surv, tried), inc))
        t = sum(r[1] for r in self.rows)
        lines.append("%-15s %6d %9s %9s" % ("total", t, "%d/%d" % (sum(r[2] for r in self.rows),
                                                                  sum(r[4] for r in self.rows)),
                                           "%d/%d" % (sum(r[3] for r in self.rows), t)))
        holds = [o for o in self.outcomes if o.hold_exact is not None]
        lines.append("holds equal to the last positions read: %d/%d; detection (injection to end event) "
                     "median %s ms, max %s ms" % (
                         sum(1 for o in holds if o.hold_exact), len(holds), *self.detect_ms()))
        return "\n".join(lines)

    def detect_ms(self):
        d = sorted(o.detect_ms for o in self.outcomes if o.detect_ms is not None and o.detected)
        return (d[len(d) // 2], d[-1]) if d else ("-", "-")


def run_seeds(runs, seed):
    """The per-run seeds of a campaign with master seed `seed`."""
    master = random.Random(seed)
    return [master.getrandbits(31) for _ in range(runs)]


def run_campaign(runs, seed, binary=None, log=log_print, kinds=None, traj_ms=(1600, 2200), workdir=None,
                 run_list=None, retries=2):
    """The fault campaign: `runs` seeded runs; returns a CampaignResult.
    kinds: only these kinds (each run still draws its parameters from its seed).
    run_list: explicit [(seed, kind)] instead (regression runs).
    retries: how often a motion run the host spoiled (inconclusive) is run again."""
    own = workdir is None
    if own:
        base = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None
        workdir = tempfile.mkdtemp(prefix="perseus-campaign-", dir=base)
    bench = Bench(workdir, binary, log)
    outcomes = []
    try:
        bench.start()
        camp = Campaign(bench, random.Random(seed), traj_ms=traj_ms, log=log)
        camp.setup()
        if run_list is None:
            seeds = run_seeds(runs, seed)
            run_list = []
            for s in seeds:
                k = weighted_kind(random.Random(s))
                if kinds:
                    k = kinds[s % len(kinds)]
                run_list.append((s, k))
        for i, (s, k) in enumerate(run_list, 1):
            o = camp.run(i, s, k)
            for _again in range(retries):
                if not (o.inconclusive and o.kind in MOTION_KINDS):
                    break
                # the host stalled the firmware or the emulator: the same run again
                o2 = camp.run(i, s, k)
                o2.notes.append("retried after host timing: %s" % o.end)
                if o.problems:
                    o2.problems = o.problems + o2.problems
                o = o2
            outcomes.append(o)
            log(o.line())
            for p in o.problems:
                log("      PROBLEM: %s" % p)
            for p in o.missed:
                log("      DETECTION: %s" % p)
            if o.missed and o.end:
                log("      end: %s" % o.end)
            for n in o.notes:
                log("      note: %s" % n)
    finally:
        stats = {"restarts": bench.restarts, "fw_deaths": list(bench.fw_deaths),
                 "busy_refusals": bench.busy_refusals, "reboots": bench.reboots}
        bench.stop()
        stats["fw_exits"] = list(bench.fw_exits)
        if own:
            shutil.rmtree(workdir, ignore_errors=True)
    return CampaignResult(outcomes, stats)


# --- the soak ----------------------------------------------------------------------

SOAK_UPLOAD_EVERY = 10
SOAK_SAMPLE_EVERY = 25
SOAK_ATTEMPTS = 6          # a run the loaded host stalled is run again, up to this often


def proc_sample(pid):
    """VmRSS, VmHWM (kB) and the number of open files of a process."""
    out = {}
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            k, _, v = line.partition(":")
            if k in ("VmRSS", "VmHWM", "VmSize"):
                out[k] = int(v.split()[0])
    out["fds"] = len(os.listdir("/proc/%d/fd" % pid))
    return out


class SoakResult(object):
    def __init__(self):
        self.runs = 0
        self.finished = 0
        self.failed = []          # (index, end)
        self.retried = 0          # host-timing failures run again
        self.retry_reasons = []
        self.uploads = 0
        self.samples = []         # (run index, {VmRSS, VmHWM, VmSize, fds})
        self.problems = []
        self.seconds = 0.0
        self.detect_ms = None      # injection to the end event
        self.hold_exact = None     # the hold equals the last positions read
        self.run_seconds = []

    def summary(self):
        first = self.samples[1][1] if len(self.samples) > 1 else (self.samples[0][1] if self.samples else {})
        last = self.samples[-1][1] if self.samples else {}
        return {
            "runs": self.runs, "finished": self.finished, "failed": len(self.failed),
            "host_timing_retries": self.retried, "uploads": self.uploads,
            "rss_kb_first": first.get("VmRSS"), "rss_kb_last": last.get("VmRSS"),
            "hwm_kb_first": first.get("VmHWM"), "hwm_kb_last": last.get("VmHWM"),
            "fds_first": first.get("fds"), "fds_last": last.get("fds"),
            "seconds": round(self.seconds, 1),
            "mean_run_s": round(sum(self.run_seconds) / len(self.run_seconds), 3) if self.run_seconds else None,
            "problems": len(self.problems),
        }


def run_soak(n, seed=7, binary=None, log=log_print, rss_slack_kb=64, workdir=None, keep_dir=None):
    """n short trajectories back to back; no failure, no growth. Returns a SoakResult.
    keep_dir: for every failed attempt (host-timing retries too), the emulator's
    record and the events the run sent go to keep_dir/run_NNNN_A.* (to find out why)."""
    own = workdir is None
    if own:
        base = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None
        workdir = tempfile.mkdtemp(prefix="perseus-soak-", dir=base)
    rng = random.Random(seed)
    res = SoakResult()
    bench = Bench(workdir, binary, log)
    t_start = time.monotonic()
    try:
        bench.start()
        names = ["S%d" % k for k in range(4)]
        trajs = {}
        for nm in names:
            data, t = make_short_traj(rng, nm, rng.randint(300, 1000))
            bench.upload(nm, data)
            trajs[nm] = t
            res.uploads += 1
        pid = bench.fw_pid()
        res.samples.append((0, proc_sample(pid)))
        link = bench.link
        for i in range(1, n + 1):
            if i % SOAK_UPLOAD_EVERY == 0:
                nm = rng.choice(names)
                data, t = make_short_traj(rng, nm, rng.randint(300, 1000))
                rep = bench.upload(nm, data)
                trajs[nm] = t
                res.uploads += 1
                if not rep.text.startswith("stored " + nm):
                    res.problems.append("run %d: upload %s: %s" % (i, nm, rep.line))
            nm = rng.choice(names)
            t0 = time.monotonic()
            end = None
            for attempt in range(SOAK_ATTEMPTS):
                bench.clear_record()
                link.events()
                rep = link.command("run %s" % nm, timeout=15)
                deadline = time.monotonic() + 15 + 2 * trajs[nm].duration_ms / 1000.0
                end = None
                seen = [rep.line]
                while time.monotonic() < deadline:
                    ev = link.read_event(timeout=deadline - time.monotonic())
                    if ev is not None:
                        seen.append("%.6f %s %s" % (time.monotonic(), ev.kind, ev.text))
                    if ev is not None and ev.kind == "*" and END_RE.match(ev.text):
                        end = ev.text
                        break
                if keep_dir and not (end and end.startswith("run finished")):
                    _keep_failure(bench, keep_dir, "run_%04d_%d" % (i, attempt), seen)
                if end is None:
                    res.problems.append("run %d (%s): no end event within the bound (hang)" % (i, nm))
                    break
                f = fields(end)
                cause = f.get("cause", "") + f.get("reason", "")
                # the host did not run the firmware in time (a run ends, or the
                # torque-on job before it times out): says nothing; again
                if host_timing_end(end):
                    res.retried += 1
                    res.retry_reasons.append("run %d: %s" % (i, cause))
                    if attempt + 1 < SOAK_ATTEMPTS:
                        try:
                            link.command("torque off", timeout=20)
                        except LinkError:
                            pass
                        continue
                break
            res.run_seconds.append(time.monotonic() - t0)
            res.runs += 1
            want = "%d/%d" % (trajs[nm].n, trajs[nm].n)
            if end and end.startswith("run finished") and fields(end).get("waypoints") == want:
                res.finished += 1
            else:
                res.failed.append((i, end))
                res.problems.append("run %d (%s): %s" % (i, nm, end))
            rec = bench.record()
            for p in limit_problems(goal_writes(rec)):
                res.problems.append("run %d: %s" % (i, p))
            if not bench.alive():
                res.problems.append("run %d: firmware died (exit %s)" % (i, bench.rig.fw.proc.returncode))
                break
            if i % SOAK_SAMPLE_EVERY == 0 or i == n:
                s = proc_sample(pid)
                res.samples.append((i, s))
                log("soak %4d/%d  finished=%d failed=%d retried=%d  VmRSS=%d kB VmHWM=%d kB fds=%d  %.0f s" % (
                    i, n, res.finished, len(res.failed), res.retried, s["VmRSS"], s["VmHWM"], s["fds"],
                    time.monotonic() - t_start))
                for p in res.problems[-3:]:
                    log("      PROBLEM: %s" % p)
        for p in bench.store_problems():
            res.problems.append("end: %s" % p)
        st = bench.status()
        if not any(l.startswith("board=") for l in st):
            res.problems.append("end: status answered %s" % st[:2])
        # growth: from the first sample after warm-up to the last
        if len(res.samples) > 2:
            base = res.samples[1][1]
            last = res.samples[-1][1]
            if last["VmRSS"] - base["VmRSS"] > rss_slack_kb:
                res.problems.append("VmRSS grew from %d to %d kB" % (base["VmRSS"], last["VmRSS"]))
            if last["VmHWM"] - base["VmHWM"] > rss_slack_kb:
                res.problems.append("VmHWM grew from %d to %d kB" % (base["VmHWM"], last["VmHWM"]))
            if last["fds"] > base["fds"]:
                res.problems.append("open files grew from %d to %d" % (base["fds"], last["fds"]))
    finally:
        bench.stop()
        res.seconds = time.monotonic() - t_start
        if own:
            shutil.rmtree(workdir, ignore_errors=True)
    return res


def _keep_failure(bench, keep_dir, stem, seen):
    """The emulator's record and the run's events of one failed soak attempt."""
    try:
        os.makedirs(keep_dir, exist_ok=True)
        time.sleep(0.3)   # the hold and anything after it reach the record
        from xh430emu.record import Record
        rec = bench.record()
        (Record.from_dict(rec) if isinstance(rec, dict) else rec).write_csv(os.path.join(keep_dir, stem + ".csv"))
        with open(os.path.join(keep_dir, stem + ".events.txt"), "w") as f:
            f.write("\n".join(seen) + "\n")
        # the device's own run log: which actuators replied in each cycle (health)
        m = re.search(r"\blog=(R\d+)", seen[-1] if seen else "")
        if m:
            src = os.path.join(bench.rig.card, "LOGS", m.group(1) + ".CSV")
            if os.path.exists(src):
                shutil.copy(src, os.path.join(keep_dir, stem + ".runlog.csv"))
    except Exception as e:  # noqa: BLE001  (a diagnostic must not end the soak)
        log_print("soak: could not keep %s: %s" % (stem, e))


# --- command line ------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, help="campaign: number of randomised runs")
    ap.add_argument("--seed", type=int, default=1, help="campaign master seed (default 1)")
    ap.add_argument("--kind", action="append", choices=KIND_NAMES, help="only these fault kinds")
    ap.add_argument("--replay", type=int, action="append", help="replay the run with this seed (repeatable)")
    ap.add_argument("--soak", type=int, help="soak: number of trajectories back to back")
    ap.add_argument("--build", help="build directory holding perseus-native (default build/native)")
    ap.add_argument("--keep-failures", metavar="DIR",
                    help="soak: keep the emulator's record and the events of every failed attempt in DIR")
    a = ap.parse_args(argv)
    binary = os.path.join(a.build, "perseus-native") if a.build else None
    if not (a.runs or a.soak or a.replay):
        ap.error("give --runs N, --replay SEED or --soak N")
    rc = 0
    if a.runs or a.replay:
        t0 = time.monotonic()
        run_list = None
        if a.replay:
            run_list = [(s, a.kind[0] if a.kind else weighted_kind(random.Random(s))) for s in a.replay]
        log_print("fault campaign: %s runs, master seed %d, binary %s" % (
            len(run_list) if run_list else a.runs, a.seed, binary or rig.default_binary()))
        res = run_campaign(a.runs or 0, a.seed, binary=binary, kinds=a.kind, run_list=run_list)
        log_print("")
        log_print(res.table())
        log_print("rig restarts: %d, latched errors cleared by `reboot`: %d, firmware deaths: %d, TCP "
                  "connections wrongly refused as busy (F2): %d, %.0f s" % (
                      res.stats["restarts"], res.stats["reboots"], len(res.stats["fw_deaths"]),
                      res.stats["busy_refusals"], time.monotonic() - t0))
        inconclusive = [o for o in res.outcomes if o.inconclusive]
        if inconclusive:
            rc = 1
            log_print("%d runs stayed inconclusive (host timing) after the retries: not a pass" % len(inconclusive))
        if res.problems:
            rc = 1
            log_print("\n%d problems:" % len(res.problems))
            for o, p in res.problems:
                log_print("  run %d seed=%d %s: %s" % (o.index, o.seed, o.kind, p))
    if a.soak:
        res = run_soak(a.soak, binary=binary, keep_dir=a.keep_failures)
        log_print("soak summary: %s" % res.summary())
        if res.problems:
            rc = 1
            for p in res.problems:
                log_print("  PROBLEM: %s" % p)
    return rc


if __name__ == "__main__":
    from perseus.stopsignals import stop_on_signals
    stop_on_signals()   # killed mid-campaign: each rig's finally stops its firmware and emulator
    sys.exit(main())
