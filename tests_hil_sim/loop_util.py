"""Helpers for the full-loop tests (tests_hil_sim/test_loop_*.py): the real
firmware (perseus-native) driving the emulated XH430 chain, with the
emulator's record as the oracle.

Time: the emulator's record time `t` is its actuator clock, which is
time.monotonic() of the emulator process, i.e. CLOCK_MONOTONIC, the same
clock the firmware's micros() and this test process's time.monotonic() read.
So a reply's arrival here, a fault injection and a goal write on the wire
can be compared directly (seconds).

Loaded machines: the full loop shares 2 cores with whatever else runs. The
firmware protects the arm against its own scheduling (a control cycle later
than late_limit_ms, or no completed bus exchange for feedback_timeout_ms,
ends the run), and a pseudo-terminal read can stall for hundreds of ms when
the kernel's tty worker is starved. Such a run says nothing about the
behaviour under test, so `run_until_end(..., retries=N)` starts it again
(reported in the returned RunResult.attempts); every other outcome counts.
"""

import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import pytest

import rig
from perseus import trajectory as trj
from perseus.link import Link, LinkError  # noqa: F401

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

GOAL_POSITION = 116          # XH430 control table: Goal Position (4 bytes)
TORQUE_ENABLE = 64
GRIPPER_OFFSET = 1024        # bus count = file count + offset (the firmware's default)
JOINT_IDS = (1, 2, 3)
GRIP_ID = 4
IDS = JOINT_IDS + (GRIP_ID,)
END_RE = re.compile(r"^run (finished|stopped|failed|refused)\b")
# failures that say the host did not schedule the firmware in time
HOST_TIMING_CAUSES = ("control cycle too late", "stale feedback")
GEN_TRAJ = os.path.join(ROOT, "host_tools", "gen_traj.py")


# --- trajectories -------------------------------------------------------------

_cache = {}


def preset(name):
    """The bytes of `gen_traj.py --preset NAME` (generated once per session)."""
    if name not in _cache:
        d = tempfile.mkdtemp(prefix="loop-traj-")
        try:
            out = os.path.join(d, name + ".ptj")
            p = subprocess.run([sys.executable, GEN_TRAJ, "--preset", name, "-o", out],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               universal_newlines=True, timeout=120)
            assert p.returncode == 0, "gen_traj.py --preset %s failed:\n%s" % (name, p.stdout)
            with open(out, "rb") as f:
                _cache[name] = f.read()
        finally:
            shutil.rmtree(d, ignore_errors=True)
    return _cache[name]


def fixture_torque_lines(traj):
    """The comments that let a rig's hand-made trajectory run smooth under the
    default torque_check = require: a torque-check line ok for exactly these
    rows (docs/trajectory-format.md), its CRC the host's own waypoint_crc, so
    every upload and run also proves the device computes the same CRC. The
    verdict is the fixture's, not a torque check (said in the line before)."""
    from perseus.dynamics.torque import COMMENT_TAG, waypoint_crc
    return ["rig fixture: the next line is not a torque check of these rows",
            "%s ok worst R1 0%% crc %08x" % (COMMENT_TAG, waypoint_crc(traj))]


def ptrj(rows, ids=IDS, name=None, torque_line=True):
    """PTRJ 1 text from [(t_ms, r0, r1, r2, grip), ...] in file counts;
    torque_line: with fixture_torque_lines (a smooth run needs one)."""
    t = trj.Trajectory(t_ms=[r[0] for r in rows], counts=[list(r[1:]) for r in rows],
                       ids=tuple(ids), name=name or "")
    comments = ["written by tests_hil_sim/loop_util.py"] + (fixture_torque_lines(t) if torque_line else [])
    return trj.write_ptrj(t, comments=comments).encode()


def to_bus(counts):
    """File counts [R0, R1, R2, GRIP] -> {id: bus count}."""
    return {IDS[ch]: int(c) + (GRIPPER_OFFSET if ch == 3 else 0) for ch, c in enumerate(counts)}


# --- event lines ----------------------------------------------------------------

_FIELD_RE = re.compile(r'(\w+)=("(?:[^"]*)"|\S+)')


def fields(text):
    """key=value pairs of an event or reply line ("quoted" values unquoted)."""
    return {k: v[1:-1] if v.startswith('"') else v for k, v in _FIELD_RE.findall(text)}


