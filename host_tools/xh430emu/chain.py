"""The emulated RS-485 chain: a pseudo-terminal, one half-duplex wire, and the
actuators on it.

One thread serves the pty master. Bytes the controller writes to the slave
are given wire times (10 bit times each at the line baud), cut into packets,
and each instruction is processed when its last byte would have arrived;
replies leave Return Delay Time later and are written to the pty when their
last byte would have arrived. See tests_hil_sim/conftest.py for the handle API.
"""

import fcntl
import heapq
import os
import select
import struct
import termios
import threading
import time
import tty

from . import control_table as ct
from . import faults as fl
from . import protocol as pr
from . import fast_sync
from .actuator import Actuator, WriteRefused
from .clock import MonotonicClock
from .record import Record, Sample

TCGETS2 = 0x802C542A       # Linux termios2 ioctl (x86, arm, aarch64)
BOTHER = 0o010000
SENTINEL_SPEED = 38400     # what the slave is left at; no Dynamixel rate, means "not set"
IDLE_TIMEOUT_S = 0.010     # a partial packet is dropped after this long with no byte
_TERMIOS_SPEEDS = {getattr(termios, "B%d" % b): b for b in (
    9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
    1000000, 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000)
    if hasattr(termios, "B%d" % b)}

READ_LEVEL = (pr.READ, pr.SYNC_READ, pr.BULK_READ, pr.FAST_SYNC_READ, pr.FAST_BULK_READ)


class ChainError(Exception):
    pass


def decode_instruction(pkt):
    """A readable summary of an instruction: dict with address/length/values/ids."""
    p = pkt.params
    d = {"address": None, "length": None, "values": None, "ids": []}
    inst = pkt.inst
    try:
        if inst in (pr.READ,) and len(p) >= 4:
            d["address"] = p[0] | p[1] << 8
            d["length"] = p[2] | p[3] << 8
        elif inst in (pr.WRITE, pr.REG_WRITE) and len(p) >= 2:
            d["address"] = p[0] | p[1] << 8
            d["length"] = len(p) - 2
            d["values"] = {str(pkt.id): _value(p[2:])}
        elif inst in (pr.SYNC_READ, pr.FAST_SYNC_READ) and len(p) >= 4:
            d["address"] = p[0] | p[1] << 8
            d["length"] = p[2] | p[3] << 8
            d["ids"] = list(p[4:])
        elif inst == pr.SYNC_WRITE and len(p) >= 4:
            d["address"] = p[0] | p[1] << 8
            n = p[2] | p[3] << 8
            d["length"] = n
            vals = {}
            i = 4
            while n and i + 1 + n <= len(p):
                vals[str(p[i])] = _value(p[i + 1:i + 1 + n])
                d["ids"].append(p[i])
                i += 1 + n
            d["values"] = vals
        elif inst in (pr.BULK_READ, pr.FAST_BULK_READ):
            vals = {}
            for i in range(0, len(p) - 4, 5):
                d["ids"].append(p[i])
                vals[str(p[i])] = "%d+%d" % (p[i + 1] | p[i + 2] << 8, p[i + 3] | p[i + 4] << 8)
            d["values"] = vals
        elif inst == pr.BULK_WRITE:
            vals = {}
            i = 0
            while i + 5 <= len(p):
                n = p[i + 3] | p[i + 4] << 8
                addr = p[i + 1] | p[i + 2] << 8
                d["ids"].append(p[i])
                vals[str(p[i])] = "%d=%s" % (addr, _value(p[i + 5:i + 5 + n]))
                i += 5 + n
            d["values"] = vals
    except IndexError:
        pass
    return d


def _value(b):
    """Little-endian integer for 1, 2 or 4 bytes, else hex."""
    b = bytes(b)
    if len(b) in (1, 2, 4):
        v = int.from_bytes(b, "little", signed=len(b) == 4)
        return v
    return b.hex()


