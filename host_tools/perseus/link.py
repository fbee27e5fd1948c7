"""Client for the PERSEUS host link (docs/host-link.md), over TCP or USB serial.

    with Link.tcp("192.168.4.1", 2323) as arm:
        arm.authenticate(key)                 # 32-byte pre-shared key
        arm.upload("push", data, progress=print)
        arm.command("run push")
        ev = arm.read_event(timeout=30)       # "* run push finished ..."

Every reply ends in one line: ``ok <text>`` or ``error <kind>: <text>``;
``| <text>`` lines before it are the reply's data; ``* <text>`` (events) and
``~ <csv>`` (telemetry) lines can come at any time and are queued for
``events()`` / ``read_event()``. Every wait has a time-out.
"""
import collections
import hashlib
import hmac
import re
import socket
import time
import zlib

from .errors import PerseusError

NAME_RE = re.compile(r"[A-Za-z0-9_-]{1,8}\Z")  # the device stores names upper case (store_name.h)
KEY_BYTES = 32
MAX_LINE = 120  # the device's command line limit, without the line end
DEFAULT_TIMEOUT = 5.0


class LinkError(PerseusError):
    """The device answered ``error <kind>: <text>``, or the link failed.

    ``kind`` is the device's error kind (``command``, ``args``, ``name``,
    ``auth``, ``busy``, ``upload``, ...) or ``link`` for a local failure."""

    def __init__(self, kind, text, line=None):
        self.kind = kind
        self.text = text
        self.line = line
        super().__init__(f"{kind}: {text}")


class LinkTimeout(LinkError):
    """Nothing (or not enough) came from the device in time."""

    def __init__(self, text):
        super().__init__("timeout", text)


class LinkClosed(LinkError):
    """The device closed the connection."""

    def __init__(self, text="the device closed the connection"):
        super().__init__("closed", text)


class Reply:
    """A finished reply: ``ok`` flag, the closing line's text, the data lines."""

    def __init__(self, ok, text, data, line):
        self.ok = ok
        self.text = text
        self.data = data
        self.line = line

    def __repr__(self):
        return f"Reply(ok={self.ok!r}, text={self.text!r}, data={len(self.data)} lines)"


class Event:
    """An asynchronous line: kind ``*`` (event) or ``~`` (telemetry)."""

    def __init__(self, kind, text):
        self.kind = kind
        self.text = text

    @property
    def telemetry(self):
        return self.kind == "~"

    @property
    def fields(self):
        """Telemetry values, split at commas."""
        return self.text.split(",") if self.text else []

    def __repr__(self):
        return f"Event({self.kind!r}, {self.text!r})"


def auth_response(key, nonce):
    """HMAC-SHA256(key, nonce): the answer to a challenge (raw bytes)."""
    return hmac.new(bytes(key), bytes(nonce), hashlib.sha256).digest()


def parse_key(key):
    """A 32-byte key from bytes or a string of 64 hex digits."""
    if isinstance(key, str):
        text = key.strip()
        try:
            key = bytes.fromhex(text)
        except ValueError:
            raise LinkError("link", "key must be 64 hex digits") from None
    key = bytes(key)
    if len(key) != KEY_BYTES:
        raise LinkError("link", f"key must be {KEY_BYTES} bytes, got {len(key)}")
    return key


DEFAULT_TCP_PORT = 7777  # the configuration's tcp_port default


def split_host(text, default_port=DEFAULT_TCP_PORT):
    """HOST[:PORT] as (host, port); ValueError naming a bad port."""
    if ":" in text:
        host, port = text.rsplit(":", 1)
        # "²".isdigit() holds and int("²") raises: digits are ASCII ones
        if not (port.isascii() and port.isdigit()) or not 0 < int(port) < 65536:
            raise ValueError("--host: port %r is not a number 1-65535" % port)
        return host, int(port)
    return text, default_port


def udp_stop(host, port, timeout=1.0, every=0.1):
    """`stop` as a UDP datagram to the link port, sent again every `every`
    seconds until the device answers; the answer (``ok stopped: ...``).

    No client can keep this stop out (docs/host-link.md): it needs no
    session. Raises LinkTimeout when no answer came within timeout."""
    deadline = time.monotonic() + timeout
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.connect((host, port))
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise LinkTimeout(f"no answer to a UDP stop from {host}:{port} within {timeout:.1f} s")
            try:
                s.send(b"stop\n")
            except OSError:
                pass  # ICMP unreachable from an earlier datagram: try again
            s.settimeout(min(every, left))
            try:
                answer = s.recv(512).decode("ascii", "replace").strip()
            except socket.timeout:
                continue
            except OSError:
                time.sleep(min(every, max(0.0, deadline - time.monotonic())))
                continue
            if answer.startswith("ok stopped"):
                return answer
            raise LinkError("udp", f"unexpected answer to a UDP stop: {answer!r}")