class RunResult(object):
    """One run: when `run` was sent (t_cmd, test clock = emulator clock), its
    reply, every event up to the end line, the end line's fields."""

    def __init__(self, t_cmd, reply, events, end, attempts=1):
        self.t_cmd = t_cmd
        self.reply = reply
        self.events = events
        self.end = end
        self.attempts = attempts

    @property
    def outcome(self):
        return END_RE.match(self.end).group(1) if self.end else None

    @property
    def end_fields(self):
        return fields(self.end or "")

    @property
    def log_name(self):
        m = re.search(r"\blog=(R\d{5})", self.reply.text)
        return m.group(1) if m else None

    def events_matching(self, prefix):
        return [e for e in self.events if e.startswith(prefix)]

    def host_timing_failure(self):
        """True when the run failed because the host ran the firmware late: host_timing_end()."""
        return host_timing_end(self.end)


def host_timing_end(end):
    """A run's end line that says the host ran the firmware or the emulator late, nothing about
    either: the run failed for a late cycle or stale feedback, or it was refused because the
    torque-on job before it timed out (three tries of a transaction, 8 ms of margin each, on a
    loaded host). The campaign retries the same ends (campaign.py)."""
    m = END_RE.match(end or "")
    if not m:
        return False
    f = fields(end)
    if m.group(1) == "failed":
        return any(c in f.get("cause", "") for c in HOST_TIMING_CAUSES)
    return m.group(1) == "refused" and "torque on failed" in f.get("reason", "")


def wait_end(link, timeout):
    """Events from link up to the run's end line; (events, end) or AssertionError."""
    deadline = time.monotonic() + timeout
    events = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError("no run end event within %.0f s; events: %s" % (timeout, events))
        ev = link.read_event(timeout=left)
        if ev is None:
            continue
        if ev.kind != "*":
            continue
        events.append(ev.text)
        if END_RE.match(ev.text):
            return events, ev.text


def start_run(link, name, mode="smooth"):
    """Send `run NAME MODE`; (t_cmd, reply)."""
    t_cmd = time.monotonic()
    reply = link.command("run %s %s" % (name, mode), timeout=10)
    return t_cmd, reply


def run_until_end(link, name, mode="smooth", timeout=60.0, retries=3):
    """Run NAME and follow it to its end line; retried only for host-timing failures."""
    result = None
    for attempt in range(1, retries + 2):
        t_cmd, reply = start_run(link, name, mode)
        events, end = wait_end(link, timeout)
        result = RunResult(t_cmd, reply, events, end, attempt)
        if not result.host_timing_failure():
            return result
        # A stall long enough to fail the run may have tripped the servos'
        # bus watchdog (goal writes refused until it is re-armed), and a run
        # with torque already on does not re-arm it (see
        # test_loop_faults.py::test_run_after_bus_watchdog_trip): torque off,
        # so the next run's torque-on job clears it.
        link.command("torque off", timeout=20)
    return result


def read_log(link, name):
    """The device's run log NAME as rows of ints (t_ms, cycle, phase, goals x4, presents x4, health, sent)."""
    reply = link.command("log " + name, timeout=30)
    rows = []
    header = None
    for line in reply.data:
        if line.startswith("#") or not line.strip():
            continue
        if header is None and line.startswith("t_ms"):
            header = line.split(",")
            continue
        rows.append([int(x) for x in line.split(",")])
    assert header == ["t_ms", "cycle", "phase", "goal_r0", "goal_r1", "goal_r2", "goal_grip",
                      "present_r0", "present_r1", "present_r2", "present_grip", "health", "sent"], header
    return rows, reply


# --- the emulator's record -------------------------------------------------------

PRESENT_POSITION = 132          # XH430 control table: Present Position (4 bytes)
PERIODIC_READS = ("sync_read", "fast_sync_read")


def periodic_reads(record, t0=None, t1=None):
    """The chain's periodic reads (Sync Read or Fast Sync Read of a block that holds
    Present Position, e.g. the 10-byte current/velocity/position block at 126)."""
    out = []
    for i in record.instructions:
        if i["instruction"] not in PERIODIC_READS or i["address"] is None:
            continue
        a, n = int(i["address"]), int(i["length"] or 0)
        if not (a <= PRESENT_POSITION and PRESENT_POSITION + 4 <= a + n):
            continue
        if (t0 is not None and i["t"] < t0) or (t1 is not None and i["t"] > t1):
            continue
        out.append(i)
    return out


