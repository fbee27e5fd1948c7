"""The simulated-clock rig: the real firmware (perseus-native --sim-bus) on
a clock that only the wire model moves, against the emulator's protocol
logic answering in simulated time (host_tools/xh430emu/simtime.py). The rate it
achieves is the Due's, not the host scheduler's: a loaded host makes the
run slower in wall time and changes nothing in simulated time.

The wire model, each part a parameter (docs/performance.md, "The
simulated-clock rig"):
  bytes          10 bit times each at the line baud, both ways
  cycle_us       the control cycle's CPU time on the Due in total (default
                 100 us = 8 400 cycles at 84 MHz, the budget of issue 12
                 section 2); the cycle sends first and computes after, so
                 the bus carries the exchange meanwhile
  pre_us         the part of it before the first byte goes out: collecting
                 the replies and encoding the two packets (default as the Due
                 image takes it on the virtual Due at the cost model's low
                 bound, tools/virtual_due/budget.py: 39 us with Fast Sync
                 Read, 42 us with Sync Read, MEASURED_PRE_US; the firmware's
                 period assumes 50 us, PERSEUS_CYCLE_PRE_US / _PRE_SYNC_US)
  turnaround_ns  the master's RS-485 driver enable before each transmission
                 (default 1 us)
  RDT            Return Delay Time x 2 us, as the firmware configures it (0)
  servo latency  the servo's own reply latency beyond RDT, per status packet
                 and per Fast Sync Read section (default 20 us; simtime.py)

    PYTHONPATH=tools .venv/bin/python tests_hil_sim/simclock_rig.py [--baud 1000000] [--read fast|sync]
        [--window 1.0] [--cycle-us 100] [--pre-us 39|42] [--latency-us 20] [--turnaround-ns 1000]

prints the achieved exchange rate against the bus limit.
"""

import argparse
import os
import shutil
import socket
import sys
import tempfile
import threading
import time

import rig
from xh430emu.simtime import SimChain, DEFAULT_SERVO_LATENCY_S

FEEDBACK_FIRST = 126        # the chain's periodic block: Present Current .. Present Position
GOAL_POSITION = 116
OLD_FIRMWARE = 44           # below 45: no Fast Sync Read, the firmware falls back to Sync Read


def swing(duration_ms, name="SIMRATE"):
    """The benchmark's slow swing of every channel from the rig's rest pose."""
    import bench  # tools/bench.py (imported here: bench imports this module)
    return bench.swing_trajectory(duration_ms, name=name)


# The steady cycle's first start bit after the control interrupt's entry on the Due image
# (tools/virtual_due/budget.py, low bound, the push / fast20 and syncread workloads: 38.8 us
# Fast Sync Read, 41.1 us Sync Read), rounded up. Where the SAM sources are,
# tests_hil_sim/test_virtual_due_budget.py measures them again and fails when these are stale.
MEASURED_PRE_US = {"fast": 39, "sync": 42}


class TriggeredSimChain(SimChain):
    """SimChain that applies an action (a fault, say) when a condition on its
    record first holds, checked before each transmission: the simulated time
    of the action is set by the wire, never by when the host got to it, so a
    run with a fault injected this way goes the same way every time."""

    def __init__(self, *a, **kw):
        super(TriggeredSimChain, self).__init__(*a, **kw)
        self.triggers = []

    def when(self, condition, action):
        """action(chain) before the first transmission at which condition(chain, start_s) holds."""
        with self.lock:
            self.triggers.append((condition, action))

    def transmit(self, start_s, baud, data):
        with self.lock:
            for t in list(self.triggers):
                if t[0](self, start_s):
                    self.triggers.remove(t)
                    t[1](self)
        return super(TriggeredSimChain, self).transmit(start_s, baud, data)


