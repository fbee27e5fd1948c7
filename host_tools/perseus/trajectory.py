"""The trajectory type and its two file formats: PTRJ 1 and legacy.

docs/trajectory-format.md is normative; every grammar rule there is a
FileFormatError here that names the line (1-based) and what was expected.
Value rules (limits, wrap) are not parse errors: check.check() reports them,
all of them, so a file with bad counts still reads and can be diagnosed.
"""
import os
import re
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from .errors import FileFormatError
from . import timing

MAX_LINE = 96
MAX_WAYPOINTS = 1024
MIN_WAYPOINTS = 2
MAX_DURATION_MS = 3_600_000
MAX_DIGITS = 7
MAX_ID = 252
DEFAULT_IDS = (1, 2, 3, 4)
LEGACY_INTERVAL_MS = 200          # the device's legacy_interval_ms default
NAME_RE = re.compile(r"[A-Za-z0-9_-]{1,8}")
INT_RE = re.compile(r"[0-9]{1,%d}" % MAX_DIGITS)


@dataclass
class Trajectory:
    """Timed waypoints of the four channels (R0, R1, R2, gripper) in counts."""
    t_ms: List[int]                      # one per waypoint, from 0
    counts: List[List[int]]              # one [R0, R1, R2, GRIP] per waypoint
    ids: tuple = DEFAULT_IDS
    name: str = ""
    legacy: bool = False
    lines: Optional[List[int]] = None    # source line of each waypoint, if read
    source: str = ""
    comments: List[str] = field(default_factory=list)

    @property
    def n(self):
        """Number of waypoints."""
        return len(self.t_ms)

    @property
    def duration_ms(self):
        """Time of the last waypoint: the planned duration of the motion."""
        return self.t_ms[-1] if self.t_ms else 0

    def times_s(self):
        """Waypoint times in seconds, as a numpy array."""
        return np.asarray(self.t_ms, dtype=float) / 1000.0

    def channel(self, ch):
        """Counts of one channel (0..3) as a numpy array."""
        return np.asarray([row[ch] for row in self.counts], dtype=float)

    def line_of(self, k):
        """Source line of waypoint k, or None."""
        return self.lines[k] if self.lines and 0 <= k < len(self.lines) else None

    def commanded(self, t_ms):
        """The goals the firmware sends at time(s) t_ms: PCHIP, rounded.

        Returns an int array of shape (len(t_ms), 4) (or (4,) for a scalar)."""
        scalar = np.ndim(t_ms) == 0
        tq = np.atleast_1d(np.asarray(t_ms, dtype=float)) / 1000.0
        ts = self.times_s()
        out = np.stack([timing.round_goal(timing.pchip_eval(ts, self.channel(ch), tq))
                        for ch in range(4)], axis=1)
        return out[0] if scalar else out

    def curve(self, t_ms, derivative=0):
        """Unrounded PCHIP value (or derivative per second) of every channel."""
        tq = np.atleast_1d(np.asarray(t_ms, dtype=float)) / 1000.0
        ts = self.times_s()
        return np.stack([timing.pchip_eval(ts, self.channel(ch), tq, derivative)
                         for ch in range(4)], axis=1)


# --- reading -------------------------------------------------------------

def _split_lines(data, source, max_line=MAX_LINE):
    """Yield (line_number, text) after the byte and length rules (no length
    limit when max_line is None: a legacy line holds 4*N numbers)."""
    if isinstance(data, str):
        try:
            data = data.encode("ascii")
        except UnicodeEncodeError as e:
            lineno = data[:e.start].count("\n") + 1
            raise FileFormatError(f"non-ASCII character {data[e.start]!r}", lineno, source)
    raw = data.split(b"\n")
    if raw and raw[-1] == b"":
        raw.pop()                           # the final LF ends the last line
    for i, line in enumerate(raw, start=1):
        if line.endswith(b"\r"):
            line = line[:-1]                # CR before LF is part of the line end
        for col, b in enumerate(line, start=1):
            if b == 0x0D:
                raise FileFormatError(f"column {col}: a CR is allowed only just before the LF",
                                      i, source)
            if not (0x20 <= b <= 0x7E or b == 0x09):
                raise FileFormatError(f"column {col}: byte 0x{b:02X} is not printable ASCII",
                                      i, source)
        if max_line is not None and len(line) > max_line:
            raise FileFormatError(f"line is {len(line)} bytes long, at most {max_line} allowed",
                                  i, source)
        yield i, line.decode("ascii")


