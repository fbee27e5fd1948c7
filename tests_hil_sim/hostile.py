"""Hostile and unlucky link clients for the stop property (issue 21 §1):
each a thread that does one thing to perseus-native's link port until told
to stop, reconnecting whenever the device closes it. Used by
test_loop_stop_property.py (a few rounds in `make test`) and the bench
(longer). Every loop is bounded by the `done` event and socket time-outs;
every address is on the loopback (127.0.0.0/8)."""

import os
import random
import socket
import threading
import time

BEHAVIOURS = ("hold", "keepalive", "garbage", "half_line", "reconnect", "reconnect_hold", "no_read",
              "wrong_auth", "udp_junk", "udp_status")


class Hostile(threading.Thread):
    """One client of behaviour `kind` from address `source` (127.0.0.X)."""

    def __init__(self, kind, port, source, seed, done):
        super().__init__(daemon=True)
        self.kind, self.port, self.source, self.done = kind, port, source, done
        self.rng = random.Random(seed)
        self.connects = 0
        self.errors = 0

    def _tcp(self):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(2.0)
        if self.kind == "no_read":
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.bind((self.source, 0))
        s.connect(("127.0.0.1", self.port))
        self.connects += 1
        return s

    def _closed(self, s):
        """True when the device closed s (reads what waits, never blocks long)."""
        s.settimeout(0.0)
        try:
            while True:
                b = s.recv(4096)
                if not b:
                    return True
        except (BlockingIOError, socket.timeout):
            return False
        except OSError:
            return True
        finally:
            s.settimeout(2.0)

    def run(self):
        while not self.done.is_set():
            try:
                getattr(self, "_" + self.kind)()
            except OSError:
                self.errors += 1
                self.done.wait(0.01)

    # --- TCP behaviours: each runs one connection until the device closes it

    def _session(self, act, every):
        s = self._tcp()
        try:
            while not self.done.is_set():
                act(s)
                if self.done.wait(every) or self._closed(s):
                    return
        finally:
            s.close()

    def _hold(self):
        self._session(lambda s: None, 0.2)

    def _keepalive(self):
        self._session(lambda s: s.sendall(b"\n"), 0.3)

    def _garbage(self):
        self._session(lambda s: s.sendall(bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 40)))), 0.1)

    def _half_line(self):
        self._session(lambda s: s.sendall(b"stat"), 1.0)

    def _no_read(self):
        def spam(s):
            s.settimeout(0.0)
            try:
                s.send(b"help\n" * 100)
            except (BlockingIOError, OSError):
                pass
            finally:
                s.settimeout(2.0)
        s = self._tcp()
        try:
            while not self.done.is_set():
                spam(s)
                if self.done.wait(0.1):
                    return
                # a reader that never reads: closed only when the device closes it
                try:
                    s.settimeout(0.0)
                    if s.recv(1, socket.MSG_PEEK) == b"":
                        return
                except (BlockingIOError, OSError):
                    pass
        finally:
            s.close()

    def _wrong_auth(self):
        def guess(s):
            s.sendall(b"auth\n")
            s.sendall(b"auth " + os.urandom(32).hex().encode() + b"\n")
        self._session(guess, 0.5)

    def _reconnect(self):
        s = self._tcp()
        s.close()
        self.done.wait(0.005)

    def _reconnect_hold(self):
        # connect, hold until closed (pre-empted or at its lifetime), at once again
        self._session(lambda s: None, 0.05)

    # --- UDP behaviours

    def _udp(self, payload):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
            u.bind((self.source, 0))
            for _ in range(50):
                if self.done.is_set():
                    return
                u.sendto(payload(), ("127.0.0.1", self.port))
                self.done.wait(0.005)

    def _udp_junk(self):
        self._udp(lambda: bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 200))))

    def _udp_status(self):
        self._udp(lambda: b"status\n")


class Crowd(object):
    """n hostile clients of behaviours drawn with seed; a context manager."""

    def __init__(self, port, n, seed, kinds=BEHAVIOURS):
        rng = random.Random(seed)
        self.done = threading.Event()
        # every behaviour at least once when n allows, the rest drawn at random
        picks = list(kinds)[:n] + [rng.choice(kinds) for _ in range(max(0, n - len(kinds)))]
        self.clients = [Hostile(k, port, "127.0.0.%d" % (10 + i), seed * 1000 + i, self.done)
                        for i, k in enumerate(picks)]

    def __enter__(self):
        for c in self.clients:
            c.start()
        return self

    def __exit__(self, *exc):
        self.done.set()
        for c in self.clients:
            c.join(timeout=5.0)

    def kinds(self):
        return sorted(c.kind for c in self.clients)
