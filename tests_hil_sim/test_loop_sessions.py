"""Full loop, issue 10 §1: TCP sessions can no longer lock everyone out.
Raw sockets on loopback against perseus-native: `stop` through the stop
gate while every session is held, quick reconnects never refused, a
half-closing client gets its whole reply, silent strangers are closed, an
accept without a file descriptor does not spin the loop, and the auth
back-off is per source (127.0.0.2 failing keeps 127.0.0.1 in)."""

import os
import resource
import socket
import time

import pytest

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)


def _connect(r, source="127.0.0.1", timeout=10.0):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.settimeout(timeout)
    s.bind((source, 0))
    s.connect(("127.0.0.1", r.fw.port))
    return s


def _read_line(s, timeout=10.0):
    """One line (without LF); '' at end of stream."""
    deadline = time.monotonic() + timeout
    buf = b""
    while not buf.endswith(b"\n"):
        s.settimeout(max(0.05, deadline - time.monotonic()))
        try:
            c = s.recv(1)
        except socket.timeout:
            raise AssertionError("no line within %.0f s (got %r)" % (timeout, buf))
        if not c:
            return buf.decode()
        buf += c
    return buf[:-1].decode()


def _read_all(s, timeout=15.0):
    """Everything until the device closes."""
    deadline = time.monotonic() + timeout
    out = b""
    while time.monotonic() < deadline:
        s.settimeout(max(0.05, deadline - time.monotonic()))
        try:
            c = s.recv(4096)
        except socket.timeout:
            break
        if not c:
            return out.decode()
        out += c
    raise AssertionError("the device did not close within %.0f s (got %r)" % (timeout, out[-200:]))


def _hold_sessions(r, n):
    held = []
    for _ in range(n):
        s = _connect(r)
        assert _read_line(s).startswith("* perseus link 1: tcp")
        held.append(s)
    return held


def _read_until(s, prefix, timeout=10.0):
    """Lines until one starts with prefix; that line."""
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = _read_line(s, timeout=max(0.1, deadline - time.monotonic()))
        if line.startswith(prefix):
            return line
        seen.append(line)
    raise AssertionError("no line starting %r within %.0f s: %s" % (prefix, timeout, seen))


def test_stop_gets_through_when_strangers_hold_every_session(loop_rig):  # noqa: F811
    r = loop_rig()
    held = _hold_sessions(r, 3)
    t0 = time.monotonic()
    s = _connect(r)
    s.sendall(b"stop\n")
    # the oldest stranger makes room (after LINK_PREEMPT_MIN_AGE_MS): a real session
    assert _read_until(s, "ok stopped").startswith("ok stopped")
    assert time.monotonic() - t0 < 5.0
    told = _read_all(held[0], 5.0)      # the oldest was told why, and closed
    assert "every session is in use and a newer connection is waiting" in told, told
    s.sendall(b"status\n")
    assert _read_until(s, "ok ").startswith("ok ")   # and the newcomer keeps its session
    for h in held + [s]:
        h.close()


def test_stop_gate_when_every_session_is_authenticated(loop_rig):  # noqa: F811
    r = loop_rig()
    held = [r.link() for _ in range(3)]
    s = _connect(r)
    s.sendall(b"stop\n")
    assert _read_line(s).startswith("ok stopped"), "stop was not honoured on a full device"
    assert _read_all(s) == ""          # then closed
    s = _connect(r)
    s.sendall(b"status\n")
    line = _read_line(s)
    assert line.startswith("error busy: all TCP sessions are in use"), line
    for h in held:
        h.close()


def test_quick_reconnects_are_never_refused(loop_rig):  # noqa: F811
    r = loop_rig()
    held = _hold_sessions(r, 2)
    refused = 0
    for _ in range(200):
        s = _connect(r)
        if _read_line(s).startswith("error busy"):
            refused += 1
        s.close()
    assert refused == 0, "%d of 200 quick reconnects refused as busy" % refused
    for h in held:
        h.close()


