"""The full loop on one machine: the emulated XH430 chain (a subprocess on a
pseudo-terminal) driven by the real firmware compiled for Linux
(build/native/perseus-native), with a card directory holding its
configuration. Used by `make sim` (host_tools/sim_run.py) and by the
full-loop tests (tests_hil_sim/test_loop_*.py).
"""

import os
import re
import secrets
import signal
import subprocess
import threading
import time

from xh430emu.remote import RemoteChain

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# The gripper horn rests open: raw 1 plus the firmware's Homing Offset (1024)
# reads as file count 1. Joints start at 0 degrees.
DEFAULT_POSITIONS = {1: 2048, 2: 2048, 3: 2048, 4: 1}


def default_binary():
    build = os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native"))
    return os.path.join(build, "perseus-native")


class Firmware(object):
    """perseus-native as a subprocess; its console is our pipe."""

    BANNER = re.compile(r"perseus-native: bus .* tcp ([0-9.]+|off):(\d+), control (\d+) us")

    def __init__(self, binary, bus, card, baud=None, tcp=True, extra_args=(), pass_fds=()):
        if not os.path.exists(binary):
            raise RuntimeError("%s is not built: run `make native` first" % binary)
        # bus None: the bus is in extra_args (--sim-bus FD, its socket in pass_fds)
        self.cmd = [binary] + (["--bus", bus] if bus else []) + ["--sd", card] + list(extra_args)
        self.pass_fds = tuple(pass_fds)
        if baud:
            self.cmd += ["--baud", str(baud)]
        if tcp:
            self.cmd += ["--tcp", "127.0.0.1:0"]
        self.proc = None
        self.port = None
        self.period_us = None
        self.lines = []            # console output, in order
        self.stderr_lines = []
        self._cond = threading.Condition()

    def start(self, timeout=15.0):
        self.proc = subprocess.Popen(self.cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, universal_newlines=True, bufsize=1,
                                     pass_fds=self.pass_fds)
        threading.Thread(target=self._pump, args=(self.proc.stdout, self.lines), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr_lines), daemon=True).start()
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for line in self.stderr_lines:
                    m = self.BANNER.search(line)
                    if m:
                        self.port = int(m.group(2))
                        self.period_us = int(m.group(3))
                        return self
                if self.proc.poll() is not None:
                    raise RuntimeError("perseus-native exited with %s: %s" % (
                        self.proc.returncode, " | ".join(self.stderr_lines)))
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RuntimeError("perseus-native did not start: %s" % " | ".join(self.stderr_lines))
                self._cond.wait(left)

    def _pump(self, stream, sink):
        for line in stream:
            with self._cond:
                sink.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def send(self, line):
        """Type a line on the USB console."""
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def wait_for(self, pattern, timeout=10.0, start=0):
        """The first console line from index start matching pattern (a regex), or an error."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            i = start
            while True:
                while i < len(self.lines):
                    if rx.search(self.lines[i]):
                        return self.lines[i]
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    raise AssertionError("no console line matching %r within %.1f s; last lines:\n  %s" % (
                        pattern, timeout, "\n  ".join(self.lines[-15:])))
                self._cond.wait(min(left, 0.2))

    def stop(self, timeout=5.0):
        if self.proc is None or self.proc.poll() is not None:
            return self.proc.returncode if self.proc else None
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.proc.returncode


def write_config(card, **entries):
    """PERSEUS.CFG on the card, one `key = value` per entry (docs/configuration.md)."""
    lines = ["# written by tests_hil_sim/rig.py"]
    for k, v in entries.items():
        if v is None:
            continue
        if isinstance(v, (list, tuple)):
            v = ",".join(str(x) for x in v)
        lines.append("%s = %s" % (k, v))
    with open(os.path.join(card, "PERSEUS.CFG"), "w") as f:
        f.write("\n".join(lines) + "\n")


class Rig(object):
    """The emulated chain plus the native firmware, started and stopped together."""

    def __init__(self, workdir, baud=1000000, control_hz=100, ids=(1, 2, 3, 4), key=None,
                 binary=None, positions=None, bus_timing=True, config=None, emulator_args=(),
                 firmware_baud=None):
        self.workdir = workdir
        self.card = os.path.join(workdir, "card")
        os.makedirs(self.card, exist_ok=True)
        self.baud = baud
        self.control_hz = control_hz
        self.ids = tuple(ids)
        self.key = key if key is not None else secrets.token_bytes(32)
        self.binary = binary or default_binary()
        self.positions = dict(DEFAULT_POSITIONS if positions is None else positions)
        self.bus_timing = bus_timing
        self.config = dict(config or {})
        self.emulator_args = list(emulator_args)
        self.firmware_baud = firmware_baud   # perseus-native --baud: wins over the card's bus_baud
        self.record_path = os.path.join(workdir, "emulator.csv")
        self.chain = None
        self.fw = None
        self.key_file = os.path.join(workdir, "link.key")

    def start(self, wait_online=True, timeout=20.0):
        emu_dir = os.path.join(self.workdir, "emu")
        os.makedirs(emu_dir, exist_ok=True)
        extra = list(self.emulator_args)
        for i, p in sorted(self.positions.items()):
            extra += ["--position", "%d:%d" % (i, p)]
        self.chain = RemoteChain(emu_dir, ids=self.ids, baud=self.baud, bus_timing=self.bus_timing,
                                 record_path=self.record_path, extra_args=extra)
        cfg = {"link_key": self.key.hex() if self.key else None, "bus_baud": self.baud,
               "control_hz": self.control_hz, "ids": self.ids}
        cfg.update(self.config)
        write_config(self.card, **cfg)
        with open(self.key_file, "w") as f:
            f.write((self.key or b"").hex() + "\n")
        self.fw = Firmware(self.binary, self.chain.device, self.card, baud=self.firmware_baud).start(timeout)
        if wait_online:
            self.fw.wait_for(r"^\* chain ok bring-up", timeout)
        return self

    def link(self, authenticate=True, timeout=10.0):
        """A TCP link to the firmware, authenticated with the rig's key."""
        from perseus.link import Link
        link = Link.tcp("127.0.0.1", self.fw.port, timeout=timeout)
        if authenticate:
            link.authenticate(self.key)
        return link

    def stop(self):
        rc = None
        if self.fw:
            rc = self.fw.stop()
        if self.chain:
            self.chain.stop()
        return rc

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
