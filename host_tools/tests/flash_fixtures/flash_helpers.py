"""Shared helpers for the flash.py tests: images, fake ports, a fake bossac, a fake clock."""
import json
import os
import stat
import struct
import sys

import serial.tools.list_ports_common

HERE = os.path.dirname(os.path.abspath(__file__))
HOST_TOOLS = os.path.dirname(os.path.dirname(HERE))

import flash  # noqa: E402  (host_tools/flash.py)


def due_image(sp=0x20088000, reset=0x00080101, size=4096, fill=b"\xa5"):
    """Bytes of a plausible SAM3X8E image: a vector table, then filler."""
    head = struct.pack("<II", sp, reset)
    if size <= len(head):
        return head[:size]
    return head + fill * (size - len(head))


def write_image(tmp_path, name="firmware.bin", data=None, **kw):
    """Write an image file under tmp_path and return its path as a string."""
    p = tmp_path / name
    p.write_bytes(due_image(**kw) if data is None else data)
    return str(p)


def port_info(device, vid=None, pid=None, serial_number=None, description="n/a"):
    """A pyserial ListPortInfo as comports() returns it."""
    info = serial.tools.list_ports_common.ListPortInfo(device, skip_link_detection=True)
    info.vid = vid
    info.pid = pid
    info.serial_number = serial_number
    info.description = description
    return info


def programming(device, sn="7573530303135101E0E1"):
    """A Due programming port entry (ATmega16U2, 2341:003D)."""
    return port_info(device, 0x2341, 0x003D, sn, "Arduino Due Prog. Port")


def native(device, sn="FFFFFFFF"):
    """A Due native USB port entry (2341:003E)."""
    return port_info(device, 0x2341, 0x003E, sn, "Arduino Due")


def set_ports(monkeypatch, ports):
    """Make serial.tools.list_ports.comports() return ports (a list, or a callable)."""
    if callable(ports):
        monkeypatch.setattr(serial.tools.list_ports, "comports", ports)
    else:
        monkeypatch.setattr(serial.tools.list_ports, "comports", lambda *a, **k: list(ports))


def install_fake_bossac(directory, name="bossac"):
    """Copy fake_bossac.py to directory/name as an executable; return its path."""
    src = open(os.path.join(HERE, "fake_bossac.py")).read()
    path = os.path.join(str(directory), name)
    with open(path, "w") as f:
        f.write("#!%s\n" % sys.executable)
        f.write(src)
    os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return path


def read_log(path):
    """The fake bossac's records, one dict per run."""
    if not os.path.exists(str(path)):
        return []
    with open(str(path)) as f:
        return [json.loads(line) for line in f if line.strip()]


class FakeClock(object):
    """A monotonic clock that only moves when the code under test sleeps."""

    def __init__(self):
        self.now = 100.0
        self.sleeps = []

    def clock(self):
        return self.now

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        self.now += seconds