def stored_name(name):
    """The name as the device stores it (case-insensitive: upper case)."""
    return check_name(name).upper()


def check_name(name):
    """The device's rule for names; raises LinkError naming the problem."""
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise LinkError("name", f"{name!r} is not 1-8 characters of A-Z a-z 0-9 _ -")
    return name


class _SocketTransport:
    def __init__(self, sock):
        self.sock = sock

    def send(self, data, timeout):
        self.sock.settimeout(timeout)
        try:
            self.sock.sendall(data)
        except socket.timeout:
            raise LinkTimeout(f"the device took no data for {timeout:.1f} s") from None
        except OSError as e:
            raise LinkClosed(f"send failed: {e}") from None

    def recv(self, timeout):
        """Bytes that arrived within timeout (b"" if none); LinkClosed at end of stream."""
        self.sock.settimeout(max(timeout, 0.0))  # 0: just look
        try:
            data = self.sock.recv(4096)
        except (socket.timeout, BlockingIOError):
            return b""
        except OSError as e:
            raise LinkClosed(f"receive failed: {e}") from None
        if not data:
            raise LinkClosed()
        return data

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


class _SerialTransport:
    def __init__(self, port):
        self.port = port

    def send(self, data, timeout):
        self.port.write_timeout = timeout
        try:
            self.port.write(data)
            self.port.flush()
        except Exception as e:  # serial.SerialTimeoutException, SerialException
            raise LinkTimeout(f"serial write failed: {e}") from None

    def recv(self, timeout):
        self.port.timeout = max(timeout, 0.0)
        try:
            waiting = self.port.in_waiting
            return self.port.read(max(1, waiting))
        except Exception as e:
            raise LinkClosed(f"serial read failed: {e}") from None

    def close(self):
        try:
            self.port.close()
        except Exception:
            pass