def _fields(text):
    """The fields of a line, comment removed."""
    return text.split("#", 1)[0].split()


def _int(tok, what, lineno, source):
    """Parse a PTRJ integer: digits only, at most 7."""
    if not INT_RE.fullmatch(tok):
        if tok[:1] in "+-" and tok[1:].isdigit():
            why = "no sign allowed"
        elif tok.isdigit():
            why = f"more than {MAX_DIGITS} digits"
        else:
            why = "decimal digits only"
        raise FileFormatError(f"{what}: expected an integer, got {tok!r} ({why})", lineno, source)
    return int(tok)


def _first_content(data):
    """First non-blank character of the file (str or bytes), or ''."""
    if isinstance(data, bytes):
        data = data.decode("latin-1")
    s = data.lstrip(" \t\r\n")
    return s[:1]


def is_legacy(data):
    """Legacy when the first non-blank character is a digit."""
    return _first_content(data).isdigit()


def parse_ptrj(data, source="<text>"):
    """Parse PTRJ 1 text or bytes into a Trajectory (FileFormatError if bad)."""
    state = "magic"
    header = {}
    n_expected = None
    t_ms, counts, lines = [], [], []
    comments = []
    last_line = 0
    for lineno, text in _split_lines(data, source):
        last_line = lineno
        f = _fields(text)
        if not f:
            if state == "header" and text.lstrip().startswith("#"):
                comments.append(text.lstrip()[1:].strip())
            continue
        if state == "magic":
            if f[0] != "PTRJ":
                raise FileFormatError(f"expected the magic line 'PTRJ 1', got {f[0]!r}",
                                      lineno, source)
            if len(f) != 2:
                raise FileFormatError("magic line must be exactly 'PTRJ 1'", lineno, source)
            if f[1] != "1":
                raise FileFormatError(f"unsupported PTRJ version {f[1]!r} (only 1 is known)",
                                      lineno, source)
            state = "header"
            continue
        if state == "after_end":
            raise FileFormatError(f"only blank or comment lines may follow 'end', got {f[0]!r}",
                                  lineno, source)
        if f[0] == "end":
            if len(f) != 1:
                raise FileFormatError("'end' takes no fields", lineno, source)
            if n_expected is None:
                _require_header(header, lineno, source)
                n_expected = header["waypoints"]
            if len(t_ms) != n_expected:
                raise FileFormatError(f"'waypoints {n_expected}' but {len(t_ms)} data lines "
                                      "before 'end'", lineno, source)
            state = "after_end"
            continue
        if f[0][:1].isdigit() or f[0][:1] in "+-":
            # a data line
            if state == "header":
                _require_header(header, lineno, source)
                n_expected = header["waypoints"]
                state = "data"
            if len(t_ms) >= n_expected:
                raise FileFormatError(f"more data lines than 'waypoints {n_expected}' "
                                      "(expected 'end')", lineno, source)
            if len(f) != 5:
                raise FileFormatError(f"data line needs 5 fields 'T C0 C1 C2 C3', got {len(f)}",
                                      lineno, source)
            t = _int(f[0], "time", lineno, source)
            row = [_int(tok, f"{ch} count", lineno, source)
                   for tok, ch in zip(f[1:], ("R0", "R1", "R2", "gripper"))]
            for c, ch in zip(row, ("R0", "R1", "R2", "gripper")):
                # as the device's parser: a goal outside the encoder's range is no count at all
                if c > 4095:
                    raise FileFormatError(f"{ch} count {c} is not a position (expected 0..4095)",
                                          lineno, source)
            k = len(t_ms)
            if k == 0 and t != 0:
                raise FileFormatError(f"the first waypoint must be at time 0, got {t}",
                                      lineno, source)
            if k > 0 and t < t_ms[-1] + 1:
                raise FileFormatError(f"time {t} ms is not at least 1 ms after the previous "
                                      f"waypoint's {t_ms[-1]} ms", lineno, source)
            if t > MAX_DURATION_MS:
                raise FileFormatError(f"time {t} ms is beyond the longest maneuver "
                                      f"({MAX_DURATION_MS} ms)", lineno, source)
            t_ms.append(t)
            counts.append(row)
            lines.append(lineno)
            continue
        if state != "header":
            raise FileFormatError(f"header line {f[0]!r} after the data lines began "
                                  "(expected a data line or 'end')", lineno, source)
        _header_line(f, header, lineno, source)
    if state == "magic":
        raise FileFormatError("empty file: expected the magic line 'PTRJ 1'", None, source)
    if state != "after_end":
        raise FileFormatError("truncated file: no 'end' line", last_line + 1, source)
    return Trajectory(t_ms=t_ms, counts=counts, ids=tuple(header["actuators"]),
                      name=header.get("name", ""), legacy=False, lines=lines,
                      source=source, comments=comments)


