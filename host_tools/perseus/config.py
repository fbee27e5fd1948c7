"""The arm's configuration file (PERSEUS.CFG, docs/configuration.md) on the PC:
the host's reading of it, the device's own verdict, and a fresh commented file.

Runs on the lab's PC (`perseus config check|new`, `perseus check --config`).
parse() applies the device's rules (firmware/lib/settings/settings.cpp): an
entry the device would refuse is an error here too, naming the line, the key
and what was expected; test_config_agrees.py proves host and device agree on a
corpus. On top the host warns about what the device takes but a lab should
not: a weak link key, a mistyped key's nearest known one.
device_verdict() runs the firmware's parser itself (build/native/tools/config_check).
"""
import difflib
import json
import os
import re
import secrets
import subprocess
from dataclasses import dataclass, field
from typing import List

LINE_MAX = 128
BAUDS = (9600, 57600, 115200, 1000000, 2000000, 3000000)
BAUDS_NOT_ON_DUE = (4000000, 4500000)
LEGACY_MAX = 3600000 // (1024 - 1)

# key: (min, max) of a whole number; None: a key with its own rule
RANGES = {
    "wifi_ssid": None, "wifi_password": None, "tcp_port": (1, 65535), "link_key": None,
    "bus_baud": None, "ids": None, "control_hz": (10, 1000), "return_delay_us": (0, 508),
    "joint_limit_deg": (1, 90), "gripper_offset": (0, 3070), "max_velocity_cps": (1, 2389),
    "max_accel_cps2": (1, 20000), "approach_velocity_cps": (1, 2389), "tracking_limit": (1, 2048),
    "max_missed_replies": (1, 100), "step_tolerance": (1, 200), "step_timeout_ms": (100, 600000),
    "legacy_interval_ms": (1, LEGACY_MAX), "bus_watchdog_ms": (0, 2540), "log_keep": (0, 100),
    "root_offset_mm": (0, 500), "link0_mm": (10, 1000), "link1_mm": (10, 1000), "link2_mm": (10, 1000),
    "link_clearance_mm": (1, 500), "body_xmin_mm": (-2000, 2000), "body_xmax_mm": (-2000, 2000),
    "body_ymin_mm": (-2000, 2000), "body_ymax_mm": (-2000, 2000),
    "on_controller_lost": None, "torque_check": None,
}
# key: the words it takes (exactly, lower case)
WORDS = {"on_controller_lost": ("hold", "continue"), "torque_check": ("require", "warn")}
DEFAULTS = {"control_hz": 100, "max_velocity_cps": 2389, "approach_velocity_cps": 400,
            "bus_watchdog_ms": 200, "body_xmin_mm": -150, "body_xmax_mm": 150,
            "body_ymin_mm": -300, "body_ymax_mm": 0, "root_offset_mm": 40, "link1_mm": 100,
            "link_clearance_mm": 30}
MIN_KEY_DIGITS = 10   # distinct hex digits a random 64-digit key has (all 16 but for 1 in 10^5)


@dataclass
class Problem:
    line: int          # 0: the file as a whole
    key: str
    message: str
    severity: str      # "error" (the device refuses the entry), "note", "warning" (host only)

    def __str__(self):
        where = f"line {self.line}: " if self.line else ""
        key = f"{self.key}: " if self.key else ""
        return f"{where}{key}{self.message}"


@dataclass
class Report:
    source: str
    problems: List[Problem] = field(default_factory=list)
    values: dict = field(default_factory=dict)

    @property
    def errors(self):
        return [p for p in self.problems if p.severity == "error"]

    @property
    def warnings(self):
        return [p for p in self.problems if p.severity == "warning"]

    def refused(self):
        """(line, key) of every entry the device would refuse."""
        return sorted((p.line, p.key) for p in self.errors)


def _uint(v):
    return int(v) if re.fullmatch(r"[0-9]{1,9}", v) else None


def _int(v):
    return int(v) if re.fullmatch(r"-?[0-9]{1,9}", v) else None


