"""The safety checks of docs/trajectory-format.md, applied to a Trajectory.

check() returns every violation, not just the first, with the device's unit,
order and words (traj_check.cpp; the format page's "Order and count"), so
host and arm agree on the verdict, the count and the first violation:
  ids          each channel's actuator ID is the expected one (when limits.ids is set)
  joint_limit  1024 <= count <= 3072 on R0..R2 (CW below, CCW above): one per channel and waypoint
  gripper      1 <= count <= 1025 on the gripper (likewise)
  range        the same unit for a count outside 0..4095 (not from a parsed file)
  wrap         no step of more than 2048 counts between neighbouring waypoints
  speed        peak |C'(t)| of the PCHIP curve, per segment and channel
  accel        peak |C''(t)| likewise
  collision    no link segment touches or enters the body box at the device's
               instants (each segment's waypoint and 7 inside it; the last
               waypoint): one per link and segment, at the first instant
  clearance    links L0 and L2 stay at least 0.03 m apart, same instants: one
               per segment, at the least gap
The peaks are computed in double in the format's order of operations, as the
device does, so a peak on a limit is judged alike. The host also samples
every sample_ms (2 ms): what only that finds is in check()'s .warnings, shown
by report(), not a violation (the device does not look there). The arm
geometry, the clearance and the body box are the device's defaults unless a
PERSEUS.CFG says otherwise: config_limits() reads its geometry keys exactly
as the firmware does (docs/configuration.md, "Arm geometry").
"""
import re
from dataclasses import dataclass, asdict, field
from typing import Optional

import numpy as np

from . import kinematics, timing, units
from .errors import FileFormatError
from .trajectory import Trajectory

CHANNELS = units.CHANNELS


@dataclass
class Limits:
    """Check limits; defaults are the device's (format doc)."""
    max_speed: float = 2389.0        # counts/s: 70 % of 50 rev/min at 12 V
    max_accel: float = 20000.0       # counts/s^2
    clearance: float = 0.03          # m between L0 and L2
    sample_ms: float = 2.0           # host sampling between waypoints
    device_samples: int = 7          # equally spaced instants inside a segment
    ids: Optional[tuple] = None      # expected actuator IDs; None: not checked
    geometry: kinematics.Geometry = field(default_factory=kinematics.Geometry)


# PERSEUS.CFG geometry keys: (Geometry field or "clearance", lowest, highest) in whole mm,
# the ranges of firmware/lib/settings/settings.cpp.
CONFIG_GEOMETRY_KEYS = {
    "root_offset_mm": ("root_offset", 0, 500),
    "link0_mm": ("l0", 10, 1000),
    "link1_mm": ("l1", 10, 1000),
    "link2_mm": ("l2", 10, 1000),
    "link_clearance_mm": ("clearance", 1, 500),
    "body_xmin_mm": ("body_xmin", -2000, 2000),
    "body_xmax_mm": ("body_xmax", -2000, 2000),
    "body_ymin_mm": ("body_ymin", -2000, 2000),
    "body_ymax_mm": ("body_ymax", -2000, 2000),
}


