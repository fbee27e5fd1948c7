"""Fixtures for the emulated XH430-W210-R chain.

Handle API (the same for `emulator` and `emulator_process`)
-----------------------------------------------------------
    chain = emulator(ids=(1, 2, 3, 4), baud=1000000, bus_timing=True,
                     check_baud=True, clock=None, sample_rate=200.0,
                     return_delay=None, positions=None, faults=())
    chain.device                 pty slave path to open (e.g. /dev/pts/7)
    chain.ids                    ids as the actuators have them now
    chain.actuator(id)           handle of one actuator:
        .read(name) / [name]     register by name ('present_position') or
                                 address; signed as in the control table
        .write(name, v) / [name]=v   like a Write instruction: raises
                                 xh430emu.WriteRefused (.error = status error
                                 code) on access / range / limit errors;
                                 .write(name, v, force=True) skips the checks
        .table()                 {name: value} of every register
        .position .velocity .goal .moving .torque   shortcuts
        .set_position(counts)    move the horn by hand (torque off only)
    chain.drop_replies(id, k=1)      lose the next k replies of id
    chain.corrupt_replies(id, k=1)   next k replies of id get a bad CRC
    chain.set_latency(id, seconds)   extra delay before each reply of id
    chain.raise_hardware_error(id, kind)   kind: input_voltage, overheating,
                                 encoder, electrical_shock, overload (a kind in
                                 Shutdown (63) switches torque off; the alert
                                 bit is set in every reply until Reboot)
    chain.remove(id) / chain.restore(id)     unplug / plug back in
    chain.block(id, position=None, overload_after=None)   stalled horn: it
                                 stays put and never reaches its goal;
                                 optional overload error after N s of stall
    chain.unblock(id)
    chain.fault('drop:2:3')      the same faults as text (xh430emu/faults.py)
    chain.status()               summary dict
    chain.record                 see below (for emulator_process: a snapshot
                                 fetched when the attribute is read)
    chain.stop()                 stop (the fixture also stops at teardown);
                                 emulator_process's stop() SIGINTs the
                                 process and returns its exit code
  In-process only: chain.clock (inject ScaledClock(rate) or ManualClock() via
  clock=...; ManualClock.advance(dt) moves actuator time), chain.wait_idle().

Record (xh430emu/record.py)
---------------------------
    record.instructions  [dict(t, t_wire, baud, instruction, id, ids, address,
                          length, values, heard_by, crc_ok, raw)]
    record.replies       [dict(t, t_wire, t_sent, id, error, params, raw, fate)]
                          (t_wire = modelled end of the reply on the wire,
                          t_sent = when it was written to the pty)
    record.events        [dict(t, t_wire, kind, id, detail)]; kinds: collision,
                          baud_mismatch, crc_error, garbage, malformed,
                          bus_watchdog, hardware_error, fault, write_refused,
                          rebooted, unsupported, ignored
    record.samples       [Sample(t, id, goal_position, present_position,
                          present_velocity, moving, torque_enable, cause)],
                          at every instruction and at sample_rate Hz
    record.samples_for(id), record.events_of(kind), record.collisions,
    record.instructions_named('sync_write'), record.write_csv('x.csv'), clear()
  t is the actuator clock (time.monotonic() by default, the firmware's
  CLOCK_MONOTONIC); t_wire is real time.monotonic() on the wire.

Subprocess
----------
    chain = emulator_process(ids=..., baud=..., bus_timing=..., faults=(...),
                             record_path=None, return_delay=None, clock_rate=None)
  runs the emulator (python -m xh430emu) with --link and --control in tmp_path
  and returns a RemoteChain with the API above (chain.link, chain.proc too).

SDK helper
----------
    port, packet = sdk_port(chain, baud=1000000)   opened dynamixel_sdk
  PortHandler + Protocol 2.0 PacketHandler, closed at teardown. The SDK waits
  for a status packet 2 x 16 ms (its USB latency timer) + 2 ms + the reply's
  wire time; here REPLY_WAIT_MS (1 s) instead, for loaded machines (a read
  that is answered returns as soon as the reply is in). A check that no reply
  comes waits the whole window, so it runs inside
      with port.silence():      SILENCE_WAIT_MS (100 ms)
  and, when part of the reply does come (a section lost from a Fast Sync
  Read), calls chain.wait_idle() before it reads the record.
  Note: dynamixel_sdk 4.1.0 (Python) sends packets unstuffed (its
  addStuffing rebinds a local list); the emulator, like the real part,
  accepts FF FF FD xx with xx != FD in a body as data.
"""

import contextlib
import os
import sys

import pytest

from xh430emu import Chain
from xh430emu.remote import RemoteChain

# The SDK polls the port in a busy loop; a short GIL switch interval keeps the
# emulator thread's timing close to the wire model.
sys.setswitchinterval(0.0002)


@pytest.fixture
def emulator():
    """Factory: start an in-process emulated chain; all are stopped at teardown."""
    chains = []

    def start(**kw):
        c = Chain(**kw)
        chains.append(c)
        return c
    yield start
    for c in chains:
        c.stop()
        assert not c.errors, "emulator loop raised:\n" + "\n".join(c.errors)


@pytest.fixture
def emulator_process(tmp_path):
    """Factory: run the emulator (python -m xh430emu) as a subprocess; handle over its control socket."""
    procs = []

    def start(**kw):
        d = tmp_path / ("emu%d" % len(procs))
        d.mkdir()
        r = RemoteChain(str(d), **kw)
        procs.append(r)
        return r
    yield start
    for r in procs:
        r.stop()


# The wait for a status packet that should come. Beside two CPU-bound jobs on
# the 2-core test machine a read's round trip to the emulator thread takes up
# to tens of ms (p99 38 ms, worst 56 ms of 3000 reads) and once took more
# than the 102 ms the SDK waited; an answered read does not wait the window
# out, so a generous one costs nothing.
REPLY_WAIT_MS = 1000.0
# A check that nothing answers (a dropped reply, a removed ID, the wrong baud)
# waits this long; nothing late can make such a check fail.
SILENCE_WAIT_MS = 100.0


def _sdk_port_class():
    from dynamixel_sdk import PortHandler

    class SdkPort(PortHandler):
        """dynamixel_sdk's PortHandler waiting wait_ms + the reply's wire time for a status packet."""

        def __init__(self, device):
            super().__init__(device)
            self.wait_ms = REPLY_WAIT_MS

        def setPacketTimeout(self, packet_length):
            self.setPacketTimeoutMillis(self.tx_time_per_byte * packet_length + self.wait_ms)

        @contextlib.contextmanager
        def silence(self):
            """Waits of SILENCE_WAIT_MS inside: for calls that expect no (or not all the) reply."""
            saved, self.wait_ms = self.wait_ms, SILENCE_WAIT_MS
            try:
                yield self
            finally:
                self.wait_ms = saved
    return SdkPort


@pytest.fixture
def sdk_port():
    """Factory: (SdkPort, PacketHandler) of dynamixel_sdk opened on a chain's pty."""
    from dynamixel_sdk import PacketHandler
    port_class = _sdk_port_class()
    ports = []

    def open_port(chain, baud=1000000):
        port = port_class(chain.device)
        if not port.openPort():
            raise RuntimeError("cannot open %s" % chain.device)
        if not port.setBaudRate(baud):
            raise RuntimeError("cannot set baud %d" % baud)
        ports.append(port)
        return port, PacketHandler(2.0)
    yield open_port
    for p in ports:
        try:
            p.closePort()
        except Exception:
            pass
