"""The safety checks of docs/trajectory-format.md, applied to a Trajectory.

check() returns every violation, not just the first. Checks:
  ids          the actuator IDs are the expected ones (when limits.ids is set)
  range        0 <= count <= 4095 on every channel
  joint_limit  1024 <= count <= 3072 on R0..R2 (CW below, CCW above)
  gripper      1 <= count <= 1025 on the gripper (CW below, CCW above)
  wrap         no step of more than 2048 counts between neighbouring waypoints
  speed        peak |C'(t)| of the PCHIP curve of every segment and channel
  accel        peak |C''(t)| likewise
  collision    no link segment touches or enters the body box, at every
               waypoint, at 7 equally spaced instants inside every segment
               (what the device samples) and every 2 ms (host)
  clearance    links L0 and L2 stay at least 0.03 m apart, same instants
  torque       (host only, torque_violations) every joint within the servo's
               torque-speed curve by inverse dynamics (perseus/dynamics/torque.py)
Collision and clearance are evaluated on the goals the firmware sends
(PCHIP rounded to whole counts). The arm geometry, the clearance and the body
box are the device's defaults unless a PERSEUS.CFG says otherwise:
config_limits() reads its geometry keys exactly as the firmware does
(docs/configuration.md, "Arm geometry").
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
        return f"{self.check}: {self.where()}: {self.message}"

    def to_dict(self):
        """Plain dict for --json."""
        d = asdict(self)
        d["where"] = self.where()
        return d


def check(traj: Trajectory, limits: Optional[Limits] = None):
    """Every violation of the format's rules in traj (empty list: safe)."""
    lim = limits or Limits()
    out = []
    if lim.ids is not None and tuple(traj.ids) != tuple(lim.ids):
        out.append(Violation("ids", f"actuator IDs {list(traj.ids)} are not the configured "
                                    f"{list(lim.ids)}"))
    out += _check_values(traj)
    out += _check_dynamics(traj, lim)
    out += _check_geometry(traj, lim)
    return out


def _check_values(traj):
    """Per-waypoint count ranges and the wrap rule."""
    out = []
    for k, row in enumerate(traj.counts):
        line = traj.line_of(k)
        for ch, c in enumerate(row):
            name = CHANNELS[ch]
            if not 0 <= c <= 4095:
                out.append(Violation("range", f"{name} count {c} outside 0..4095",
                                     k, line=line, channel=name, value=c,
                                     direction="CW" if c < 0 else "CCW"))
            if ch == units.GRIPPER:
                lo, hi, kind, what = units.GRIPPER_MIN, units.GRIPPER_MAX, "gripper", "gripper range"
            else:
                lo, hi, kind, what = units.JOINT_MIN, units.JOINT_MAX, "joint_limit", "joint limit"
            if c < lo or c > hi:
                deg = units.count_to_deg(ch, c)
                lim_c, cmp_, dirn = (lo, "below", "CW") if c < lo else (hi, "above", "CCW")
                out.append(Violation(kind, f"{name} count {c} ({deg:.1f} deg) {cmp_} the {what} "
                                           f"{lim_c} ({units.count_to_deg(ch, lim_c):.0f} deg), "
                                           f"direction {dirn}",
                                     k, line=line, channel=name, direction=dirn,
                                     t_ms=traj.t_ms[k], value=c, limit=lim_c))
    for k in range(traj.n - 1):
        for ch in range(4):
            step = traj.counts[k + 1][ch] - traj.counts[k][ch]
            if abs(step) > 2048:
                out.append(Violation("wrap", f"{CHANNELS[ch]} steps {step:+d} counts to the next "
                                             "waypoint (more than 2048: the goal would wrap "
                                             "across 0/4095)",
                                     k, segment=True, line=traj.line_of(k),
                                     channel=CHANNELS[ch], value=step, limit=2048))
    return out