def _value(raw):
    """(value, error) of the text after '=': quoted with \\" and \\\\ escapes, or up to '#'."""
    v = raw.lstrip(" \t")
    if v.startswith('"'):
        out, j, closed = [], 1, False
        while j < len(v):
            c = v[j]
            if c == "\\" and j + 1 < len(v) and v[j + 1] in '"\\':
                out.append(v[j + 1])
                j += 2
                continue
            if c == '"':
                closed = True
                break
            out.append(c)
            j += 1
        if not closed:
            return None, "missing closing '\"' (entry ignored)"
        rest = v[j + 1:].lstrip(" \t")
        if rest and not rest.startswith("#"):
            return None, "unexpected text after the closing '\"' (entry ignored)"
        return "".join(out), None
    return v.split("#", 1)[0].rstrip(" \t"), None


def _check_value(key, v):
    """The device's message for a value it refuses, or None."""
    if key == "wifi_ssid":
        return f"is {len(v)} characters long (expected at most 32)" if len(v) > 32 else None
    if key == "wifi_password":
        if v and not 8 <= len(v) <= 63:
            return f"is {len(v)} characters long (expected 8..63, or empty for an open network)"
        return None
    if key == "link_key":
        if not v:
            return None
        if len(v) != 64:
            return f"expected 64 hex digits (32 bytes), got {len(v)} characters"
        if not re.fullmatch(r"[0-9a-fA-F]{64}", v):
            return "is not 64 hex digits"
        if int(v, 16) == 0:
            return "all zeros is not a key (expected 64 random hex digits)"
        return None
    if key == "bus_baud":
        b = _uint(v)
        if b in BAUDS:
            return None
        why = "is beyond the Due's USART" if b in BAUDS_NOT_ON_DUE else "is not a Dynamixel rate"
        return f"'{v}' {why} (expected {', '.join(str(x) for x in BAUDS)})"
    if key == "ids":
        parts = [p for p in re.split(r"[ \t]*,[ \t]*|[ \t]+", v.strip(" \t"))]
        if v.rstrip(" \t").endswith(","):
            return "expected 4 IDs (R0 R1 R2 gripper), got a trailing ','"
        seen = []
        for p in parts:
            i = _uint(p)
            if i is None:
                return f"'{p}' is not an ID (expected four different IDs 0..252, e.g. 1,2,3,4)"
            if i > 252:
                return f"ID {i} is out of range (expected 0..252)"
            if i in seen:
                return f"ID {i} is given twice (expected four different IDs)"
            seen.append(i)
        return None if len(seen) == 4 else f"expected 4 IDs (R0 R1 R2 gripper), got {len(seen)}"
    if key in WORDS:
        return None if v in WORDS[key] else f"'{v}' is not {' or '.join(WORDS[key])}"
    lo, hi = RANGES[key]
    x = _int(v) if lo < 0 else _uint(v)
    if x is None:
        return f"'{v}' is not a whole number (expected {lo}..{hi})"
    if not lo <= x <= hi:
        tail = ": the file can only tighten the limit" if key == "joint_limit_deg" and x > hi else ""
        return f"{x} is out of range (expected {lo}..{hi}){tail}"
    if key == "return_delay_us" and x % 2:
        return f"{x} is odd (the servo counts in 2 us steps; expected an even 0..508)"
    if key == "bus_watchdog_ms" and x % 20:
        return f"{x} is not a multiple of 20 (expected 0 = off, or 20..2540 in steps of 20)"
    return None


def weak_key(v):
    """Why a link key the device takes is still a poor one, or None."""
    if len(set(v.lower())) < MIN_KEY_DIGITS:
        return (f"has only {len(set(v.lower()))} different hex digits: not random "
                "(`perseus config new` makes one)")
    return None