def present_in_reply(read, reply):
    """Present Position from an actuator's answer to a periodic read, or None if
    the answer is not that read's block."""
    data = bytes.fromhex(reply["params"] or "")
    if len(data) != int(read["length"]):
        return None
    k = PRESENT_POSITION - int(read["address"])
    return int.from_bytes(data[k:k + 4], "little", signed=True)


def goal_writes(record, t0=None, t1=None):
    """Every Goal Position write the emulator heard intact: [(t, {id: value})], in order."""
    out = []
    for i in record.instructions:
        if i["address"] != GOAL_POSITION or not i["crc_ok"] or i["instruction"] not in ("write", "sync_write"):
            continue
        if (t0 is not None and i["t"] < t0) or (t1 is not None and i["t"] > t1):
            continue
        out.append((i["t"], {int(k): int(v) for k, v in (i["values"] or {}).items()}))
    return out


def sync_goals(record, t0=None, t1=None):
    """The control cycle's goal writes (Sync Write to all four) as [(t, (g1, g2, g3, g4))]."""
    return [(t, tuple(v[i] for i in IDS)) for t, v in goal_writes(record, t0, t1)
            if set(v) == set(IDS)]


def samples(record, dxl_id, t0=None, t1=None):
    """The emulator's samples of one actuator between t0 and t1, in time order."""
    out = [s for s in record.samples_for(dxl_id)
           if (t0 is None or s.t >= t0) and (t1 is None or s.t <= t1)]
    out.sort(key=lambda s: s.t)
    return out


def still_windows(smp, t0, t1, window, writes, planned_move=None, min_writes=3):
    """Windows [w, w + window) from t0 to t1 (half-overlapping) in which the horn
    stood still (present position range 0) although the firmware kept writing
    goals (at least min_writes of `writes` times in the window) and, if given,
    planned_move(w) says the plan moves it by 3 counts or more there.
    Returns (still, judged): the still windows' starts, and how many were judged."""
    still = []
    judged = 0
    w = t0
    while w + window <= t1 + 1e-9:
        if planned_move is None or planned_move(w) >= 3:
            n_writes = sum(1 for t in writes if w <= t < w + window)
            pos = [s.present for s in smp if w <= s.t < w + window]
            if n_writes >= min_writes and pos:
                judged += 1
                if max(pos) == min(pos):
                    still.append(w)
        w += window / 2.0
    return still, judged


def replies_of(record, dxl_id, t0=None):
    return [r for r in record.replies if r["id"] == dxl_id and (t0 is None or r["t"] >= t0)]


# --- the rig --------------------------------------------------------------------

@contextlib.contextmanager
def raised_priority(nice=-10):
    """Children started inside inherit a higher priority (root only; else no change)."""
    try:
        old = os.getpriority(os.PRIO_PROCESS, 0)
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    except (OSError, AttributeError):
        old = None
    try:
        yield
    finally:
        if old is not None:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, old)
            except OSError:
                pass


def scratch_dir(tmp_path):
    """A work directory on tmpfs when there is one (no fsync stalls on a busy disk)."""
    if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK):
        return tempfile.mkdtemp(prefix="perseus-loop-", dir="/dev/shm")
    return str(tmp_path)


class LoopRig(rig.Rig):
    """rig.Rig plus the helpers every loop test uses."""

    links = None

    def link(self, authenticate=True, timeout=10.0):
        l = rig.Rig.link(self, authenticate, timeout)
        self.links.append(l)
        return l

    def console(self, line, pattern, timeout=10.0):
        """Type line on the USB console; the first later line matching pattern."""
        start = len(self.fw.lines)
        self.fw.send(line)
        return self.fw.wait_for(pattern, timeout, start=start)

    def upload(self, link, name, data):
        """Upload over link (authenticated); the final reply."""
        return link.upload(name, data, timeout=30, replace=True)

    def stored(self, link, name):
        """`show NAME`'s data lines (the stored file, line by line)."""
        return link.command("show " + name, timeout=20).data

    def listing(self, link):
        return link.command("list", timeout=10).data