def _check_dynamics(traj, lim):
    """Peak speed and acceleration of the interpolated motion per segment."""
    out = []
    t = traj.times_s()
    for ch in range(4):
        c = traj.channel(ch)
        speed, acc, t_peak = timing.segment_peaks(t, c)
        name = CHANNELS[ch]
        for k in np.nonzero(speed > lim.max_speed + 1e-9)[0]:
            out.append(Violation("speed", f"{name} reaches {speed[k]:.0f} counts/s, above "
                                          f"{lim.max_speed:.0f} counts/s",
                                 int(k), segment=True, line=traj.line_of(int(k)),
                                 channel=name, t_ms=float(t_peak[k] * 1000),
                                 value=float(speed[k]), limit=lim.max_speed))
        for k in np.nonzero(acc > lim.max_accel + 1e-9)[0]:
            out.append(Violation("accel", f"{name} reaches {acc[k]:.0f} counts/s^2, above "
                                          f"{lim.max_accel:.0f} counts/s^2",
                                 int(k), segment=True, line=traj.line_of(int(k)),
                                 channel=name, value=float(acc[k]), limit=lim.max_accel))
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


def _check_geometry(traj, lim):
    """Body collision of every link segment and the L0/L2 clearance."""
    out = []
    times, seg, wp = sample_times_ms(traj, lim)
    hits = np.zeros((len(times), 3), dtype=bool)
    clear = np.zeros(len(times))
    chunk = 200_000
    for i in range(0, len(times), chunk):
        goals = traj.commanded(times[i:i + chunk])
        deg = np.stack([units.joint_count_to_deg(goals[:, ch]) for ch in range(3)], axis=1)
        pts = kinematics.fk_deg(deg, lim.geometry)
        hits[i:i + chunk] = kinematics.body_collisions(pts, lim.geometry)
        clear[i:i + chunk] = kinematics.link_clearance(pts)
    for j, link in enumerate(kinematics.LINKS):
        for k in np.nonzero(hits[:, j] & (wp >= 0))[0]:
            w = int(wp[k])
            out.append(Violation("collision", f"link {link} touches or enters the body box",
                                 w, line=traj.line_of(w), link=link, t_ms=float(times[k])))
        bad = hits[:, j] & (seg >= 0)
        for s in np.unique(seg[bad]):
            first = times[bad & (seg == s)].min()
            out.append(Violation("collision", f"link {link} touches or enters the body box "
                                              f"during the motion (first at t = {first:.0f} ms)",
                                 int(s), segment=True, line=traj.line_of(int(s)), link=link,
                                 t_ms=float(first)))
    low = clear < lim.clearance - 1e-12
    for k in np.nonzero(low & (wp >= 0))[0]:
        w = int(wp[k])
        out.append(Violation("clearance", f"links L0 and L2 are {clear[k] * 1000:.1f} mm apart, "
                                          f"less than {lim.clearance * 1000:.0f} mm",
                             w, line=traj.line_of(w), link="L0/L2", t_ms=float(times[k]),
                             value=float(clear[k]), limit=lim.clearance))
    for s in np.unique(seg[low & (seg >= 0)]):
        sel = low & (seg == s)
        i = np.nonzero(sel)[0][np.argmin(clear[sel])]
        out.append(Violation("clearance", f"links L0 and L2 come within {clear[i] * 1000:.1f} mm "
                                          f"during the motion (at t = {times[i]:.0f} ms), less "
                                          f"than {lim.clearance * 1000:.0f} mm",
                             int(s), segment=True, line=traj.line_of(int(s)), link="L0/L2",
                             t_ms=float(times[i]), value=float(clear[i]), limit=lim.clearance))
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
        lines.append(f"UNSAFE: {len(violations)} violation(s)")
        lines += ["  " + str(v) for v in violations]
    return "\n".join(lines)


def report_dict(traj, violations):
    """Report as a dict for --json."""
    return {"source": traj.source, "waypoints": traj.n, "duration_ms": traj.duration_ms,
            "legacy": traj.legacy, "safe": not violations,
            "violations": [v.to_dict() for v in violations]}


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