def config_limits(text, base=None, source="PERSEUS.CFG"):
    """Limits with the arm geometry, link clearance and body box of a PERSEUS.CFG
    text (the device's defaults for keys it does not set); other keys are the
    device's business and are skipped. A geometry entry the device would refuse
    is an error here, naming the line: a check must not run on a geometry the
    device does not use."""
    base = base or Limits()
    # an entry the device refuses keeps its default there: checking against
    # the file as written would judge a configuration the arm does not run
    from . import config
    refused = config.parse(text, source).errors
    if refused:
        raise FileFormatError(f"{len(refused)} entr{'y' if len(refused) == 1 else 'ies'} the device refuses: "
                              + "; ".join(str(p) for p in refused), None, source)
    mm = {}
    seen = {}
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if n == 1 and line.startswith("\ufeff"):
            line = line[1:]
        if not line or line.startswith("#") or "=" not in line:
            continue
        key, value = line.split("=", 1)
        key = key.strip().lower()
        if key not in CONFIG_GEOMETRY_KEYS:
            continue
        value = value.split("#", 1)[0].strip().strip('"')
        field_, lo, hi = CONFIG_GEOMETRY_KEYS[key]
        if key in seen:
            raise FileFormatError(f"{key} given twice (first on line {seen[key]})", n, source)
        seen[key] = n
        # the device's number syntax: digits, and a '-' only on the body-box keys
        if not re.fullmatch(r"-?[0-9]{1,9}" if lo < 0 else r"[0-9]{1,9}", value):
            raise FileFormatError(f"{key}: '{value}' is not a whole number of mm", n, source)
        v = int(value, 10)
        if not lo <= v <= hi:
            raise FileFormatError(f"{key}: {v} is out of range (expected {lo}..{hi})", n, source)
        mm[field_] = v
    geo = {f: getattr(base.geometry, f) for f in ("root_offset", "l0", "l1", "l2", "body_xmin",
                                                  "body_xmax", "body_ymin", "body_ymax")}
    geo.update({f: v / 1000.0 for f, v in mm.items() if f != "clearance"})
    for a, b in (("body_xmin", "body_xmax"), ("body_ymin", "body_ymax")):
        if geo[a] >= geo[b]:
            raise FileFormatError(f"{a}_mm {geo[a] * 1000:.0f} is not below {b}_mm "
                                  f"{geo[b] * 1000:.0f}", None, source)
    clearance = mm["clearance"] / 1000.0 if "clearance" in mm else base.clearance
    return Limits(max_speed=base.max_speed, max_accel=base.max_accel, clearance=clearance,
                  sample_ms=base.sample_ms, device_samples=base.device_samples, ids=base.ids,
                  geometry=kinematics.Geometry(**geo))


@dataclass
class Violation:
    """One broken rule, with where it happened."""
    check: str
    message: str
    waypoint: Optional[int] = None       # 0-based; for a segment, its first waypoint
    segment: bool = False                # between waypoint and waypoint + 1
    line: Optional[int] = None           # source line of the waypoint
    channel: Optional[str] = None        # R0, R1, R2, GRIP
    link: Optional[str] = None           # L0, L1, L2, or L0/L2
    direction: Optional[str] = None      # CW (below the limit) / CCW (above)
    t_ms: Optional[float] = None
    value: Optional[float] = None
    limit: Optional[float] = None

    def where(self):
        """'waypoint 3 (line 12)' or 'between waypoints 3 and 4 (lines 12-13)'."""
        if self.waypoint is None:
            return "file"
        if self.segment:
            s = f"between waypoints {self.waypoint} and {self.waypoint + 1}"
        else:
            s = f"waypoint {self.waypoint}"
        if self.line is not None:
            s += f" (line {self.line})"
        return s

    def __str__(self):
        """The check's name, the device's words, and the line: 'speed: waypoint 0-1: R0 ... (line 7)'."""
        return f"{self.check}: {self.message}" + (f" (line {self.line})" if self.line is not None else "")

    def to_dict(self):
        """Plain dict for --json."""
        d = asdict(self)
        d["where"] = self.where()
        return d


class Violations(list):
    """check()'s result: the violations, in the order of docs/trajectory-format.md
    ("Order and count"), which is the device's; `warnings` holds what only the
    host's finer sampling found (not violations: the device does not see them)."""
    warnings = ()


def check(traj: Trajectory, limits: Optional[Limits] = None):
    """Every violation of the format's rules in traj (empty: safe), in the
    device's order and with the device's count and words."""
    lim = limits or Limits()
    out = []
    if lim.ids is not None:
        for ch, (mine, want) in enumerate(zip(traj.ids, lim.ids)):
            if mine != want:
                out.append(Violation("ids", f"actuators: {DEVICE_NAMES[ch]} is ID {mine} in the file, "
                                            f"the device's is ID {want}",
                                     channel=CHANNELS[ch], value=mine, limit=want))
    out += _check_values(traj)
    out += _check_dynamics(traj, lim)
    out += _check_geometry(traj, lim)
    out.sort(key=_order)
    res = Violations(out)
    res.warnings = _sampled_warnings(traj, lim, out)
    return res


# the device's channel names in its words (traj_check.cpp)
DEVICE_NAMES = ("R0", "R1", "R2", "gripper")
_SEGMENT_KIND = {"wrap": 0, "speed": 1, "accel": 2}