class ActuatorHandle(object):
    """Test access to one actuator: registers by name, position, faults."""

    def __init__(self, chain, act):
        self._chain = chain
        self._act = act

    @property
    def id(self):
        return self._act.active_id

    def read(self, name):
        """Register value by name ('present_position') or address, signed where the table says."""
        with self._chain.lock:
            t = self._chain.now()
            self._chain._advance(t)
            return self._act.value(name, t)

    def write(self, name, value, force=False):
        """Write a register like a Write instruction would (raises WriteRefused with
        .error on an access/range/limit error); force=True bypasses the checks."""
        with self._chain.lock:
            t = self._chain.now()
            self._chain._advance(t)
            self._act.set_value(name, value, t, force=force)

    def table(self):
        """Every named register -> value."""
        with self._chain.lock:
            t = self._chain.now()
            self._chain._advance(t)
            self._act.refresh(t)
            return {e.name: self._act.value(e.name, t) for e in ct.ENTRIES}

    @property
    def position(self):
        return self.read("present_position")

    @property
    def velocity(self):
        return self.read("present_velocity")

    @property
    def goal(self):
        return self.read("goal_position")

    @property
    def moving(self):
        return self.read("moving")

    @property
    def torque(self):
        return self.read("torque_enable")

    def set_position(self, counts):
        """Move the horn by hand (torque must be off, as on the real part)."""
        with self._chain.lock:
            t = self._chain.now()
            if self._act.torque:
                raise WriteRefused(pr.ERR_ACCESS, "torque is on: the horn cannot be moved by hand")
            self._act.pos_reset(float(counts), t)

    def __getitem__(self, name):
        return self.read(name)

    def __setitem__(self, name, value):
        self.write(name, value)


