"""Fit the model to a measured run (host-side; host_tools/identify.py).

From a run log and a motion capture of the same run:

  release speed  the FSS's speed when the tip left it: a fit of the coast's path
                 s(t) = s0 + v0 t - a t^2 / 2, taken back to the contact loss
  friction       the coast's deceleration a: a constant (Coulomb) friction
                 F = M a on the PERSEUS FSS (base and arm), table.air_bearing_friction_n
  stiffness      the servo's: the model driven by the goals the run log says were
                 sent, its stiffness chosen so that its joints follow the logged
                 present positions best (least squares over the actuation),
                 servo.kp_nm_per_rad

The values go into a parameter overlay (JSON) that predict.py --params reads.
"""
import json
import math

import numpy as np

from ..errors import FileFormatError
from . import measure
from .params import load_params, with_values
from .simulate import Drive, simulate

OVERLAY_SCHEMA = "perseus-dynamics-overlay/1"
COAST_SKIP_S = 0.3          # the coast fit starts this long after the actuation (the arm settles)
STOP_SPEED_M_S = 0.002      # below this the FSS has stopped: the fit ends there


def coast_fit(body, t0, t1):
    """(v0, a, rms, n) of the path of body between t0 and t1: s = s0 + v0 (t - t0) - a (t - t0)^2 / 2
    along the direction of travel, from the tracked frames only."""
    ok = body.valid() & (body.t >= t0) & (body.t <= t1)
    if ok.sum() < 10:
        raise FileFormatError("too few tracked frames in the coast (%.2f-%.2f s) to fit it" % (t0, t1))
    t = body.t[ok] - t0
    xy = np.stack([body.x[ok], body.y[ok]], axis=1)
    d = xy[-1] - xy[0]
    if np.hypot(*d) < 1e-4:
        raise FileFormatError("the FSS does not move in the coast: nothing to fit")
    u = d / np.hypot(*d)
    s = (xy - xy[0]) @ u
    A = np.stack([np.ones_like(t), t, -0.5 * t * t], axis=1)
    coef, *_ = np.linalg.lstsq(A, s, rcond=None)
    rms = float(np.sqrt(np.mean((A @ coef - s) ** 2)))
    return float(coef[1]), float(coef[2]), rms, int(ok.sum())


def goal_drive(log):
    """The run as the servos were told it: the logged goals (not the present positions)."""
    return Drive("sent", np.asarray(log.t_s, float), np.asarray(log.goal, float), float(log.t_s[-1]))


def joint_residual(log, scenario, params, kp, others=None):
    """RMS (counts) of the model's joints, at stiffness kp, against the logged present positions."""
    from .. import units
    p = with_values(dict(others or {}, **{"servo.kp_nm_per_rad": kp}), raw=params)
    res = simulate(goal_drive(log), scenario, 0.0, p)
    model = np.stack([np.interp(log.t_s, res.t, res.joints[:, c]) for c in range(3)], axis=1)
    # a count is a truncated angle (docs/trajectory-format.md): the angle lies in [c, c + 1)
    logged = (np.asarray(log.present[:, :3], float) + 0.5 - units.JOINT_ZERO) * (2 * math.pi / units.COUNTS_PER_REV)
    return float(np.sqrt(np.mean((model - logged) ** 2))) / (2 * math.pi / units.COUNTS_PER_REV)