def _order(v):
    """Sort key of the format's one order: waypoint by waypoint; at each the
    IDs (waypoint 0), the values per channel, the segment's wrap, speed and
    acceleration per channel, the collisions (by first instant, then link),
    the clearance."""
    if v.check == "ids":
        return (0, 0, CHANNELS.index(v.channel), 0)
    if v.check in _SEGMENT_KIND:
        return (v.waypoint, 2, CHANNELS.index(v.channel), _SEGMENT_KIND[v.check])
    if v.check == "collision":   # as found: instant by instant, then link
        return (v.waypoint, 3, v.t_ms, kinematics.LINKS.index(v.link))
    if v.check == "clearance":
        return (v.waypoint, 4, 0, 0)
    return (v.waypoint, 1, CHANNELS.index(v.channel), 0)


def _deg_text(count, joint):
    """A count's angle as the device words it: tenths of a degree rounded half
    away from zero, joints signed ("+90", "-12.5", "0")."""
    num = (count - (units.JOINT_ZERO if joint else 1)) * 3600
    mag = (abs(num) + 2048) // 4096
    sign = "-" if num < 0 and mag else ("+" if joint and mag else "")
    return f"{sign}{mag // 10}" + (f".{mag % 10}" if mag % 10 else "")


def _limit_text(x):
    """A limit as the device prints it (an integer)."""
    return str(int(x)) if float(x).is_integer() else f"{x}"


def _check_values(traj):
    """Per waypoint and channel, one violation when the count is outside the
    channel's range (joints 1024..3072, gripper 1..1025, never above 4095);
    per segment and channel, the wrap rule."""
    out = []
    for k, row in enumerate(traj.counts):
        line = traj.line_of(k)
        for ch, c in enumerate(row):
            grip = ch == units.GRIPPER
            lo, hi = (units.GRIPPER_MIN, units.GRIPPER_MAX) if grip else (units.JOINT_MIN, units.JOINT_MAX)
            hi = min(hi, 4095)
            if lo <= c <= hi:
                continue
            below = c < lo
            lim_c = lo if below else hi
            kind = "range" if not 0 <= c <= 4095 else ("gripper" if grip else "joint_limit")
            dirn = "CW" if below else "CCW"
            out.append(Violation(kind, f"waypoint {k}: {DEVICE_NAMES[ch]} at {c} beyond "
                                       f"{_deg_text(lim_c, not grip)} deg ({'min' if below else 'max'} "
                                       f"{lim_c}), {dirn}",
                                 k, line=line, channel=CHANNELS[ch], direction=dirn,
                                 t_ms=traj.t_ms[k], value=c, limit=lim_c))
    for k in range(traj.n - 1):
        for ch in range(4):
            step = traj.counts[k + 1][ch] - traj.counts[k][ch]
            if abs(step) > 2048:
                out.append(Violation("wrap", f"waypoint {k}: {DEVICE_NAMES[ch]} steps {step} counts to "
                                             "the next (more than 2048: wraps across 0/4095)",
                                     k, segment=True, line=traj.line_of(k),
                                     channel=CHANNELS[ch], value=step, limit=2048))
    return out


def _exact(x):
    """An integer time or count as a Python int (exact arithmetic), else the float."""
    return int(x) if float(x).is_integer() else float(x)


def check_tangent(t, c, k):
    """The PCHIP tangent at waypoint k (counts/ms) as the format's checks
    compute it: the weighted harmonic mean as an exact ratio of integers,
    then one IEEE double division (traj_check.cpp does the same)."""
    if k == 0 or k + 1 >= len(t):
        return 0.0
    h0, h1 = t[k] - t[k - 1], t[k + 1] - t[k]
    d0, d1 = c[k] - c[k - 1], c[k + 1] - c[k]
    if h0 <= 0 or h1 <= 0 or d0 == 0 or d1 == 0 or (d0 > 0) != (d1 > 0):
        return 0.0
    w1, w2 = 2 * h1 + h0, h1 + 2 * h0
    return float((w1 + w2) * d0 * d1) / float(w1 * d1 * h0 + w2 * d0 * h1)