class Chain(object):
    """An emulated chain of XH430-W210-R actuators on a pseudo-terminal."""

    def __init__(self, ids=(1, 2, 3, 4), baud=57600, bus_timing=True, check_baud=True,
                 clock=None, sample_rate=200.0, link=None, return_delay=None,
                 positions=None, faults=(), record=None):
        ids = tuple(int(i) for i in ids)
        if not ids or len(set(ids)) != len(ids) or any(not 0 <= i <= 252 for i in ids):
            raise ChainError("ids must be distinct numbers 0..252, got %r" % (ids,))
        if baud not in ct.BAUD_CODES:
            raise ChainError("baud %r is not an XH430 rate (%s)" % (
                baud, ", ".join(str(b) for b in sorted(ct.BAUD_CODES))))
        if sample_rate is not None and sample_rate < 0:
            raise ChainError("sample_rate must be >= 0")
        self.clock = clock or MonotonicClock()
        self.bus_timing = bool(bus_timing)
        self.check_baud = bool(check_baud)
        self.sample_rate = float(sample_rate or 0.0)
        self.record = record if record is not None else Record()
        self.lock = threading.RLock()
        t = self.clock.now()
        self.actuators = []
        for i in ids:
            a = Actuator(i, ct.BAUD_CODES[baud], t, self._event)
            if return_delay is not None:
                a.mem[9] = int(return_delay)
            if positions and i in positions:
                a.pos_reset(float(positions[i]), t)
            self.actuators.append(a)
        self._next_sample_t = t
        # the pty; the slave stays open here so a client closing it never gives EIO
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.device = os.ttyname(self._slave)
        for fd in (self._master,):
            fl_ = fcntl.fcntl(fd, fcntl.F_GETFL)
            fcntl.fcntl(fd, fcntl.F_SETFL, fl_ | os.O_NONBLOCK)
        self.link = None
        if link:
            try:
                self._make_link(link)
            except (ChainError, OSError) as exc:
                os.close(self._master)
                os.close(self._slave)
                raise ChainError(str(exc))
        self._wake_r, self._wake_w = os.pipe()
        self.parser = pr.StreamParser()
        self._chunks = []            # (first_stream_index, wire_start, byte_time, baud)
        self._rx_index = 0
        self._last_rx_real = 0.0
        self._master_busy_until = 0.0
        self._wire_free = 0.0
        self._reply_windows = []     # (start, end, id) of recent replies
        self._fast = None            # (params, sections) of a Fast Sync Read being answered
        self._queue = []             # (due_real, seq, fn)
        self._seq = 0
        self._stopping = False
        self._stopped = False
        self.errors = []             # exceptions the loop survived (should stay empty)
        for spec in faults:
            self.fault(spec)
        if hasattr(self.clock, "subscribe"):
            self.clock.subscribe(self._on_clock)
        self._thread = threading.Thread(target=self._run, name="xh430-emulator", daemon=True)
        self._thread.start()

    # ---- public API -------------------------------------------------------------
    @property
    def ids(self):
        return tuple(a.active_id for a in self.actuators)

    def now(self):
        return self.clock.now()

    def actuator(self, dxl_id):
        """Handle of the actuator that has this ID now."""
        for a in self.actuators:
            if a.active_id == dxl_id:
                return ActuatorHandle(self, a)
        raise KeyError("no actuator with id %d on the chain (ids %s)" % (dxl_id, self.ids))

    def _act(self, dxl_id):
        for a in self.actuators:
            if a.active_id == dxl_id:
                return a
        raise KeyError("no actuator with id %d on the chain (ids %s)" % (dxl_id, self.ids))

    def drop_replies(self, dxl_id, count=1):
        """The next `count` replies of dxl_id are lost on the wire."""
        with self.lock:
            self._act(dxl_id).drop_next += int(count)
            self._event("fault", dxl_id, "drop next %d replies" % count)

    def corrupt_replies(self, dxl_id, count=1):
        """The next `count` replies of dxl_id arrive with a wrong CRC."""
        with self.lock:
            self._act(dxl_id).corrupt_next += int(count)
            self._event("fault", dxl_id, "corrupt next %d replies" % count)

    def set_latency(self, dxl_id, seconds):
        """Extra delay before every reply of dxl_id (0 = none)."""
        with self.lock:
            self._act(dxl_id).latency_s = float(seconds)
            self._event("fault", dxl_id, "latency %.3f ms" % (seconds * 1e3))

    def raise_hardware_error(self, dxl_id, kind):
        """Latch a hardware error: input_voltage, overheating, encoder, electrical_shock, overload."""
        with self.lock:
            t = self.now()
            self._advance(t)
            self._act(dxl_id).raise_error(kind, t)

    def set_firmware(self, dxl_id, version):
        """Firmware Version (address 6) dxl_id reports; below 45 it has no Fast Sync Read."""
        with self.lock:
            self._act(dxl_id).mem[6] = int(version) & 0xFF
            self._event("fault", dxl_id, "firmware version %d" % version)

    def remove(self, dxl_id):
        """Unplug dxl_id: it hears and answers nothing until restore()."""
        with self.lock:
            self._act(dxl_id).on_bus = False
            self._event("fault", dxl_id, "removed from the bus")

    def restore(self, dxl_id):
        with self.lock:
            self._act(dxl_id).on_bus = True
            self._event("fault", dxl_id, "back on the bus")

    def block(self, dxl_id, position=None, overload_after=None):
        """Stall dxl_id's horn so it never reaches its goal; optionally raise an
        overload error after `overload_after` seconds of stall."""
        with self.lock:
            t = self.now()
            self._advance(t)
            self._act(dxl_id).block(t, position, overload_after)

    def unblock(self, dxl_id):
        with self.lock:
            t = self.now()
            self._advance(t)
            self._act(dxl_id).unblock(t)

    def fault(self, spec):
        """Apply a fault given as text (see faults.py), e.g. 'drop:2:3'."""
        f = fl.parse(spec)
        kind, dxl_id = f[0], f[1]
        if kind == "drop":
            self.drop_replies(dxl_id, f[2])
        elif kind == "corrupt":
            self.corrupt_replies(dxl_id, f[2])
        elif kind == "latency":
            self.set_latency(dxl_id, f[2] / 1000.0)
        elif kind == "hwerror":
            self.raise_hardware_error(dxl_id, f[2])
        elif kind == "remove":
            self.remove(dxl_id)
        elif kind == "restore":
            self.restore(dxl_id)
        elif kind == "block":
            self.block(dxl_id, f[2])
        elif kind == "unblock":
            self.unblock(dxl_id)
        elif kind == "firmware":
            self.set_firmware(dxl_id, f[2])

    def status(self):
        """A summary dict: device, ids, per-actuator state, record sizes."""
        with self.lock:
            t = self.now()
            self._advance(t)
            acts = []
            for a in self.actuators:
                a.refresh(t)
                acts.append({
                    "id": a.active_id, "baud": a.baud, "on_bus": a.on_bus,
                    "torque": a.mem[64], "goal_position": a._get("goal_position"),
                    "present_position": a._get("present_position"),
                    "present_velocity": a._get("present_velocity"),
                    "moving": a.mem[122], "hardware_error_status": a.hw_error,
                    "bus_watchdog": a._get("bus_watchdog"), "blocked": a.block_pos is not None,
                })
            return {
                "device": self.device, "link": self.link, "t": t, "ids": list(self.ids),
                "line_baud": self._line_baud(), "actuators": acts,
                "instructions": len(self.record.instructions),
                "replies": len(self.record.replies), "events": len(self.record.events),
                "samples": len(self.record.samples),
                "collisions": len(self.record.collisions), "errors": list(self.errors),
            }

    def wait_idle(self, timeout=1.0, quiet=0.002):
        """Wait (real time) until nothing is queued, parsed or unread on the pty
        for `quiet` seconds in a row. Bytes still inside the kernel's pty
        buffers cannot be seen, hence the quiet period; a round trip (e.g. a
        ping) after a broadcast is the exact barrier."""
        end = time.monotonic() + timeout
        since = None
        while time.monotonic() < end:
            with self.lock:
                idle = not self._queue and not self.parser.pending() and not self._input_waiting()
            now = time.monotonic()
            if idle:
                since = now if since is None else since
                if now - since >= quiet:
                    return True
            else:
                since = None
            time.sleep(0.0005)
        return False

    def stop(self):
        """Stop serving, close the pty and remove the link (idempotent)."""
        if self._stopped:
            return
        self._stopping = True
        self._poke()
        self._thread.join(5.0)
        self._stopped = True
        with self.lock:
            self._advance(self.now())
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link and os.path.islink(self.link):
            try:
                if os.readlink(self.link) == self.device:
                    os.unlink(self.link)
            except OSError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    # ---- internals ----------------------------------------------------------------
    def _make_link(self, link):
        link = os.path.abspath(link)
        if os.path.islink(link):
            os.unlink(link)
        elif os.path.exists(link):
            raise ChainError("--link %s exists and is not a symlink; not replacing it" % link)
        d = os.path.dirname(link)
        if not os.path.isdir(d):
            raise ChainError("--link %s: directory %s does not exist" % (link, d))
        os.symlink(self.device, link)
        self.link = link

    def _on_clock(self, phase):
        """A manual clock moves: settle the wire before, catch up after."""
        if self._stopped or threading.current_thread() is self._thread:
            return
        if phase == "before":
            self.wait_idle(0.5)
        else:
            with self.lock:
                self._advance(self.now())

    def _input_waiting(self):
        try:
            return bool(select.select([self._master], [], [], 0)[0])
        except (OSError, ValueError):
            return False

    def _poke(self):
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def _event(self, kind, dxl_id, detail, t_wire=None):
        self.record.events.append({
            "t": self.clock.now(), "t_wire": t_wire if t_wire is not None else time.monotonic(),
            "kind": kind, "id": dxl_id, "detail": detail})

    def _line_baud(self):
        """Line speed the controller set on the pty, or None if unknown."""
        try:
            buf = bytearray(44)
            fcntl.ioctl(self._slave, TCGETS2, buf)
            speed = struct.unpack_from("I", buf, 40)[0]
        except (OSError, IOError, ValueError):
            try:
                attrs = termios.tcgetattr(self._slave)
                speed = _TERMIOS_SPEEDS.get(attrs[5], 0)
            except (termios.error, OSError):
                return None
        if speed in (0, SENTINEL_SPEED):
            return None
        return speed

    def _default_baud(self):
        return min(a.baud for a in self.actuators)

    def _schedule(self, due, fn):
        self._seq += 1
        heapq.heappush(self._queue, (due, self._seq, fn))

    def _run(self):
        while not self._stopping:
            try:
                self._loop_once()
            except Exception as exc:  # the emulator must not die; record and go on
                import traceback
                self.errors.append(traceback.format_exc())
                self._event("internal_error", None, repr(exc))
                time.sleep(0.001)

    def _loop_once(self):
        now = time.monotonic()
        timeout = 0.002
        with self.lock:
            if self._queue:
                timeout = max(0.0, min(timeout, self._queue[0][0] - now))
        try:
            r, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
        except (OSError, ValueError):
            return
        if self._wake_r in r:
            try:
                os.read(self._wake_r, 4096)
            except OSError:
                pass
        if self._master in r:
            try:
                data = os.read(self._master, 65536)
            except (BlockingIOError, InterruptedError):
                data = b""
            except OSError:
                data = b""
            if data:
                self._on_bytes(data, time.monotonic())
        with self.lock:
            now = time.monotonic()
            while self._queue and self._queue[0][0] <= now:
                _, _, fn = heapq.heappop(self._queue)
                fn()
            if self.parser.pending() and now - self._last_rx_real > IDLE_TIMEOUT_S:
                self._handle_parse_events(self.parser.expire())
            self._advance(self.clock.now())

    def _on_bytes(self, data, t_read):
        with self.lock:
            line = self._line_baud() if self.check_baud else None
            wire_baud = line or self._default_baud()
            byte_time = 10.0 / wire_baud
            start = max(t_read, self._master_busy_until) if self.bus_timing else t_read
            end = start + len(data) * byte_time
            self._master_busy_until = end
            self._last_rx_real = t_read
            self._chunks.append((self._rx_index, start, byte_time, line))
            self._rx_index += len(data)
            if len(self._chunks) > 256:
                del self._chunks[:128]
            if self.bus_timing:
                for (rs, re_, rid) in self._reply_windows:
                    if start < re_ and end > rs:
                        self._event("collision", rid, "controller sent %d bytes during reply of id %d"
                                    % (len(data), rid), t_read)
                        break
                self._reply_windows = [w for w in self._reply_windows if w[1] > t_read - 1.0]
            self._handle_parse_events(self.parser.feed(data))

    def _wire_time_of(self, stream_end):
        """(wire time of the byte before stream_end, set of bauds of the bytes)."""
        t = time.monotonic()
        for first, start, bt, _ in reversed(self._chunks):
            if first < stream_end:
                t = start + (stream_end - first) * bt
                break
        return t

    def _bauds_of(self, stream_begin, stream_end):
        bauds = set()
        chunks = self._chunks
        for k, (first, start, bt, baud) in enumerate(chunks):
            nxt = chunks[k + 1][0] if k + 1 < len(chunks) else self._rx_index
            if first < stream_end and nxt > stream_begin:
                bauds.add(baud)
        return bauds

    def _handle_parse_events(self, events):
        for kind, obj, stream_end in events:
            if kind == "garbage":
                self._event("garbage", None, obj[:64].hex() + ("..." if len(obj) > 64 else ""))
                continue
            t_done = self._wire_time_of(stream_end)
            bauds = self._bauds_of(stream_end - len(obj.raw), stream_end)
            line = bauds.pop() if len(bauds) == 1 else "mixed"
            if self.bus_timing:
                self._schedule(t_done, lambda p=obj, b=line, td=t_done: self._process(p, b, td))
            else:
                self._process(obj, line, t_done)

    # ---- time ---------------------------------------------------------------------
    def _advance(self, t):
        """Bring every actuator (and the fixed-rate samples) up to time t."""
        if self.sample_rate > 0:
            step = 1.0 / self.sample_rate
            n = 0
            while self._next_sample_t <= t and n < 200000:
                ts = self._next_sample_t
                for a in self.actuators:
                    a.advance(ts)
                    self.record.samples.append(Sample(a.sample(ts, "tick")))
                self._next_sample_t = ts + step
                n += 1
            if n >= 200000:
                self._next_sample_t = t + step  # a huge clock jump: skip ahead
        for a in self.actuators:
            a.advance(t)

    # ---- instruction processing ---------------------------------------------------
    def _process(self, pkt, line_baud, t_wire):
        t = self.clock.now()
        self._advance(t)
        name = pr.INSTRUCTION_NAMES.get(pkt.inst, "0x%02X" % (pkt.inst & 0xFF))
        heard, mismatched = [], []
        for a in self.actuators:
            if a.deaf(t):
                continue
            if line_baud is None or not self.check_baud:
                heard.append(a)
            elif line_baud == "mixed" or a.baud != line_baud:
                mismatched.append(a)
            else:
                heard.append(a)
        dec = decode_instruction(pkt) if pkt.crc_ok else {"address": None, "length": None,
                                                          "values": None, "ids": []}
        self.record.instructions.append({
            "t": t, "t_wire": t_wire, "baud": line_baud, "instruction": name, "id": pkt.id,
            "ids": dec["ids"], "address": dec["address"], "length": dec["length"],
            "values": dec["values"], "heard_by": [a.active_id for a in heard],
            "crc_ok": pkt.crc_ok, "raw": pkt.raw.hex()})
        for a in mismatched:
            if pkt.id in (a.active_id, pr.BROADCAST_ID) or a.active_id in dec["ids"]:
                self._event("baud_mismatch", a.active_id,
                            "%s at line %s baud, actuator at %d" % (name, line_baud, a.baud), t_wire)
        if not pkt.crc_ok:
            self._event("crc_error", pkt.id, "instruction with bad CRC: %s" % pkt.raw[:32].hex(), t_wire)
            if pkt.id != pr.BROADCAST_ID:
                for a in heard:
                    if a.active_id == pkt.id and self._may_reply(a, pkt.inst):
                        self._send_replies(t_wire, [(a, pr.ERR_CRC, b"")])
            return
        for a in heard:
            a.on_instruction(t)
        self._fast = None
        replies = self._dispatch(pkt, heard, t)
        if self._fast is not None:
            fast_sync.send(self, t_wire, *self._fast)
        for a in self.actuators:
            self.record.samples.append(Sample(a.sample(t, name)))
        if replies:
            self._send_replies(t_wire, replies)
        # actuators with no reply on the wire apply ID/baud changes at once
        replying = set(id(r[0]) for r in replies)
        for a in heard:
            if id(a) not in replying:
                self._after_reply(a)

    def _may_reply(self, a, inst, level=None):
        """Status Return Level rule; level = the SRL when the instruction arrived."""
        if level is None:
            level = a.status_return_level
        if inst == pr.PING:
            return True
        if inst in READ_LEVEL:
            return level >= 1
        return level >= 2

    def _dispatch(self, pkt, heard, t):
        """Run the instruction on the actuators that heard it; return the replies
        as [(actuator, error, params)] in wire order."""
        inst, p, bid = pkt.inst, pkt.params, pkt.id
        by_id = {}
        for a in heard:
            if a.protocol_ok():
                by_id.setdefault(a.active_id, a)
        target = by_id.get(bid)
        bcast = bid == pr.BROADCAST_ID
        out = []
        # the level in force when the instruction arrived decides (a write that
        # changes Status Return Level is still answered per the old level)
        levels = {id(a): a.status_return_level for a in heard}

        def reply(a, err, params=b""):
            if self._may_reply(a, inst, levels.get(id(a))):
                out.append((a, err | a.alert(), params))

        if not bcast and target is None:
            return out  # nobody with that ID heard it: silence
        if inst == pr.PING:
            if bcast:
                for i in sorted(by_id):
                    reply(by_id[i], *by_id[i].process_ping(t))
            else:
                reply(target, *target.process_ping(t))
        elif inst == pr.READ:
            if bcast:
                return out
            if len(p) != 4:
                reply(target, pr.ERR_DATA_LENGTH)
            else:
                err, data = target.read_bytes(p[0] | p[1] << 8, p[2] | p[3] << 8, t)
                reply(target, err, data)
        elif inst in (pr.WRITE, pr.REG_WRITE):
            acts = list(by_id.values()) if bcast else [target]
            for a in acts:
                if len(p) < 3:
                    err = pr.ERR_DATA_LENGTH
                    data = b""
                elif inst == pr.WRITE:
                    err, data = a.process_write(p[0] | p[1] << 8, p[2:], t)
                else:
                    err, data = a.process_reg_write(p[0] | p[1] << 8, p[2:], t)
                if not bcast:
                    reply(a, err, data)
        elif inst == pr.ACTION:
            if bcast:
                for a in by_id.values():
                    if a.registered is not None:
                        a.process_action(t)
            else:
                reply(target, *target.process_action(t))
        elif inst == pr.REBOOT:
            for a in (by_id.values() if bcast else [target]):
                err, data = a.process_reboot(t)
                if not bcast:
                    reply(a, err, data)
        elif inst == pr.FACTORY_RESET:
            if len(p) != 1:
                if not bcast:
                    reply(target, pr.ERR_DATA_LENGTH)
                return out
            if bcast and p[0] == 0xFF:
                self._event("ignored", None, "broadcast Factory Reset 0xFF is not executed")
                return out
            for a in (by_id.values() if bcast else [target]):
                err, data = a.process_factory_reset(p[0], t)
                if not bcast:
                    reply(a, err, data)
        elif inst == pr.CLEAR:
            for a in (by_id.values() if bcast else [target]):
                err, data = a.process_clear(p, t)
                if not bcast:
                    reply(a, err, data)
        elif inst in (pr.SYNC_READ, pr.SYNC_WRITE, pr.BULK_READ, pr.BULK_WRITE):
            if not bcast:
                reply(target, pr.ERR_INSTRUCTION)
                return out
            if inst == pr.SYNC_READ:
                if len(p) < 4:
                    self._event("malformed", None, "sync read with %d param bytes" % len(p))
                    return out
                addr, n = p[0] | p[1] << 8, p[2] | p[3] << 8
                for i in p[4:]:
                    a = by_id.get(i)
                    if a is not None:
                        reply(a, *a.read_bytes(addr, n, t))
            elif inst == pr.SYNC_WRITE:
                if len(p) < 5 or (p[2] | p[3] << 8) == 0 or (len(p) - 4) % (1 + (p[2] | p[3] << 8)):
                    self._event("malformed", None, "sync write params do not fit ADDR LEN (ID DATA)*: %s"
                                % bytes(p[:32]).hex())
                    return out
                addr, n = p[0] | p[1] << 8, p[2] | p[3] << 8
                for i in range(4, len(p), 1 + n):
                    a = by_id.get(p[i])
                    if a is not None:
                        a.process_write(addr, p[i + 1:i + 1 + n], t)
            elif inst == pr.BULK_READ:
                if len(p) == 0 or len(p) % 5:
                    self._event("malformed", None, "bulk read params not (ID ADDR LEN)*: %s" % bytes(p[:32]).hex())
                    return out
                for i in range(0, len(p), 5):
                    a = by_id.get(p[i])
                    if a is not None:
                        reply(a, *a.read_bytes(p[i + 1] | p[i + 2] << 8, p[i + 3] | p[i + 4] << 8, t))
            else:
                blocks = []
                i = 0
                while i + 5 <= len(p):
                    n = p[i + 3] | p[i + 4] << 8
                    if n == 0 or i + 5 + n > len(p):
                        break
                    blocks.append((p[i], p[i + 1] | p[i + 2] << 8, p[i + 5:i + 5 + n]))
                    i += 5 + n
                if i != len(p) or not blocks:
                    self._event("malformed", None, "bulk write params not (ID ADDR LEN DATA)*: %s"
                                % bytes(p[:32]).hex())
                    return out
                for dxl_id, addr, data in blocks:
                    a = by_id.get(dxl_id)
                    if a is not None:
                        a.process_write(addr, data, t)
        elif inst == pr.FAST_SYNC_READ:
            if not bcast:
                reply(target, pr.ERR_INSTRUCTION)
                return out
            if len(p) < 5:
                self._event("malformed", None, "fast sync read with %d param bytes" % len(p))
                return out
            self._fast = (p, fast_sync.answer(
                self, p, by_id, t, lambda a: self._may_reply(a, inst, levels.get(id(a)))))
        else:
            # Fast Bulk Read and unknown instructions
            if not bcast:
                reply(target, pr.ERR_INSTRUCTION)
            else:
                self._event("unsupported", None, "instruction 0x%02X" % (inst & 0xFF))
        return out

    def _send_replies(self, t_done, replies):
        """Put replies on the wire one after another, each after its actuator's RDT."""
        seen = set()
        chain_end = t_done
        for a, err, params in replies:
            if a.active_id in seen:
                self._event("collision", a.active_id, "two actuators answer with id %d" % a.active_id)
                continue
            seen.add(a.active_id)
            pkt = pr.build_status(a.active_id, err, params)
            fate = "sent"
            if a.drop_next > 0:
                a.drop_next -= 1
                fate = "dropped"
            elif a.corrupt_next > 0:
                a.corrupt_next -= 1
                pkt = pkt[:-2] + bytes([pkt[-2] ^ 0x5A, pkt[-1] ^ 0xA5])
                fate = "corrupted"
            if self.bus_timing:
                start = max(chain_end + a.rdt_s + a.latency_s, self._wire_free)
                end = start + len(pkt) * 10.0 / a.baud
                if fate != "dropped":
                    if self._master_busy_until > start:
                        self._event("collision", a.active_id,
                                    "reply of id %d starts while the controller is still sending" % a.active_id,
                                    start)
                        fate = "collided"
                    self._wire_free = end
                    self._reply_windows.append((start, end, a.active_id))
                    chain_end = end
            else:
                end = time.monotonic() + a.latency_s
            self._schedule_reply(end, a, err, params, pkt, fate)

    def _schedule_reply(self, due, a, err, params, pkt, fate):
        def deliver():
            # recorded before it is written: a client that has read the reply
            # must find it in the record already
            self.record.replies.append({
                "t": self.clock.now(), "t_wire": due, "t_sent": time.monotonic(), "id": a.active_id,
                "error": err, "params": bytes(params).hex(), "raw": pkt.hex(), "fate": fate})
            if fate != "dropped":
                try:
                    os.write(self._master, pkt)
                except OSError as exc:
                    self._event("write_error", a.active_id, repr(exc))
            self._after_reply(a)
        if due <= time.monotonic() and not self.bus_timing:
            deliver()
        else:
            self._schedule(due, deliver)

    def _after_reply(self, a):
        hooks, a.after_reply = a.after_reply, []
        for fn in hooks:
            fn()


def _protocol_ok(self):
    """Protocol Type 2 (the only protocol emulated); 1 makes it deaf to 2.0."""
    return self.mem[13] == 2


Actuator.protocol_ok = _protocol_ok