def fit_stiffness(log, scenario, raw, lo=3.0, hi=120.0, tol=0.01, others=None):
    """Golden-section search of the stiffness (on its logarithm): (kp, residual counts)."""
    g = (math.sqrt(5) - 1) / 2
    a, b = math.log(lo), math.log(hi)
    c, d = b - g * (b - a), a + g * (b - a)

    def joint_res(lg, sc, r, k):
        return joint_residual(lg, sc, r, k, others)
    fc, fd = joint_res(log, scenario, raw, math.exp(c)), joint_res(log, scenario, raw, math.exp(d))
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = joint_res(log, scenario, raw, math.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = joint_res(log, scenario, raw, math.exp(d))
    k = math.exp((a + b) / 2)
    return k, joint_res(log, scenario, raw, k)


def identify(log, v1, scenario="rail", params_path=None, start_s=None):
    """The fit: a dict with the estimates, their residuals and the overlay values."""
    from .cleanup import clean
    from .params import read_raw
    (v1,), repairs = clean([v1])
    raw = read_raw(params_path)
    p = load_params(params_path)
    t_act = log.duration_s
    nominal = simulate(Drive.from_runlog(log), scenario, 0.0, p)          # for the alignment only
    notes = list(repairs)
    if start_s is None:
        t_on_pred = measure.onset(nominal.t, nominal.v1[:, :2])
        t_on_cap = measure.onset(v1.t, np.stack([v1.x, v1.y], axis=1))
        if t_on_pred is None or t_on_cap is None:
            raise FileFormatError("cannot find the motion's start in the capture: give the start")
        start_s = t_on_cap - t_on_pred
        notes.append("aligned on the onset of V1's motion (capture %.3f s)" % t_on_cap)
    t0 = start_s + t_act + COAST_SKIP_S
    t1 = float(v1.t[-1])
    v0, a, rms, n = coast_fit(v1, t0, t1)
    if a > 0 and v0 / a < t1 - t0:                     # it stopped: fit only the sliding part
        t1 = t0 + 0.9 * (v0 - STOP_SPEED_M_S) / a
        v0, a, rms, n = coast_fit(v1, t0, t1)
        notes.append("the FSS stopped %.1f s into the coast; fitted up to %.1f s" % (v0 / a if a > 0 else 0, t1 - t0))
    m1 = p.base.mass_kg + sum(link.mass_kg for link in p.arm.links)
    friction = max(0.0, m1 * a)
    kp, j_rms = fit_stiffness(log, scenario, raw, others={"table.air_bearing_friction_n": friction})
    # the contact loss of the model with the fitted values, and the speed then
    fitted = simulate(Drive.from_runlog(log), scenario, 0.0,
                      with_values({"table.air_bearing_friction_n": friction, "servo.kp_nm_per_rad": kp}, raw=raw))
    loss = fitted.contact_lost_s if fitted.contact_lost_s is not None else t_act
    release_speed = v0 + a * (t0 - (start_s + loss))
    return {"scenario": scenario, "capture_start_s": start_s,
            "release_speed_m_s": release_speed, "contact_lost_s": loss,
            "coast": {"from_s": t0 - start_s, "to_s": t1 - start_s, "v0_m_s": v0, "decel_m_s2": a,
                      "residual_rms_m": rms, "frames": n},
            "friction_n": friction, "stiffness_nm_per_rad": kp, "joint_residual_rms_counts": j_rms,
            "overlay": {"table.air_bearing_friction_n": friction, "servo.kp_nm_per_rad": kp},
            "notes": notes}


def write_overlay(path, fit, sources):
    """The overlay file predict.py --params reads."""
    out = {"schema": OVERLAY_SCHEMA, "values": fit["overlay"],
           "fitted_from": sources,
           "residuals": {"coast_rms_m": fit["coast"]["residual_rms_m"],
                         "joint_rms_counts": fit["joint_residual_rms_counts"]}}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


def read_overlay(path):
    """{dotted path: value} of an overlay file (FileFormatError if it is not one)."""
    try:
        with open(path, encoding="utf-8") as f:
            raw = json.load(f)
    except OSError as e:
        raise FileFormatError("cannot read the parameter overlay: %s" % e.strerror, source=path) from None
    except json.JSONDecodeError as e:
        raise FileFormatError("not JSON: %s" % e.msg, line=e.lineno, source=path) from None
    if not isinstance(raw, dict) or raw.get("schema") != OVERLAY_SCHEMA or not isinstance(raw.get("values"), dict):
        raise FileFormatError("not a parameter overlay (schema %s with 'values')" % OVERLAY_SCHEMA, source=path)
    for k, v in raw["values"].items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise FileFormatError("%s: the value must be a number, not %r" % (k, v), source=path)
    return raw["values"]