class SimRig(object):
    """SimChain in this process, perseus-native --sim-bus as a subprocess."""

    def __init__(self, workdir, baud=1000000, control_hz=1000, read="fast", cycle_us=100, pre_us=None,
                 latency_us=DEFAULT_SERVO_LATENCY_S * 1e6, turnaround_ns=1000, start_us=1000000,
                 binary=None, ids=(1, 2, 3, 4), config=None):
        if read not in ("fast", "sync"):
            raise ValueError("read must be fast or sync, got %r" % read)
        self.workdir, self.baud, self.control_hz, self.read = workdir, baud, control_hz, read
        self.cycle_us, self.latency_us, self.turnaround_ns = cycle_us, float(latency_us), turnaround_ns
        self.start_us = start_us
        self.pre_us = MEASURED_PRE_US[read] if pre_us is None else pre_us
        self.binary = binary or rig.default_binary()
        self.ids = tuple(ids)
        self.config = dict(config or {})
        self.card = os.path.join(workdir, "card")
        self.key = os.urandom(32)
        self.chain = self.fw = None
        self._sock = None
        self._server = None

    def start(self, timeout=30.0):
        os.makedirs(self.card, exist_ok=True)
        self.chain = TriggeredSimChain(start_s=self.start_us * 1e-6, servo_latency_s=self.latency_us * 1e-6,
                              ids=self.ids, baud=self.baud, positions=rig.DEFAULT_POSITIONS)
        if self.read == "sync":
            self.chain.set_firmware(self.ids[0], OLD_FIRMWARE)
        ours, theirs = socket.socketpair()
        self._sock = ours
        rf, wf = ours.makefile("rb"), ours.makefile("wb")
        self._server = threading.Thread(target=self._serve, args=(rf, wf), name="simchain", daemon=True)
        self._server.start()
        cfg = {"link_key": self.key.hex(), "bus_baud": self.baud, "control_hz": self.control_hz,
               "ids": self.ids, "return_delay_us": 0}
        cfg.update(self.config)
        rig.write_config(self.card, **cfg)
        args = ["--sim-bus", str(theirs.fileno()), "--sim-cycle-us", str(self.cycle_us),
                "--sim-pre-us", str(self.pre_us),
                "--sim-turnaround-ns", str(self.turnaround_ns), "--sim-start-us", str(self.start_us)]
        self.fw = rig.Firmware(self.binary, None, self.card, extra_args=args, pass_fds=(theirs.fileno(),))
        try:
            self.fw.start(timeout)
        finally:
            theirs.close()
        self.fw.wait_for(r"^\* chain ok bring-up", timeout)
        return self

    def _serve(self, rf, wf):
        try:
            self.chain.serve(rf, wf)
        except (OSError, ValueError):
            pass  # the firmware went away

    def link(self, timeout=20.0):
        from perseus.link import Link
        link = Link.tcp("127.0.0.1", self.fw.port, timeout=timeout)
        link.authenticate(self.key)
        return link

    def sim_now(self):
        return self.chain.clock.now()

    def wait_sim(self, t, timeout):
        """Wait (wall time, bounded) until the simulated clock has passed t."""
        end = time.monotonic() + timeout
        while self.sim_now() < t:
            if time.monotonic() > end or self.fw.proc.poll() is not None:
                raise AssertionError("simulated time at %.3f s, waited for %.3f s (firmware %s)" % (
                    self.sim_now(), t, "exited" if self.fw.proc.poll() is not None else "running"))
            time.sleep(0.01)

    def stop(self):
        if self.fw:
            self.fw.stop()
        if self._sock:
            try:
                self._sock.close()
            except OSError:
                pass
        if self._server:
            self._server.join(5.0)
        if self.chain:
            self.chain.stop()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def _periodic(ins):
    return [i for i in ins if i["instruction"] in ("sync_read", "fast_sync_read") and i["address"] == FEEDBACK_FIRST]