def start_rig(workdir, attempts=3, **kw):
    """A started LoopRig; bring-up that fails on a loaded host is tried again."""
    last = None
    for i in range(attempts):
        d = os.path.join(workdir, "rig%d" % i)
        os.makedirs(d)
        r = LoopRig(d, **kw)
        r.links = []
        try:
            with raised_priority():
                r.start(timeout=30.0)
            return r
        except (AssertionError, RuntimeError) as e:
            last = e
            r.stop()
    raise AssertionError("the rig did not come up in %d attempts: %s" % (attempts, last))


def stop_rig(r):
    for l in r.links or ():
        try:
            l.close()
        except Exception:
            pass
    return r.stop()


@pytest.fixture
def loop_rig(tmp_path):
    """Factory: start_rig(**Rig kwargs); every rig is stopped at teardown."""
    rigs = []
    work = scratch_dir(tmp_path)

    def start(**kw):
        r = start_rig(work, **kw)
        rigs.append(r)
        return r
    yield start
    for r in rigs:
        stop_rig(r)
    if work != str(tmp_path):
        shutil.rmtree(work, ignore_errors=True)


# --- shortcuts the tests share ----------------------------------------------------

def push_start_positions():
    """Emulator start positions (raw counts) at the push's waypoint 0: no approach."""
    first = trj.read(preset("push")).counts[0]
    # the gripper's raw count is its file count: raw + Homing Offset = file + offset
    return {IDS[ch]: int(c) for ch, c in enumerate(first)}


def wait_event(link, pattern, timeout, seen=None):
    """The first `*` event matching pattern (regex) within timeout; every event
    read on the way is appended to seen."""
    rx = re.compile(pattern)
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError("no event matching %r within %.0f s; saw %s" % (pattern, timeout, seen))
        ev = link.read_event(timeout=left)
        if ev is None or ev.kind != "*":
            continue
        if seen is not None:
            seen.append(ev.text)
        if rx.search(ev.text):
            return ev.text


def wait_record(chain, predicate, timeout, what):
    """Poll the emulator's record until predicate(record) is true; the record."""
    deadline = time.monotonic() + timeout
    while True:
        rec = chain.record
        if predicate(rec):
            return rec
        if time.monotonic() > deadline:
            raise AssertionError("emulator record: %s did not happen within %.0f s" % (what, timeout))
        time.sleep(0.05)  # polling interval of a bounded wait, not a timing assumption


def record_after(chain, t, timeout=10.0):
    """The emulator's record once it holds bus traffic from after test-clock
    time t: then every byte the firmware wrote before t has been taken in
    (the emulator records in order). A run's end line reaches the test over
    another channel than the bus, so the record read at once may still miss
    the last goal write (seen on a loaded machine)."""
    return wait_record(chain, lambda rec: rec.instructions and rec.instructions[-1]["t"] > t + 0.05, timeout,
                       "bus traffic after the run's end")


def put_raw(link, name, data, crc=None, size=None):
    """`put NAME SIZE CRC32 replace` then data as given (crc/size may lie);
    the final reply or the LinkError it ended in."""
    import zlib
    size = len(data) if size is None else size
    crc = (zlib.crc32(data) & 0xFFFFFFFF) if crc is None else crc
    ready = link.command("put %s %d %08x replace" % (name, size, crc), timeout=10)
    assert ready.text.startswith("ready"), ready.line
    link._t.send(data, 10)
    try:
        return link._read_reply(time.monotonic() + 30)
    except LinkError as e:
        return e


def run_to_waypoint(link, name, index, attempts=4):
    """Start a smooth run of NAME and return once it passes waypoint >= index:
    (t_cmd, events so far). A run ended early by a host stall is started again."""
    for _ in range(attempts):
        seen = []
        t_cmd, reply = start_run(link, name, "smooth")
        ev = wait_event(link, r"^run (waypoint name=%s index=\d+|finished|failed|stopped|refused)" % name, 30, seen)
        while ev.startswith("run waypoint") and int(fields(ev)["index"]) < index:
            ev = wait_event(link, r"^run (waypoint name=%s index=\d+|finished|failed|stopped|refused)" % name,
                            30, seen)
        if ev.startswith("run waypoint"):
            return t_cmd, seen
        assert RunResult(t_cmd, reply, seen, ev).host_timing_failure(), ev
        link.command("torque off", timeout=20)   # re-arms the bus watchdog on the next run
    raise AssertionError("no run of %s reached waypoint %d in %d attempts" % (name, index, attempts))