def _require_header(header, lineno, source):
    """The required header lines must be present before the data."""
    missing = [k for k in ("actuators", "units", "waypoints") if k not in header]
    if missing:
        raise FileFormatError("missing required header line(s) before the data: "
                              + ", ".join(missing), lineno, source)


def _header_line(f, header, lineno, source):
    """Parse one header line into header (each keyword at most once)."""
    key = f[0]
    if key not in ("name", "actuators", "units", "waypoints"):
        raise FileFormatError(f"unknown header keyword {key!r} (expected name, actuators, "
                              "units or waypoints)", lineno, source)
    if key in header:
        raise FileFormatError(f"header {key!r} given twice", lineno, source)
    args = f[1:]
    if key == "name":
        if len(args) != 1 or not NAME_RE.fullmatch(args[0]):
            raise FileFormatError("name: expected 1-8 characters from A-Z a-z 0-9 _ -",
                                  lineno, source)
        header["name"] = args[0]
    elif key == "actuators":
        if len(args) != 4:
            raise FileFormatError(f"actuators: expected 4 IDs (R0 R1 R2 gripper), got {len(args)}",
                                  lineno, source)
        ids = [_int(a, "actuator ID", lineno, source) for a in args]
        for i in ids:
            if i > MAX_ID:
                raise FileFormatError(f"actuators: ID {i} out of range 0-{MAX_ID}", lineno, source)
        if len(set(ids)) != 4:
            raise FileFormatError("actuators: the 4 IDs must all be different", lineno, source)
        header["actuators"] = ids
    elif key == "units":
        if args != ["ms", "count"]:
            raise FileFormatError("units: expected 'units ms count' (the only units of "
                                  f"version 1), got {' '.join(args)!r}", lineno, source)
        header["units"] = True
    elif key == "waypoints":
        if len(args) != 1:
            raise FileFormatError("waypoints: expected one integer", lineno, source)
        n = _int(args[0], "waypoints", lineno, source)
        if not MIN_WAYPOINTS <= n <= MAX_WAYPOINTS:
            raise FileFormatError(f"waypoints: {n} out of range {MIN_WAYPOINTS}-{MAX_WAYPOINTS}",
                                  lineno, source)
        header["waypoints"] = n


def legacy_times(n, interval_ms=None, duration_ms=None):
    """Waypoint times for a legacy file: equal spacing, from the interval or
    the total duration (default: the device's 200 ms)."""
    if duration_ms is not None:
        return [int(round(k * duration_ms / (n - 1))) for k in range(n)]
    step = LEGACY_INTERVAL_MS if interval_ms is None else interval_ms
    return [k * step for k in range(n)]