def analyse(chain, t0, t1, baud, rdt_us=0.0, read="fast", servos=4):
    """The exchanges in [t0, t1] of simulated time from the chain's record.
    limit_hz: the bus limit of this read from the Protocol 2.0 packet layouts
    and the servo count (bench.bus_limit_hz), independent of what the
    firmware sent; wire_limit_hz: the same from the bytes the record shows."""
    import bench  # tools/bench.py (imported here: bench imports this module)
    ins = list(chain.record.instructions)
    reps = [r for r in chain.record.replies if r["fate"] == "sent"]
    reads = [i for i in _periodic(ins) if t0 <= i["t_wire"] <= t1]
    if len(reads) < 3:
        raise AssertionError("%d periodic reads in [%.3f, %.3f] s of simulated time" % (len(reads), t0, t1))
    lo, hi = reads[0]["t_wire"], reads[-1]["t_wire"]
    n = len(reads) - 1
    b_out = sum(len(i["raw"]) // 2 for i in ins if lo <= i["t_wire"] < hi)
    b_in = sum(len(r["raw"]) // 2 for r in reps if lo <= r["t_wire"] < hi)
    replies = sum(1 for r in reps if lo <= r["t_wire"] < hi)
    writes = [i for i in ins if i["instruction"] == "sync_write" and i["address"] == GOAL_POSITION
              and lo <= i["t_wire"] < hi]
    per_cycle_s = 10.0 * (b_out + b_in) / n / baud + replies / float(n) * rdt_us * 1e-6
    # one exchange: first bit of the goal write to the last bit of the last
    # reply before the next goal write
    all_writes = sorted(i["t_wire"] for i in ins if i["instruction"] == "sync_write" and i["address"] == GOAL_POSITION)
    spans = []
    for w in writes:
        start = w["t_wire"] - len(w["raw"]) // 2 * 10.0 / baud
        nxt = [t for t in all_writes if t > w["t_wire"]]
        if not nxt:
            continue
        after = [r["t_wire"] for r in reps if w["t_wire"] < r["t_wire"] < nxt[0]]
        if after:
            spans.append(max(after) - start)
    return {
        # the record's times are floats of simulated seconds exact to the ns:
        # 1000.0 Hz must not read as 999.9999
        "reads": n + 1, "achieved_hz": round(n / (hi - lo), 3),
        "limit_hz": bench.bus_limit_hz(baud, read, servos=servos, rdt_us=rdt_us), "wire_limit_hz": 1.0 / per_cycle_s,
        "gaps_s": [b["t_wire"] - a["t_wire"] for a, b in zip(reads, reads[1:])],
        "bytes_out": b_out / float(n), "bytes_in": b_in / float(n), "replies_per_cycle": replies / float(n),
        "writes_per_cycle": len(writes) / float(n), "exchange_s": spans,
        "kinds": sorted(set(i["instruction"] for i in reads)),
    }


def measure(workdir, baud=1000000, read="fast", window_s=1.0, settle_s=0.2, control_hz=1000, timeout=120.0, **kw):
    """One run on the simulated-clock rig: a swing trajectory, its exchange
    rate over window_s of simulated time against the bus limit."""
    if os.path.isdir(workdir):
        shutil.rmtree(workdir)
    os.makedirs(workdir)
    r = SimRig(workdir, baud=baud, read=read, control_hz=control_hz, **kw)
    wall0 = time.monotonic()
    try:
        r.start()
        link = r.link()
        st = link.command("status", timeout=20)
        line0 = st.data[0] if st.data else ""
        from perseus import trajectory as trj
        from loop_util import fixture_torque_lines
        traj = swing(int((settle_s + window_s + 1.0) * 1000) + 2000)
        link.upload("SIMRATE", trj.write_ptrj(traj, comments=["simclock rig"] + fixture_torque_lines(traj)).encode(),
                    timeout=60)
        n0 = len(r.chain.record.instructions)
        link.command("run SIMRATE smooth", timeout=20)
        # the run's first goal write, in simulated time
        end = time.monotonic() + timeout
        first = None
        while first is None:
            for i in r.chain.record.instructions[n0:]:
                if i["instruction"] == "sync_write" and i["address"] == GOAL_POSITION:
                    first = i["t_wire"]
                    break
            if first is None:
                if time.monotonic() > end:
                    raise AssertionError("no goal write after `run`")
                time.sleep(0.01)
        t0 = first + settle_s
        t1 = t0 + window_s
        r.wait_sim(t1 + 0.01, timeout)
        st = link.command("status", timeout=20)
        fields = {}
        for line in st.data:
            for word in line.split():
                if "=" in word:
                    k, v = word.split("=", 1)
                    fields.setdefault(k, v)
        link.command("stop", timeout=20)
        link.close()
        res = analyse(r.chain, t0, t1, baud, read=read, servos=len(r.ids))
        res.update({"baud": baud, "read": read, "rate_hz": int(fields.get("rate_hz", 0)), "status": line0,
                    "busy_cycles": int(fields.get("busy_cycles", 0)), "wall_s": time.monotonic() - wall0,
                    "sim_s": r.sim_now() - r.start_us * 1e-6, "cycle_us": r.cycle_us, "pre_us": r.pre_us, "latency_us": r.latency_us,
                    "turnaround_ns": r.turnaround_ns, "collisions": len(r.chain.record.collisions),
                    "goal_writes": [i for i in r.chain.record.instructions if i["instruction"] == "sync_write"
                                    and i["address"] == GOAL_POSITION and t0 <= i["t_wire"] <= t1]})
        return res
    finally:
        r.stop()


def main(argv=None):
    p = argparse.ArgumentParser(description="exchange rate on the simulated-clock rig")
    p.add_argument("--baud", type=int, default=1000000)
    p.add_argument("--read", choices=("fast", "sync"), default="fast")
    p.add_argument("--window", type=float, default=1.0, help="simulated seconds measured")
    p.add_argument("--cycle-us", type=int, default=100, help="the cycle's CPU time in total")
    p.add_argument("--pre-us", type=int, default=None,
                   help="the part of it before the first byte (default: the virtual Due's, 39 fast / 63 sync)")
    p.add_argument("--latency-us", type=float, default=DEFAULT_SERVO_LATENCY_S * 1e6)
    p.add_argument("--turnaround-ns", type=int, default=1000)
    p.add_argument("--control-hz", type=int, default=1000)
    a = p.parse_args(argv)
    work = tempfile.mkdtemp(prefix="simclock_")
    try:
        res = measure(os.path.join(work, "run"), baud=a.baud, read=a.read, window_s=a.window,
                      control_hz=a.control_hz, cycle_us=a.cycle_us, pre_us=a.pre_us, latency_us=a.latency_us,
                      turnaround_ns=a.turnaround_ns)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("%s at %d baud: achieved %.1f Hz, bus limit %.1f Hz, ratio %.3f; firmware rate %d Hz, %.1f+%.1f B/cycle, "
          "exchange %.1f us, %d busy cycles; %.2f s simulated in %.1f s wall" % (
              "/".join(res["kinds"]), a.baud, res["achieved_hz"], res["limit_hz"],
              res["achieved_hz"] / res["limit_hz"], res["rate_hz"], res["bytes_out"], res["bytes_in"],
              1e6 * (sorted(res["exchange_s"])[len(res["exchange_s"]) // 2] if res["exchange_s"] else 0),
              res["busy_cycles"], res["sim_s"], res["wall_s"]))
    return 0


if __name__ == "__main__":
    from perseus.stopsignals import stop_on_signals
    stop_on_signals()   # killed: the rig's finally stops its firmware and emulator
    sys.exit(main())


def bench_simrate(work, Row, bauds=(1000000, 3000000), reads=("sync", "fast"), window_s=1.0, control_hz=1000):
    """`make bench` rows (tools/bench.py, part simrate): the exchange
    rate each baud and read kind achieves on the simulated-clock rig against
    its target, 0.9 x the bus limit or the rate asked (1 kHz) where the bus
    carries more. The bus limit is the wire time alone (bytes x 10 / baud,
    RDT 0) of the packet layouts and the servo count (bench.bus_limit_hz), as
    in the busread rows, not of the bytes the firmware sent; the ratio is
    achieved / bus limit."""
    rows = []
    for baud in bauds:
        for read in reads:
            res = measure(os.path.join(work, "simrate_%d_%s" % (baud, read)), baud=baud, read=read,
                          window_s=window_s, control_hz=control_hz)
            lim = res["limit_hz"]
            target = min(0.9 * lim, float(control_hz))
            spans = sorted(res["exchange_s"])
            label = "%g M" % (baud / 1e6) if baud >= 1000000 else "%d" % baud
            note = ("simulated clock; target %s; bus limit %.0f Hz (packet layouts; %.0f Hz at the bytes on the wire), "
                    "ratio %.3f of it; firmware rate %d Hz, "
                    "%d busy cycles; %.0f+%.0f B/cycle, exchange %.1f us (wire + 4 x %.0f us servo latency), "
                    "cycle CPU %d us, %d of it before the first byte, turnaround %d ns; %.1f s simulated in %.0f s" % (
                        "0.9 x bus limit" if target < control_hz else "the %d Hz asked (the bus carries more)"
                        % control_hz, lim, res["wire_limit_hz"], res["achieved_hz"] / lim, res["rate_hz"], res["busy_cycles"],
                        res["bytes_out"], res["bytes_in"], 1e6 * spans[len(spans) // 2] if spans else 0,
                        res["latency_us"], res["cycle_us"], res["pre_us"], res["turnaround_ns"], res["sim_s"], res["wall_s"]))
            kind = "Sync Read" if read == "sync" else "Fast Sync Read"
            rows.append(Row("exchange rate @ %s baud, %s (simulated clock)" % (label, kind), res["achieved_hz"],
                            "Hz", target, "min", note, "%.0f", ratio=res["achieved_hz"] / lim))
    return rows