class Link:
    """One connection to the device's host link."""

    # The device closes a TCP session that sends no line for 30 s (2 min once
    # authenticated; docs/host-link.md): while waiting for a reply or an event,
    # a blank line (the protocol's keep-alive, never answered) goes out this often.
    KEEPALIVE_S = 10.0

    def __init__(self, transport, timeout=DEFAULT_TIMEOUT):
        self._t = transport
        self.timeout = timeout
        self._buf = bytearray()
        self._events = collections.deque()
        self._last_sent = time.monotonic()

    # --- opening

    @classmethod
    def tcp(cls, host, port, timeout=DEFAULT_TIMEOUT):
        try:
            sock = socket.create_connection((host, port), timeout=timeout)
        except socket.timeout:
            raise LinkTimeout(f"no connection to {host}:{port} within {timeout:.1f} s") from None
        except OSError as e:
            raise LinkError("link", f"cannot connect to {host}:{port}: {e}") from None
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return cls(_SocketTransport(sock), timeout)

    @classmethod
    def serial(cls, device, baud=115200, timeout=DEFAULT_TIMEOUT):
        import serial  # pyserial: only needed for this transport

        try:
            port = serial.Serial(device, baud, timeout=timeout, write_timeout=timeout)
        except serial.SerialException as e:
            raise LinkError("link", f"cannot open {device}: {e}") from None
        return cls(_SerialTransport(port), timeout)

    @classmethod
    def from_socket(cls, sock, timeout=DEFAULT_TIMEOUT):
        """Wrap a connected socket (tests use one end of a socketpair)."""
        return cls(_SocketTransport(sock), timeout)

    def close(self):
        self._t.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- lines

    def _deadline(self, timeout):
        return time.monotonic() + (self.timeout if timeout is None else timeout)

    def _read_line(self, deadline):
        """The next line from the device (without its line end), by deadline."""
        while True:
            nl = self._buf.find(b"\n")
            if nl >= 0:
                raw = bytes(self._buf[:nl])
                del self._buf[: nl + 1]
                return raw.rstrip(b"\r").decode("ascii", "replace")
            now = time.monotonic()
            left = deadline - now
            if left <= 0:
                raise LinkTimeout("no complete line from the device in time")
            if now - self._last_sent >= self.KEEPALIVE_S:
                self._send_raw(b"\n", self.timeout)
            self._buf += self._t.recv(min(left, 0.5, self.KEEPALIVE_S))

    def _queue_if_async(self, line):
        """Queue * and ~ lines; True when the line was one."""
        if line.startswith("* ") or line == "*":
            self._events.append(Event("*", line[2:]))
            return True
        if line.startswith("~ ") or line == "~":
            self._events.append(Event("~", line[2:]))
            return True
        return False

    def _read_reply(self, deadline):
        data = []
        while True:
            line = self._read_line(deadline)
            if self._queue_if_async(line):
                continue
            if line.startswith("| ") or line == "|":
                data.append(line[2:])
                continue
            if line == "ok" or line.startswith("ok "):
                return Reply(True, line[3:], data, line)
            if line.startswith("error "):
                body = line[len("error "):]
                kind, sep, text = body.partition(": ")
                if not sep:
                    kind, text = "device", body
                raise LinkError(kind, text, line)
            # Anything else is not part of the protocol: keep it as data, it may help.
            data.append(line)

    def _send_line(self, line, timeout=None):
        if "\n" in line or "\r" in line:
            raise LinkError("link", "a command is one line")
        if not all(" " <= ch <= "~" or ch == "\t" for ch in line):
            raise LinkError("link", f"command {line!r} holds characters that are not printable ASCII")
        encoded = line.encode("ascii")
        if len(encoded) > MAX_LINE:
            raise LinkError("link", f"command is {len(encoded)} characters, the device takes {MAX_LINE}")
        self._send_raw(encoded + b"\n", self.timeout if timeout is None else timeout)

    def _send_raw(self, data, timeout):
        self._t.send(data, timeout)
        self._last_sent = time.monotonic()

    def command(self, line, timeout=None):
        """Send one command, wait for its reply; LinkError if it ends in error."""
        deadline = self._deadline(timeout)
        self._send_line(line)
        return self._read_reply(deadline)

    # --- authentication

    def authenticate(self, key, timeout=None):
        """Challenge-response with the 32-byte pre-shared key (bytes or hex)."""
        key = parse_key(key)
        challenge = self.command("auth", timeout)
        words = challenge.text.split()
        if words[:1] == ["trusted:"]:
            return challenge  # the USB console needs none
        if len(words) != 2 or words[0] != "challenge":
            raise LinkError("auth", f"unexpected answer to auth: {challenge.line!r}")
        try:
            nonce = bytes.fromhex(words[1])
        except ValueError:
            raise LinkError("auth", f"challenge is not hex: {words[1]!r}") from None
        return self.command("auth " + auth_response(key, nonce).hex(), timeout)

    # --- upload

    def upload(self, name, data, progress=None, timeout=None, chunk=512, replace=False):
        """put NAME SIZE CRC32 [replace], then the bytes; returns the device's final reply.

        progress(sent, total) is called after each chunk. Raises LinkError
        with the device's reason (CRC, stall, the store's check) on failure;
        LinkError('exists') when NAME holds a different trajectory and
        replace is false (a replacement is always explicit)."""
        check_name(name)
        data = bytes(data)
        if not data:
            raise LinkError("args", "nothing to upload (0 bytes)")
        crc = zlib.crc32(data) & 0xFFFFFFFF
        ready = self.command(f"put {name} {len(data)} {crc:08x}" + (" replace" if replace else ""), timeout)
        if not ready.text.startswith("ready"):
            raise LinkError("upload", f"unexpected answer to put: {ready.line!r}")
        sent = 0
        step_timeout = self.timeout if timeout is None else timeout
        while sent < len(data):
            piece = data[sent : sent + chunk]
            self._t.send(piece, step_timeout)
            sent += len(piece)
            if progress is not None:
                progress(sent, len(data))
        return self._read_reply(self._deadline(timeout))

    # --- events

    def read_event(self, timeout=None):
        """The next * or ~ line, waiting up to timeout; None if none came."""
        deadline = self._deadline(timeout)
        while not self._events:
            try:
                line = self._read_line(deadline)
            except LinkTimeout:
                return None
            if not self._queue_if_async(line):
                # A reply line with no command waiting: keep it visible as an event.
                self._events.append(Event("?", line))
        return self._events.popleft()

    def events(self):
        """Every * and ~ line received so far, without waiting."""
        try:
            while True:
                self._buf += self._t.recv(0)
                if b"\n" not in self._buf:
                    break
                while b"\n" in self._buf:
                    line = self._read_line(time.monotonic() + 1.0)
                    if not self._queue_if_async(line):
                        self._events.append(Event("?", line))
        except LinkTimeout:
            pass
        out = list(self._events)
        self._events.clear()
        return out