def check_cubics(traj):
    """Per segment and channel, (base, c1, c2, c3) of C(s) = base + c1 s + c2 s^2
    + c3 s^3, in double, in the format's order of operations (the device's)."""
    t = [_exact(x) for x in traj.t_ms]
    out = []
    for k in range(traj.n - 1):
        row = []
        for ch in range(4):
            c = [row_[ch] for row_ in traj.counts]
            h = float(t[k + 1] - t[k])
            d = float(c[k + 1] - c[k])
            a = h * check_tangent(t, c, k)
            b = h * check_tangent(t, c, k + 1)
            row.append((float(c[k]), a, 3.0 * d - 2.0 * a - b, -2.0 * d + a + b))
        out.append(row)
    return out


def check_peaks(cubic, h_ms):
    """(peak |C'| counts/s, its s, peak |C''| counts/s^2) of one segment's cubic,
    bit for bit as traj_check.cpp computes them."""
    _, c1, c2, c3 = cubic
    h = float(h_ms)
    peak, at = abs(c1), 0.0
    v1 = abs(c1 + 2.0 * c2 + 3.0 * c3)
    if v1 > peak:
        peak, at = v1, 1.0
    if c3 != 0.0:
        sv = -c2 / (3.0 * c3)
        if 0.0 < sv < 1.0:
            v = abs(c1 + sv * (2.0 * c2 + 3.0 * c3 * sv))
            if v > peak:
                peak, at = v, sv
    b0, b1 = abs(2.0 * c2), abs(2.0 * c2 + 6.0 * c3)
    return peak * 1000.0 / h, at, (b0 if b0 > b1 else b1) * 1000000.0 / (h * h)


def _round_value(v):
    """The device's whole-number value of a peak: v + 0.5 truncated, saturating."""
    return int(v + 0.5) if v < 2.0e9 else 2000000000


def _check_dynamics(traj, lim):
    """Peak speed and acceleration of the interpolated motion per segment and channel."""
    out = []
    for k, row in enumerate(check_cubics(traj)):
        h = traj.t_ms[k + 1] - traj.t_ms[k]
        if h <= 0:
            continue
        for ch, cubic in enumerate(row):
            speed, s_peak, acc = check_peaks(cubic, h)
            name = DEVICE_NAMES[ch]
            where = f"waypoint {k}-{k + 1}: {name}"
            if speed > float(lim.max_speed):
                out.append(Violation("speed", f"{where} speed peaks at {_round_value(speed)} counts/s "
                                              f"(max {_limit_text(lim.max_speed)})",
                                     k, segment=True, line=traj.line_of(k), channel=CHANNELS[ch],
                                     t_ms=float(traj.t_ms[k] + s_peak * h), value=speed,
                                     limit=lim.max_speed))
            if acc > float(lim.max_accel):
                out.append(Violation("accel", f"{where} acceleration peaks at {_round_value(acc)} "
                                              f"counts/s^2 (max {_limit_text(lim.max_accel)})",
                                     k, segment=True, line=traj.line_of(k), channel=CHANNELS[ch],
                                     value=acc, limit=lim.max_accel))
    return out


def sample_times_ms(traj, lim=None):
    """The instants the host checks: waypoints, the device's 7 inside each
    segment and every sample_ms. Returns (times, segment index or -1 for a
    waypoint, waypoint index or -1)."""
    lim = lim or Limits()
    t = np.asarray(traj.t_ms, dtype=float)
    times = [t]
    seg = [np.full(len(t), -1)]
    wp = [np.arange(len(t))]
    frac = np.arange(1, lim.device_samples + 1) / (lim.device_samples + 1)
    for k in range(len(t) - 1):
        inner = t[k] + frac * (t[k + 1] - t[k])
        if lim.sample_ms > 0:
            grid = np.arange(np.ceil(t[k] / lim.sample_ms) * lim.sample_ms, t[k + 1],
                             lim.sample_ms)
            inner = np.concatenate([inner, grid[grid > t[k]]])
        times.append(inner)
        seg.append(np.full(len(inner), k))
        wp.append(np.full(len(inner), -1))
    return np.concatenate(times), np.concatenate(seg), np.concatenate(wp)