def test_half_close_still_gets_the_whole_reply(loop_rig):  # noqa: F811
    r = loop_rig()
    s = _connect(r)
    s.sendall(b"help\nstatus\n")
    s.shutdown(socket.SHUT_WR)          # as nc -N does
    text = _read_all(s)
    lines = text.splitlines()
    assert "ok help" in lines, text
    assert any(l.startswith("ok ") and l != "ok help" for l in lines), text   # status answered too
    assert sum(1 for l in lines if l.startswith("| ")) >= 20, text


def test_silent_strangers_are_closed_and_free_their_slots(loop_rig):  # noqa: F811
    r = loop_rig()
    t0 = time.monotonic()
    held = _hold_sessions(r, 3)
    for h in held:
        h.sendall(b"x")                 # a byte, never a line end
    for h in held:
        got = _read_all(h, timeout=90.0)
        assert "closing tcp" in got and "not authenticated within 30.0 s of connecting" in got, got
    assert time.monotonic() - t0 < 90.0
    link = r.link()                     # a slot is free again, with full rights
    assert link.command("torque off").ok


def _cpu_seconds(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _cpu_share(pid, seconds):
    c0, t0 = _cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return (_cpu_seconds(pid) - c0) / (time.monotonic() - t0)


def test_accept_without_a_file_descriptor_does_not_spin(loop_rig):  # noqa: F811
    r = loop_rig()
    pid = r.fw.proc.pid
    base = _cpu_share(pid, 2.0)
    held = [r.link() for _ in range(3)]  # every session authenticated: the next goes to the gate
    nfd = len(os.listdir("/proc/%d/fd" % pid))
    soft, hard = resource.prlimit(pid, resource.RLIMIT_NOFILE, (nfd, resource.prlimit(pid, resource.RLIMIT_NOFILE)[1]))
    waiting = [_connect(r) for _ in range(3)]   # queued in the backlog: accept has no descriptor
    time.sleep(0.5)
    share = _cpu_share(pid, 3.0)
    assert share < max(0.08, 3 * base), "the loop spins: %.0f %% of a core (idle %.0f %%)" % (
        100 * share, 100 * base)
    # each waiting client was told why (the spare descriptor), none hangs forever
    for w in waiting:
        line = _read_line(w, timeout=10.0)
        assert line.startswith("error busy"), line
    resource.prlimit(pid, resource.RLIMIT_NOFILE, (soft, hard))
    for s in held + waiting:
        s.close()


def test_auth_back_off_is_per_source(loop_rig):  # noqa: F811
    r = loop_rig()
    stranger = lu.Link.from_socket(_connect(r, source="127.0.0.2"))
    with pytest.raises(lu.LinkError) as e:
        stranger.authenticate(os.urandom(32))
    assert "wrong response" in e.value.text
    with pytest.raises(lu.LinkError) as e:
        stranger.command("auth")
    assert "locked after 1 failed" in e.value.text, e.value.text
    operator = r.link()                 # 127.0.0.1: not locked out by the stranger
    assert operator.command("torque off").ok
    stranger.close()


def test_a_peer_that_reads_nothing_does_not_spin_the_loop(loop_rig):  # noqa: F811
    """Issue 21 §6: 50 KB of `help` lines from a stranger that reads nothing
    made perseus-native spin at 93-95 % of a core: the loop polled for input
    it had stopped taking. It polls only for what it can serve now."""
    r = loop_rig()
    pid = r.fw.proc.pid
    base = _cpu_share(pid, 2.0)
    s = _connect(r)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.settimeout(0.0)
    sent = 0
    deadline = time.monotonic() + 5.0
    while sent < 50 * 1024 and time.monotonic() < deadline:
        try:
            sent += s.send(b"help\n" * 64)
        except BlockingIOError:
            time.sleep(0.01)
    assert sent > 4096, "the device took almost nothing (%d bytes): nothing to judge" % sent
    time.sleep(0.5)
    share = _cpu_share(pid, 3.0)
    assert share < max(0.15, 3 * base), "the loop spins: %.0f %% of a core (idle %.0f %%)" % (100 * share, 100 * base)
    s.close()
    assert r.link().command("status").ok
