"""The emulated chain in simulated time: the protocol oracle of the
simulated-clock rig (tests_hil_sim/simclock_rig.py, perseus-native --sim-bus).

The same Chain (chain.py: dispatch, actuators, Fast Sync Read, record) with
its real-time wire replaced by a lock-step one: the firmware sends each
transmission with the simulated time its first bit is on the line; the
chain takes the bytes at that time (10 bit times each at the line baud),
processes each instruction when its last byte has arrived, puts its replies
on the line after Return Delay Time plus the servo's own reply latency
(Actuator.latency_s), and the packets go back with the time their first bit
is on the line. Nothing here looks at the host's clock: the record's t and
t_wire are simulated seconds.

Wire protocol (one text line each, times in integer nanoseconds):
  firmware -> chain   T <start_ns> <baud> <hex bytes>
  chain -> firmware   R <n>, then n lines P <start_ns> <baud> <hex bytes>
"""

import heapq

from .chain import Chain

# The servo's own reply latency with Return Delay Time 0: the time from the
# stop bit of the instruction to the start bit of its status packet beyond
# RDT x 2 us. Published measurements: 18 us (Ping) and 22 us (Read) on an
# AX-12 at RDT 0 (Xevelabs, "USB2AX: Dynamixel protocol notes", Timing);
# "something like 20 us" on AX-12A at 1 Mbps, RDT 0 (ROBOTIS-GIT/DynamixelSDK
# issue #2). ROBOTIS publish none for the X series; 20 us is used for every
# status packet and every Fast Sync Read section (a parameter).
DEFAULT_SERVO_LATENCY_S = 20e-6


class SimClock(object):
    """The actuators' clock: simulated seconds, moved only by the wire."""

    rate = 0.0

    def __init__(self, start):
        self.t = float(start)

    def now(self):
        return self.t

    def advance_to(self, t):
        if t > self.t:
            self.t = t


class SimChain(Chain):
    """Chain whose wire is the lock-step link (no thread, no real time)."""

    def __init__(self, start_s=1.0, servo_latency_s=DEFAULT_SERVO_LATENCY_S, **kw):
        self._tx_baud = None
        self._out = []
        kw.setdefault("sample_rate", 200.0)
        super(SimChain, self).__init__(bus_timing=True, check_baud=True, clock=SimClock(start_s), **kw)
        self.servo_latency_s = float(servo_latency_s)
        for a in self.actuators:
            a.latency_s = self.servo_latency_s
        self.transmissions = 0

    # ---- the lock-step wire ---------------------------------------------------------
    def transmit(self, start_s, baud, data):
        """The firmware put data on the line from start_s at baud: every packet
        the chain answers with, as [(start_s, baud, bytes)] in wire order."""
        with self.lock:
            self.transmissions += 1
            self.clock.advance_to(start_s)
            self._tx_baud = baud
            self._out = []
            self._on_bytes(bytes(data), start_s)
            # everything the bytes set off, in time order (an instruction is
            # processed when its last byte is in, its replies follow)
            while self._queue:
                due, _, fn = heapq.heappop(self._queue)
                self.clock.advance_to(due)
                fn()
            self._advance(self.clock.now())
            return list(self._out)

    def serve(self, rfile, wfile):
        """Answer transmissions on a line stream until it closes."""
        for line in rfile:
            parts = line.split()
            if len(parts) != 4 or parts[0] != b"T":
                self._event("sim_link", None, "bad request line %r" % line[:80])
                wfile.write(b"R 0\n")
                wfile.flush()
                continue
            out = self.transmit(int(parts[1]) * 1e-9, int(parts[2]), bytes.fromhex(parts[3].decode()))
            lines = [b"R %d\n" % len(out)]
            for start, baud, pkt in out:
                lines.append(b"P %d %d %s\n" % (int(round(start * 1e9)), baud, pkt.hex().encode()))
            wfile.write(b"".join(lines))
            wfile.flush()

    # ---- Chain's real-time parts, in simulated time -----------------------------------
    def _run(self):
        return  # no serving thread: transmit() is the wire

    def _line_baud(self):
        return self._tx_baud

    def _event(self, kind, dxl_id, detail, t_wire=None):
        self.record.events.append({
            "t": self.clock.now(), "t_wire": t_wire if t_wire is not None else self.clock.now(),
            "kind": kind, "id": dxl_id, "detail": detail})

    def _schedule_reply(self, due, a, err, params, pkt, fate):
        baud = a.baud

        def deliver():
            self.record.replies.append({
                "t": self.clock.now(), "t_wire": due, "t_sent": due, "id": a.active_id,
                "error": err, "params": bytes(params).hex(), "raw": pkt.hex(), "fate": fate})
            if fate != "dropped":
                self._out.append((due - len(pkt) * 10.0 / baud, baud, bytes(pkt)))
            self._after_reply(a)
        self._schedule(due, deliver)
