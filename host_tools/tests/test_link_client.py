"""perseus.link: the host-link client against a scripted device on a socketpair
(and once on a pseudo-terminal): replies, errors, events between reply lines,
the auth flow with a real HMAC check, uploads and their failures, time-outs."""
import hashlib
import hmac
import os
import socket
import sys
import threading
import time
import zlib

import pytest

from perseus import link  # noqa: E402
from perseus.link import Link, LinkError, LinkTimeout, LinkClosed  # noqa: E402

KEY = bytes(range(0xA0, 0xC0))


class ScriptedDevice:
    """The far end of a socketpair, run by a thread: `script(dev)` reads lines
    and writes replies with the helpers below. Failures in the thread are
    re-raised by finish()."""

    def __init__(self, script):
        self.client_sock, self.sock = socket.socketpair()
        self.sock.settimeout(5.0)
        self.buf = b""
        self.error = None
        self.script = script
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            self.script(self)
        except Exception as e:  # noqa: BLE001 - handed to the test
            self.error = e

    def line(self):
        while b"\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise EOFError("client closed")
            self.buf += chunk
        raw, _, self.buf = self.buf.partition(b"\n")
        return raw.decode()

    def exactly(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError(f"client closed after {len(self.buf)} of {n} bytes")
            self.buf += chunk
        data, self.buf = self.buf[:n], self.buf[n:]
        return data

    def send(self, *lines):
        self.sock.sendall("".join(l + "\n" for l in lines).encode())

    def finish(self):
        self.thread.join(5.0)
        assert not self.thread.is_alive(), "scripted device still running"
        if self.error:
            raise self.error


@pytest.fixture
def device():
    made = []

    def make(script, timeout=2.0):
        dev = ScriptedDevice(script)
        made.append(dev)
        return dev, Link.from_socket(dev.client_sock, timeout=timeout)

    yield make
    for dev in made:
        dev.sock.close()
        dev.client_sock.close()


def device_auth(dev, key=KEY, nonce=None):
    """The device side of the challenge-response; returns whether the answer was right."""
    assert dev.line() == "auth"
    nonce = nonce or os.urandom(32)
    dev.send("ok challenge " + nonce.hex())
    words = dev.line().split()
    assert words[0] == "auth" and len(words) == 2
    good = hmac.compare_digest(bytes.fromhex(words[1]), hmac.new(key, nonce, hashlib.sha256).digest())
    dev.send("ok authenticated" if good else "error auth: wrong response (failure 1); auth refused for 1.0 s")
    return good


# --- HMAC as the device computes it

@pytest.mark.parametrize("key,msg,mac", [
    (b"\x0b" * 20, b"Hi There", "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"),
    (b"Jefe", b"what do ya want for nothing?", "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"),
    (b"\xaa" * 20, b"\xdd" * 50, "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe"),
    (b"\xaa" * 131, b"Test Using Larger Than Block-Size Key - Hash Key First",
     "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"),
    # the worked example in docs/host-link.md
    (bytes(range(32)), bytes.fromhex("9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08"),
     "ac9b12edb7b7c84cb671bbac1a0d19862e9997f12a5f085bb27e5c5799fa64de"),
])
def test_auth_response_is_hmac_sha256_rfc4231(key, msg, mac):
    assert link.auth_response(key, msg).hex() == mac


def test_parse_key_accepts_bytes_and_hex_only_32_bytes():
    assert link.parse_key(KEY) == KEY
    assert link.parse_key(KEY.hex().upper()) == KEY
    with pytest.raises(LinkError, match="32 bytes, got 16"):
        link.parse_key(KEY[:16])
    with pytest.raises(LinkError, match="64 hex digits"):
        link.parse_key("zz" * 32)


# --- replies

def test_reply_with_data_and_interleaved_events(device):
    def script(dev):
        assert dev.line() == "list"
        dev.send("* run push started", "| push 11 waypoints", "~ 10,1,2048,2048", "| swing 11 waypoints",
                 "* fault ID 2 overload", "ok list 2 trajectories")
    dev, arm = device(script)
    r = arm.command("list")
    dev.finish()
    assert r.ok and r.text == "list 2 trajectories"
    assert r.data == ["push 11 waypoints", "swing 11 waypoints"]
    ev = arm.events()
    assert [(e.kind, e.text) for e in ev] == [("*", "run push started"), ("~", "10,1,2048,2048"),
                                             ("*", "fault ID 2 overload")]
    assert ev[1].telemetry and ev[1].fields == ["10", "1", "2048", "2048"]
    assert arm.events() == []


def test_device_error_raises_with_its_kind(device):
    def script(dev):
        assert dev.line() == "rnu push"
        dev.send("error command: unknown command 'rnu' (try help)")
    dev, arm = device(script)
    with pytest.raises(LinkError) as e:
        arm.command("rnu push")
    dev.finish()
    assert e.value.kind == "command"
    assert e.value.text == "unknown command 'rnu' (try help)"
    assert e.value.line == "error command: unknown command 'rnu' (try help)"


def test_lines_split_across_packets_and_crlf(device):
    def script(dev):
        dev.line()
        for piece in [b"* hel", b"lo\r\n| a", b"bc\r", b"\nok st", b"atus\r\n"]:
            dev.sock.sendall(piece)
            time.sleep(0.01)
    dev, arm = device(script)
    r = arm.command("status")
    dev.finish()
    assert r.text == "status" and r.data == ["abc"]
    assert arm.events()[0].text == "hello"


def test_no_reply_times_out(device):
    def script(dev):
        dev.line()  # and never answer
    dev, arm = device(script, timeout=0.3)
    t0 = time.monotonic()
    with pytest.raises(LinkTimeout):
        arm.command("scan")
    assert time.monotonic() - t0 < 2.0
    dev.finish()


def test_device_closing_raises_closed(device):
    def script(dev):
        dev.line()
        dev.send("| partial")
        dev.sock.shutdown(socket.SHUT_WR)
    dev, arm = device(script)
    with pytest.raises(LinkClosed):
        arm.command("status")
    dev.finish()


def test_bad_commands_are_refused_before_sending(device):
    def script(dev):
        assert dev.line() == "status"  # the first thing that arrives
        dev.send("ok status")
    dev, arm = device(script)
    with pytest.raises(LinkError, match="one line"):
        arm.command("status\nrun push")
    with pytest.raises(LinkError, match="takes 120"):
        arm.command("x" * 121)
    with pytest.raises(LinkError, match="printable ASCII"):
        arm.command("run p\x00ush")
    assert arm.command("status").ok
    dev.finish()


def test_a_command_of_the_devices_longest_line_is_sent_whole(device):
    long = "log " + "x" * 116                      # 120 characters: the device's line limit
    def script(dev):
        assert dev.line() == long
        dev.send("error no such log")
    dev, arm = device(script)
    with pytest.raises(LinkError, match="no such log"):
        arm.command(long)
    dev.finish()


# --- events

def test_read_event_waits_and_times_out(device):
    def script(dev):
        time.sleep(0.1)
        dev.send("* run push finished in 2000 ms")
    dev, arm = device(script)
    ev = arm.read_event(timeout=2.0)
    assert ev.kind == "*" and ev.text == "run push finished in 2000 ms"
    assert arm.read_event(timeout=0.1) is None
    dev.finish()


# --- authentication

def test_authenticate_right_key(device):
    results = []
    dev, arm = device(lambda d: results.append(device_auth(d)))
    r = arm.authenticate(KEY.hex())
    dev.finish()
    assert results == [True] and r.text == "authenticated"


def test_authenticate_wrong_key_raises_auth_error(device):
    results = []
    dev, arm = device(lambda d: results.append(device_auth(d)))
    wrong = bytearray(KEY)
    wrong[0] ^= 1
    with pytest.raises(LinkError) as e:
        arm.authenticate(bytes(wrong))
    dev.finish()
    assert results == [False]
    assert e.value.kind == "auth" and "refused for 1.0 s" in e.value.text


def test_authenticate_answers_this_challenge_only(device):
    # two challenges in a row: each answer must match its own nonce
    results = []

    def script(dev):
        results.append(device_auth(dev, nonce=b"\x01" * 32))
        results.append(device_auth(dev, nonce=b"\x02" * 32))
    dev, arm = device(script)
    arm.authenticate(KEY)
    arm.authenticate(KEY)
    dev.finish()
    assert results == [True, True]


def test_authenticate_refused_during_backoff(device):
    def script(dev):
        assert dev.line() == "auth"
        dev.send("error auth: locked after 3 failed attempts; try again in 4.0 s")
    dev, arm = device(script)
    with pytest.raises(LinkError, match="try again in 4.0 s"):
        arm.authenticate(KEY)
    dev.finish()


def test_authenticate_on_the_trusted_console(device):
    def script(dev):
        assert dev.line() == "auth"
        dev.send("ok trusted: the USB console needs no authentication")
    dev, arm = device(script)
    assert arm.authenticate(KEY).text.startswith("trusted")
    dev.finish()


# --- upload

def make_upload_device(received, reply=None):
    def script(dev):
        words = dev.line().split()
        assert words[0] == "put"
        name, size, crc = words[1], int(words[2]), int(words[3], 16)
        assert len(words[3]) == 8
        dev.send("* tcp1 has control", f"ok ready {name} {size} bytes")
        data = dev.exactly(size)
        received.append(data)
        if reply:
            dev.send(reply)
        elif zlib.crc32(data) != crc:
            dev.send("error upload: crc mismatch")
        else:
            dev.send(f"ok stored {name} {size} bytes crc {crc:08x}: 2 waypoints")
    return script


def test_upload_sends_exact_bytes_with_zlib_crc(device):
    data = bytes(range(256)) * 40 + b"\nend\n"
    received, seen = [], []
    dev, arm = device(make_upload_device(received))
    r = arm.upload("push", data, progress=lambda sent, total: seen.append((sent, total)), chunk=1000)
    dev.finish()
    assert received == [data]
    assert r.ok and r.text == f"stored push {len(data)} bytes crc {zlib.crc32(data):08x}: 2 waypoints"
    assert seen[-1] == (len(data), len(data)) and len(seen) == 11
    assert [s for s, _ in seen] == sorted(s for s, _ in seen)
    assert arm.events()[0].text == "tcp1 has control"


def test_upload_failure_named_by_the_device(device):
    received = []
    reply = "error upload: line 3: waypoints 0 is outside 2..1024; 'push' unchanged"
    dev, arm = device(make_upload_device(received, reply))
    with pytest.raises(LinkError) as e:
        arm.upload("push", b"PTRJ 1\nwaypoints 0\n")
    dev.finish()
    assert e.value.kind == "upload" and "waypoints 0" in e.value.text


def test_upload_refused_at_put_sends_no_data(device):
    def script(dev):
        assert dev.line().startswith("put ")
        dev.send("error busy: tcp2 has control until it disconnects or sends release ('stop' always works)")
        dev.sock.settimeout(0.2)
        try:
            extra = dev.sock.recv(100)
        except socket.timeout:
            extra = b""
        assert extra == b"", "data was sent after a refused put"
    dev, arm = device(script)
    with pytest.raises(LinkError) as e:
        arm.upload("push", b"x" * 100)
    dev.finish()
    assert e.value.kind == "busy"


def test_upload_checks_name_and_size_locally():
    a, b = socket.socketpair()
    arm = Link.from_socket(a, timeout=0.2)
    with pytest.raises(LinkError, match="not 1-8 characters"):
        arm.upload("push.ptj", b"x")
    with pytest.raises(LinkError, match="not 1-8 characters"):
        arm.upload("ABCDEFGHI", b"x")
    with pytest.raises(LinkError, match="0 bytes"):
        arm.upload("push", b"")
    b.setblocking(False)
    with pytest.raises(BlockingIOError):
        b.recv(10)  # nothing went out
    a.close()
    b.close()


def test_upload_device_stall_reply_is_raised(device):
    # a device that reports a stall after part of the data (e.g. a lost WiFi frame)
    def script(dev):
        words = dev.line().split()
        dev.send(f"ok ready {words[1]} {words[2]} bytes")
        dev.exactly(10)
        dev.send("error upload: stalled: no data for 5.0 s; 10 of 20 bytes arrived; 'push' unchanged")
    dev, arm = device(script)
    with pytest.raises(LinkError, match="10 of 20 bytes arrived"):
        arm.upload("push", b"y" * 20)
    dev.finish()


# --- serial transport on a pseudo-terminal

def test_serial_transport_on_a_pty():
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    got = []

    def peer():
        buf = b""
        while b"\n" not in buf:
            buf += os.read(master, 100)
        got.append(buf)
        os.write(master, b"* perseus link 1: console (trusted)\n| idle\nok status\n")

    t = threading.Thread(target=peer, daemon=True)
    t.start()
    arm = Link.serial(path, 115200, timeout=2.0)
    try:
        r = arm.command("status")
        ev = arm.events()
    finally:
        arm.close()
        t.join(2.0)
        os.close(master)
        os.close(slave)
    assert got == [b"status\n"]
    assert r.text == "status" and r.data == ["idle"]
    assert [e.text for e in ev] == ["perseus link 1: console (trusted)"]


# --- keep-alive

def test_a_long_wait_sends_blank_keepalive_lines(device, monkeypatch):
    """The device closes a session that is quiet for 30 s (2 min with control):
    a client waiting for a long run's end line keeps it open with blank lines."""
    monkeypatch.setattr(Link, "KEEPALIVE_S", 0.2)
    got = []

    def script(dev):
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            got.append(dev.line())
        dev.send("* run push finished")
    dev, arm = device(script, timeout=5.0)
    ev = arm.read_event(timeout=5.0)
    dev.finish()
    assert ev is not None and ev.text == "run push finished"
    assert len(got) >= 3 and set(got) == {""}, got


def test_a_busy_link_sends_no_keepalive(device, monkeypatch):
    monkeypatch.setattr(Link, "KEEPALIVE_S", 60.0)
    got = []

    def script(dev):
        dev.sock.settimeout(0.5)
        try:
            got.append(dev.line())
        except (socket.timeout, EOFError):
            pass
        dev.send("* run push finished")
    dev, arm = device(script, timeout=5.0)
    assert arm.read_event(timeout=5.0).text == "run push finished"
    dev.finish()
    assert got == []