def _instant_text(k, i, samples):
    """'5' at a waypoint, '5+0.375' at instant i of `samples` in segment 5 (the device's words)."""
    if i == 0:
        return str(k)
    milli = (1000 * i + samples // 2) // samples
    return f"{k}+0." + f"{milli:03d}".rstrip("0")


def _poses(deg, lim):
    """(body hits (..., 3), L0-L2 gap) of joint angles in degrees."""
    pts = kinematics.fk_deg(deg, lim.geometry)
    return kinematics.body_collisions(pts, lim.geometry), kinematics.link_clearance(pts)


def _check_geometry(traj, lim):
    """Body collision per link and the L0/L2 clearance, at the device's
    instants: each segment's waypoint and the device_samples equally spaced
    instants inside it (one collision per link and segment, at the first
    instant; one clearance, at the least gap), and the last waypoint's pose."""
    out = []
    samples = lim.device_samples + 1
    s = np.arange(samples) / float(samples)
    cubics = check_cubics(traj)
    n = traj.n
    # goals at every instant, in the device's Horner order: (segments, instants, joints)
    counts = np.empty((n - 1, samples, 3))
    for k, row in enumerate(cubics):
        for j in range(3):
            base, c1, c2, c3 = row[j]
            counts[k, :, j] = base + s * (c1 + s * (c2 + s * c3))
    last = np.asarray(traj.counts[-1][:3], dtype=float)[None, :]
    hits_seg, gap_seg = _poses(units.joint_count_to_deg(counts), lim)
    hits_last, gap_last = _poses(units.joint_count_to_deg(last), lim)
    need_um = _round_value(lim.clearance * 1e6)
    for k in range(n):
        if k < n - 1:
            hits, gaps, h = hits_seg[k], gap_seg[k], traj.t_ms[k + 1] - traj.t_ms[k]
        else:
            hits, gaps, h = hits_last, gap_last, 0
        for j, link in enumerate(kinematics.LINKS):
            where = np.nonzero(hits[:, j])[0]
            if len(where):
                i = int(where[0])
                out.append(Violation("collision", f"waypoint {_instant_text(k, i, samples)}: link {link} "
                                                  "enters the body box",
                                     k, segment=i > 0, line=traj.line_of(k), link=link,
                                     t_ms=float(traj.t_ms[k] + h * i / samples)))
        # in whole um, first instant of the least: as the device (a gap that is
        # the same at every instant is then the same instant on both sides)
        gaps_um = [_round_value(float(g) * 1e6) for g in gaps]
        i = int(np.argmin(gaps_um))
        um = gaps_um[i]
        if um < need_um:
            out.append(Violation("clearance", f"waypoint {_instant_text(k, i, samples)}: links L0 and L2 "
                                              f"are {_mm_text(um)} mm apart (min {_mm_text(need_um)} mm)",
                                 k, segment=i > 0, line=traj.line_of(k), link="L0/L2",
                                 t_ms=float(traj.t_ms[k] + h * i / samples), value=float(gaps[i]),
                                 limit=lim.clearance))
    return out


def _mm_text(um):
    """um as mm with one decimal, rounded half up (the device's words)."""
    tenths = (max(um, 0) + 50) // 100
    return f"{tenths // 10}.{tenths % 10}"


def _sampled_warnings(traj, lim, found):
    """What the host's sampling every sample_ms finds in a segment where the
    device's instants found nothing of that kind: a body contact or a gap
    below the clearance between the device's instants. Not a violation (the
    device does not look there, and both sides must agree); the report shows
    it so that a waypoint can be added."""
    if lim.sample_ms <= 0 or traj.n < 2:
        return []
    times, seg, _ = sample_times_ms(traj, lim)
    inner = seg >= 0
    times, seg = times[inner], seg[inner]
    goals = traj.commanded(times)[:, :3]   # the goals sent
    hits, gaps = _poses(units.joint_count_to_deg(np.asarray(goals, dtype=float)), lim)
    seen = {(v.check, v.waypoint, v.link) for v in found}
    out = []
    for j, link in enumerate(kinematics.LINKS):
        for k in np.unique(seg[hits[:, j]]):
            k = int(k)
            if ("collision", k, link) in seen:
                continue
            first = float(times[hits[:, j] & (seg == k)].min())
            out.append(Violation("collision", f"between waypoints {k} and {k + 1}: link {link} touches the "
                                              f"body box at t = {first:.0f} ms, between the device's "
                                              "instants (it does not see it: add a waypoint there)",
                                 k, segment=True, line=traj.line_of(k), link=link, t_ms=first))
    for k in np.unique(seg[gaps < lim.clearance]):
        k = int(k)
        if ("clearance", k, "L0/L2") in seen:
            continue
        sel = (seg == k) & (gaps < lim.clearance)
        i = np.nonzero(sel)[0][np.argmin(gaps[sel])]
        out.append(Violation("clearance", f"between waypoints {k} and {k + 1}: links L0 and L2 come within "
                                          f"{gaps[i] * 1000:.1f} mm at t = {times[i]:.0f} ms, between the "
                                          "device's instants (it does not see it: add a waypoint there)",
                             k, segment=True, line=traj.line_of(k), link="L0/L2", t_ms=float(times[i]),
                             value=float(gaps[i]), limit=lim.clearance))
    return out


def waypoint_only_collisions(traj, geo=kinematics.GEOMETRY):
    """The weaker check (waypoints only) — used by tests to show what it misses."""
    deg = np.array([[units.joint_count_to_deg(r[ch]) for ch in range(3)] for r in traj.counts])
    return kinematics.body_collisions(kinematics.fk_deg(deg, geo), geo)


def report(traj, violations, limits=None):
    """Human-readable report text."""
    lines = [f"{traj.source or '<trajectory>'}: {traj.n} waypoints, "
             f"{traj.duration_ms / 1000:.3f} s{' (legacy timing)' if traj.legacy else ''}"]
    if not violations:
        lines.append("SAFE: no violation")
    else:
        lines.append(summary(violations))
        lines += ["  " + str(v) for v in violations]
    lines += ["  warning: " + str(w) for w in getattr(violations, "warnings", ())]
    return "\n".join(lines)


def summary(violations):
    """The verdict line, in the device's words for the count and the first
    violation: 'UNSAFE: 11 violations, first: waypoint 5-6: R0 speed ...'."""
    if not violations:
        return "SAFE: no violation"
    n = len(violations)
    return f"UNSAFE: {n} violation{': ' if n == 1 else 's, first: '}{violations[0].message}"


def report_dict(traj, violations):
    """Report as a dict for --json."""
    return {"source": traj.source, "waypoints": traj.n, "duration_ms": traj.duration_ms,
            "legacy": traj.legacy, "safe": not violations,
            "summary": summary(violations),
            "violations": [v.to_dict() for v in violations],
            "warnings": [w.to_dict() for w in getattr(violations, "warnings", ())]}


def torque_violations(traj, torque):
    """Violations ("torque") of a TorqueReport (perseus.dynamics.torque): one per joint
    beyond the servo's torque-speed curve, at the time of its worst excess."""
    out = []
    t = traj.times_s()
    for j in torque.joints:
        if j.worst_fraction <= 1.0:
            continue
        k = int(min(max(np.searchsorted(t, j.worst_t_s, side="right") - 1, 0), max(traj.n - 2, 0)))
        out.append(Violation("torque", f"{j.joint} needs {j.worst_required_nm:.2f} N m at "
                                       f"t = {j.worst_t_s:.3f} s ({j.worst_setting}); the servo gives "
                                       f"{j.worst_available_nm:.2f} N m at that speed "
                                       f"({100 * j.worst_fraction:.0f} % of its curve): INFEASIBLE",
                             k, segment=traj.n > 1, line=traj.line_of(k), channel=j.joint,
                             t_ms=j.worst_t_s * 1000.0, value=j.worst_required_nm,
                             limit=j.worst_available_nm))
    return out


def torque_line_status(traj):
    """What the file's own '# torque-check' comment line says and whether it is for
    these waypoints (None if the file has no such line)."""
    from .dynamics.torque import COMMENT_TAG, waypoint_crc
    for c in traj.comments:
        if c.startswith(COMMENT_TAG):
            words = c.split()
            crc = words[words.index("crc") + 1] if "crc" in words[:-1] else None
            if crc != "%08x" % waypoint_crc(traj):
                return (f"the file's '{COMMENT_TAG}' line is not for these waypoints (crc {crc}, "
                        f"the waypoints give {waypoint_crc(traj):08x}): it was edited after generation")
            return f"the file's '{COMMENT_TAG}' line matches its waypoints: {c}"
    return None