def parse(text, source="PERSEUS.CFG"):
    """Every problem of a configuration text, as the device and the host see it."""
    rep = Report(source)
    add = lambda line, key, msg, sev="error": rep.problems.append(Problem(line, key, msg, sev))
    first = {}
    for n, raw in enumerate(text.split("\n"), 1):
        if n == 1 and raw.startswith("\ufeff"):
            raw = raw[1:]
        if raw.endswith("\r"):
            raw = raw[:-1]
        stripped = raw.lstrip(" \t")
        if len(raw.encode("utf-8", "replace")) > LINE_MAX:
            add(n, "", f"line is longer than {LINE_MAX} bytes (ignored)")
            continue
        bad = next((i for i, c in enumerate(raw) if not (" " <= c <= "~" or c == "\t")), None)
        if bad is not None:
            add(n, "", f"character at column {bad + 1} is not printable ASCII (line ignored)")
            continue
        if not stripped or stripped.startswith("#"):
            continue
        m = re.match(r"([^=#\s]*)[ \t]*(=?)(.*)", stripped)
        key_raw, eq, rest = m.group(1), m.group(2), m.group(3)
        if not key_raw:
            add(n, "", "expected 'key = value', got no key before '='")
            continue
        if not eq:
            add(n, key_raw, "expected 'key = value' (no '=' after the key)")
            continue
        key = key_raw.lower()
        if key not in RANGES:
            near = difflib.get_close_matches(key, list(RANGES), n=1, cutoff=0.75)
            add(n, key_raw, "unknown key (the keys are listed in docs/configuration.md)"
                + (f"; did you mean {near[0]}?" if near else ""))
            continue
        value, err = _value(rest)
        if err:
            add(n, key, err)
            continue
        if key in first:
            add(n, key, f"given twice (first on line {first[key]}): neither is used, the default stays")
            rep.values.pop(key, None)
            continue
        first[key] = n
        why = _check_value(key, value)
        if why:
            add(n, key, why)
            continue
        rep.values[key] = value
        if key == "link_key" and value:
            weak = weak_key(value)
            if weak:
                add(n, key, weak, "warning")
    num = lambda k: int(rep.values[k]) if k in rep.values else DEFAULTS[k]
    line_of = lambda *ks: max(first.get(k, 0) for k in ks)
    for a, b in (("body_xmin_mm", "body_xmax_mm"), ("body_ymin_mm", "body_ymax_mm")):
        if num(a) >= num(b):
            add(max(line_of(a, b), 0), "", f"{a} {num(a)} is not below {b} {num(b)}: both keep their defaults")
    if num("approach_velocity_cps") > num("max_velocity_cps"):
        add(line_of("approach_velocity_cps"), "approach_velocity_cps",
            f"is above max_velocity_cps: using {num('max_velocity_cps')}", "note")
    if "link_key" not in rep.values or not rep.values["link_key"]:
        add(0, "link_key", "not set or invalid: TCP control refused (changing commands need a 64-hex-digit key)",
            "note")
    return rep


def read(path):
    with open(path, encoding="ascii", errors="replace", newline="") as f:
        return parse(f.read(), source=path)


def tool_path(build=None):
    build = build or os.environ.get("PERSEUS_BUILD") or os.path.join(
        os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "build", "native")
    return os.path.join(build, "tools", "config_check")


def device_verdict(paths, build=None):
    """{path: {"refused": N, "reports": [{line, severity, key, text}]}} from the firmware's
    own parser; None when the tool is not built (`make native`)."""
    tool = tool_path(build)
    if not os.path.exists(tool):
        return None
    p = subprocess.run([tool, "--json"] + list(paths), capture_output=True, text=True, timeout=60)
    if p.returncode not in (0, 1):
        raise RuntimeError(f"config_check failed ({p.returncode}): {p.stderr.strip()}")
    out = {}
    for line in p.stdout.splitlines():
        d = json.loads(line)
        out[d["file"]] = d
    return out


def new_key():
    return secrets.token_hex(32)


def template(key_hex, ssid="", password=""):
    """A commented PERSEUS.CFG with the key; every other entry at the device's default."""
    return f"""# PERSEUS.CFG: the arm's configuration, read at boot from the SD card's root
# (docs/configuration.md lists every key). One `key = value` per line, `#` comments.
# `perseus config check PERSEUS.CFG` gives the device's verdict before you copy it.

# WiFi: empty ssid = WiFi off (the USB console still works)
wifi_ssid = "{ssid}"
wifi_password = "{password}"
tcp_port = 7777

# the pre-shared key of the TCP link (64 hex digits); the PC keeps the same
# key in the key file written beside this one (--key-file for perseus push)
link_key = {key_hex}

# the servo bus: 9600, 57600, 115200, 1000000, 2000000 or 3000000
bus_baud = 1000000
# actuator IDs of R0, R1, R2 and the gripper
ids = 1,2,3,4
# control cycle rate, Hz (10..1000)
control_hz = 100

# safety: joint limit of R0-R2 in degrees (1..90; 90 is the cable limit),
# following error that faults a run (counts), missed replies that fault a run
joint_limit_deg = 90
tracking_limit = 200
max_missed_replies = 3

# run logs kept on the card (0..100; 0 = none)
log_keep = 20
"""
