"""The handle API for an emulator running as a subprocess (`python -m xh430emu`
with --control), so tests use the same calls as for the in-process Chain;
command() and child_env() start that subprocess from this very package."""

import os
import signal
import subprocess
import sys
import time

from .control import ControlClient
from .record import Record

# the folder holding this package (host_tools/ of this tree)
_HOME = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def command():
    """argv of the emulator's command line, in this Python."""
    return [sys.executable, "-m", __package__]


def child_env(env=None):
    """The environment for command(): this package's folder first on PYTHONPATH, so the
    subprocess runs the same emulator as this process (a venv shared between checkouts
    may point its editable install at another one)."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = os.pathsep.join([_HOME] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


class RemoteActuator(object):
    def __init__(self, remote, dxl_id):
        self._r = remote
        self._id = dxl_id

    @property
    def id(self):
        return self._id

    def read(self, name):
        return self._r.call("read", id=self._id, name=name)

    def write(self, name, value, force=False):
        self._r.call("write", id=self._id, name=name, value=int(value), force=force)

    def table(self):
        return self._r.call("table", id=self._id)

    def set_position(self, counts):
        self._r.call("set_position", id=self._id, counts=counts)

    position = property(lambda self: self.read("present_position"))
    velocity = property(lambda self: self.read("present_velocity"))
    goal = property(lambda self: self.read("goal_position"))
    moving = property(lambda self: self.read("moving"))
    torque = property(lambda self: self.read("torque_enable"))

    def __getitem__(self, name):
        return self.read(name)

    def __setitem__(self, name, value):
        self.write(name, value)


class RemoteChain(object):
    """Starts the emulator's command line and talks to it over its control socket."""

    def __init__(self, workdir, ids=(1, 2, 3, 4), baud=57600, bus_timing=True, check_baud=True,
                 faults=(), record_path=None, return_delay=None, sample_rate=None,
                 clock_rate=None, extra_args=(), start_timeout=10.0):
        self.link = os.path.join(workdir, "xh430.link")
        self.control_path = os.path.join(workdir, "xh430.ctl")
        self.record_path = record_path
        cmd = command() + ["--link", self.link, "--control", self.control_path,
               "--ids", ",".join(str(i) for i in ids), "--baud", str(baud)]
        if not bus_timing:
            cmd.append("--no-bus-timing")
        if not check_baud:
            cmd.append("--no-baud-check")
        for f in faults:
            cmd += ["--fault", f]
        if record_path:
            cmd += ["--record", record_path]
        if return_delay is not None:
            cmd += ["--rdt", str(return_delay)]
        if sample_rate is not None:
            cmd += ["--sample-rate", str(sample_rate)]
        if clock_rate is not None:
            cmd += ["--clock-rate", str(clock_rate)]
        cmd += list(extra_args)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=child_env(),
                                     universal_newlines=True)
        self.banner = self.proc.stdout.readline().strip()
        if not self.banner.startswith("xh430-emulator: serving"):
            err = self.proc.stderr.read() if self.proc.poll() is not None else ""
            self.proc.kill()
            raise RuntimeError("emulator did not start: %r %s" % (self.banner, err))
        self.device = self.banner.split(" on ", 1)[1].split(" ", 1)[0]
        deadline = time.monotonic() + start_timeout
        while True:
            try:
                self._client = ControlClient(self.control_path)
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.proc.kill()
                    raise
                time.sleep(0.01)
        self.returncode = None
        self.output = ""

    def call(self, cmd, **kw):
        return self._client.call(cmd, **kw)

    @property
    def ids(self):
        return tuple(self.call("status")["ids"])

    def actuator(self, dxl_id):
        return RemoteActuator(self, dxl_id)

    @property
    def record(self):
        """A snapshot of the record, fetched now."""
        return Record.from_dict(self.call("record"))

    def status(self):
        return self.call("status")

    def fault(self, spec):
        self.call("fault", spec=spec)

    def drop_replies(self, dxl_id, count=1):
        self.call("drop_replies", id=dxl_id, count=count)

    def corrupt_replies(self, dxl_id, count=1):
        self.call("corrupt_replies", id=dxl_id, count=count)

    def set_latency(self, dxl_id, seconds):
        self.call("set_latency", id=dxl_id, seconds=seconds)

    def raise_hardware_error(self, dxl_id, kind):
        self.call("raise_hardware_error", id=dxl_id, kind=kind)

    def remove(self, dxl_id):
        self.call("remove", id=dxl_id)

    def restore(self, dxl_id):
        self.call("restore", id=dxl_id)

    def block(self, dxl_id, position=None, overload_after=None):
        self.call("block", id=dxl_id, position=position, overload_after=overload_after)

    def unblock(self, dxl_id):
        self.call("unblock", id=dxl_id)

    def stop(self, timeout=10.0):
        """SIGINT the process, wait for it; returns its exit code."""
        if self.returncode is not None:
            return self.returncode
        self._client.close()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.output = out + err
        self.returncode = self.proc.returncode
        return self.returncode
