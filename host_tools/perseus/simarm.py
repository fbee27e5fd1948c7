"""A simulated arm on this PC: the emulated XH430 chain (the xh430emu package's
command line, as a subprocess on a pseudo-terminal) driven by the real
firmware built for Linux (build/native/perseus-native), with a card folder
holding a configuration and the key file of its TCP link.

Runs on the lab's PC for `perseus sim` (the maneuver run and --serve, where a
lab member practises every command against it). It starts both processes and
stops them again; it writes only inside its own work folder.
"""
import os
import re
import secrets
import signal
import subprocess
import threading
import time

from xh430emu import remote as emulator

from .files import write_atomic

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BANNER = re.compile(r"perseus-native: bus .* tcp ([0-9.]+|off):(\d+), control (\d+) us")
# the gripper horn rests open (raw 1 + the Homing Offset 1024 reads as file count 1)
POSITIONS = {1: 2048, 2: 2048, 3: 2048, 4: 1}


class SimError(Exception):
    pass


def default_binary():
    return os.path.join(os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native")), "perseus-native")


class SimArm(object):
    """start() / stop(); address, key_file, record_path once started."""

    def __init__(self, workdir, binary=None, baud=1000000, control_hz=100, tcp_port=0, record=True):
        self.workdir = os.path.abspath(workdir)
        self.binary = binary or default_binary()
        self.baud = baud
        self.control_hz = control_hz
        self.tcp_port = tcp_port
        self.key = secrets.token_bytes(32)
        self.key_file = os.path.join(self.workdir, "link.key")
        self.card = os.path.join(self.workdir, "card")
        # the emulator keeps its record in memory until it stops: off for a long --serve
        self.record_path = os.path.join(self.workdir, "emulator.csv") if record else None
        self.emu = self.fw = None
        self.port = None
        self.fw_lines = []
        self._cond = threading.Condition()

    @property
    def address(self):
        return "127.0.0.1:%d" % self.port

    def start(self, timeout=20.0):
        if not os.path.exists(self.binary):
            raise SimError("%s is not built: run `make native` (or give --build DIR)" % self.binary)
        os.makedirs(self.card, exist_ok=True)
        link = os.path.join(self.workdir, "bus")
        cmd = emulator.command() + ["--link", link, "--ids", "1,2,3,4", "--baud", str(self.baud)]
        if self.record_path:
            cmd += ["--record", self.record_path]
        for i, p in sorted(POSITIONS.items()):
            cmd += ["--position", "%d:%d" % (i, p)]
        self.emu = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    env=emulator.child_env())
        banner = self.emu.stdout.readline()
        if not banner.startswith("xh430-emulator: serving"):
            raise SimError("the emulator did not start: %s %s" % (banner.strip(), self.emu.stderr.read()))
        write_atomic(os.path.join(self.card, "PERSEUS.CFG"),
                     "# the simulated arm's configuration (perseus sim)\nlink_key = %s\nbus_baud = %d\n"
                     "control_hz = %d\nids = 1,2,3,4\n" % (self.key.hex(), self.baud, self.control_hz))
        write_atomic(self.key_file, self.key.hex() + "\n", mode=0o600)
        self.fw = subprocess.Popen([self.binary, "--bus", link, "--sd", self.card, "--tcp",
                                    "127.0.0.1:%d" % self.tcp_port], stdin=subprocess.PIPE,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        threading.Thread(target=self._pump, daemon=True).start()
        deadline = time.monotonic() + timeout
        with self._cond:
            while self.port is None or not any(l.startswith("* chain ok bring-up") for l in self.fw_lines):
                left = deadline - time.monotonic()
                if self.fw.poll() is not None or left <= 0:
                    self.stop()
                    raise SimError("perseus-native did not come up: %s" % " | ".join(self.fw_lines[-8:]))
                self._cond.wait(min(left, 0.2))
        return self

    def _pump(self):
        for line in self.fw.stdout:
            line = line.rstrip("\n")
            with self._cond:
                self.fw_lines.append(line)
                m = BANNER.search(line)
                if m:
                    self.port = int(m.group(2))
                self._cond.notify_all()

    def stop(self):
        """Stops both processes; returns the firmware's exit code (None if it never ran)."""
        rc = None
        for proc in (self.fw, self.emu):
            if proc is None or proc.poll() is not None:
                continue
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if self.fw is not None:
            rc = self.fw.returncode
        return rc

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