def parse_legacy(data, source="<text>", interval_ms=None, duration_ms=None, ids=DEFAULT_IDS):
    """Parse a legacy line (4*N integers, motor-major) into a Trajectory."""
    values = None
    vline = None
    for lineno, text in _split_lines(data, source, max_line=None):
        toks = text.split()
        if not toks:
            continue
        if values is not None:
            raise FileFormatError("a legacy file is one line of integers; found a second "
                                  "non-blank line", lineno, source)
        values = []
        for i, tok in enumerate(toks, start=1):
            v = _int(tok, f"value {i}", lineno, source)
            if v > 4095:   # as the device: a goal is a count, 0..4095 (docs/trajectory-format.md)
                raise FileFormatError(f"legacy file: number {i} ({v}) is out of range "
                                      "(expected 0..4095)", lineno, source)
            values.append(v)
        vline = lineno
    if not values:
        raise FileFormatError("empty legacy file", None, source)
    if len(values) % 4:
        raise FileFormatError(f"{len(values)} values is not a multiple of 4 "
                              "(R0, R1, R2, gripper for each state)", vline, source)
    n = len(values) // 4
    if not MIN_WAYPOINTS <= n <= MAX_WAYPOINTS:
        raise FileFormatError(f"{n} states out of range {MIN_WAYPOINTS}-{MAX_WAYPOINTS}",
                              vline, source)
    t = legacy_times(n, interval_ms, duration_ms)
    if t[-1] > MAX_DURATION_MS:
        raise FileFormatError(f"timing gives {t[-1]} ms, beyond {MAX_DURATION_MS} ms", None, source)
    if any(b - a < 1 for a, b in zip(t, t[1:])):
        raise FileFormatError("timing puts two states less than 1 ms apart", None, source)
    counts = [[values[ch * n + k] for ch in range(4)] for k in range(n)]
    return Trajectory(t_ms=t, counts=counts, ids=tuple(ids), legacy=True,
                      lines=[vline] * n, source=source)


def _looks_like_path(s):
    """A str is a path unless it is clearly file text."""
    if not isinstance(s, str) or "\n" in s or not s.strip():
        return False
    if os.path.exists(s):
        return True
    stripped = s.lstrip()
    return not (stripped.startswith("PTRJ") or (stripped[:1].isdigit() and " " in stripped))


def read(path_or_text, interval_ms=None, duration_ms=None, source=None):
    """Read a trajectory from a path, bytes or text; PTRJ or legacy (auto).

    A str containing a newline, or starting with 'PTRJ' or a digit, is taken
    as the file's text; any other str is a path. Legacy timing: interval_ms or
    duration_ms (default 200 ms spacing, as the device)."""
    data = path_or_text
    if isinstance(path_or_text, os.PathLike) or _looks_like_path(path_or_text):
        path = os.fspath(path_or_text)
        source = source or path
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError as e:
            raise FileFormatError(f"cannot read: {e.strerror}", None, path) from None
    source = source or "<text>"
    if is_legacy(data):
        return parse_legacy(data, source, interval_ms, duration_ms)
    return parse_ptrj(data, source)


# --- writing -------------------------------------------------------------

def write_ptrj(traj, comments=None):
    """PTRJ 1 text of a trajectory (every line within 96 bytes)."""
    out = ["PTRJ 1"]
    for c in (comments if comments is not None else traj.comments):
        out.append(("# " + c)[:MAX_LINE])
    if traj.name:
        out.append(f"name {traj.name}")
    out.append("actuators " + " ".join(str(i) for i in traj.ids))
    out.append("units ms count")
    out.append(f"waypoints {traj.n}")
    out.append("#    t_ms    R0    R1    R2  GRIP")
    for t, row in zip(traj.t_ms, traj.counts):
        out.append(f"{t:9d} {row[0]:5d} {row[1]:5d} {row[2]:5d} {row[3]:5d}")
    out.append("end")
    return "\n".join(out) + "\n"


def write_legacy(traj):
    """Legacy text: one line of 4*N integers, motor-major."""
    vals = [traj.counts[k][ch] for ch in range(4) for k in range(traj.n)]
    return " ".join(str(v) for v in vals) + "\n"
