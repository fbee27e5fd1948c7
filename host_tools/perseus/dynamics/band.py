"""What is guessed shows as a band: a small ensemble over the assumed numbers of
params.json (host-side; predict.py --band, make sim's summary line).

Every number marked "assumed" has a range [low, high]. A Latin hypercube of
n points (scipy.stats.qmc, a fixed seed: the same band every time) spreads the
runs over all of them at once; each run is the same scenario with those values.
Each figure is reported as nominal [low, high] (the ensemble's extremes, the
nominal run included), and the sensitivity of each figure to each parameter as
Spearman's rank correlation over the ensemble (-1..1: how monotonically the
figure follows the parameter, the others varying too).
"""
import math

import numpy as np

from .params import load_params, read_raw, with_values
from .simulate import simulate

FIGURES = ("v1_dx_m", "v1_dy_m", "v1_dist_m", "v1_rot_deg", "v2_dx_m", "v2_dy_m", "com_dx_m", "com_dy_m")
DEFAULT_RUNS = 24
SEED = 22
# assumed numbers that act only in some scenarios (the rest act in all): varying one
# that cannot act would only add chance correlations to the sensitivities
ACTS_IN = {"table.static_fss_friction_mu": ("static-fss",),
           "gripper.release_deg": ("rail", "static-fss", "floating-fss"),
           "gripper.pad_width_m": ("rail", "static-fss", "floating-fss"),
           "gripper.pad_depth_m": ("rail", "static-fss", "floating-fss"),
           "gripper.friction_mu": ("rail", "static-fss", "floating-fss")}


def figures(res):
    """The totals of a Result, with |dV1|; V2 figures only where there is a V2."""
    t = res.total
    out = {k: t[k] for k in ("v1_dx_m", "v1_dy_m", "v1_rot_deg", "com_dx_m", "com_dy_m")}
    out["v1_dist_m"] = math.hypot(t["v1_dx_m"], t["v1_dy_m"])
    if t.get("v2_dx_m") is not None:
        out["v2_dx_m"], out["v2_dy_m"] = t["v2_dx_m"], t["v2_dy_m"]
    return out


def samples(assumed, n, seed=SEED):
    """n Latin-hypercube points over the ranges: a list of {path: value}."""
    from scipy.stats import qmc
    lo = np.array([a[2] for a in assumed])
    hi = np.array([a[3] for a in assumed])
    u = qmc.LatinHypercube(d=len(assumed), seed=seed).random(n)
    pts = lo + u * (hi - lo)
    return [{a[0]: float(v) for a, v in zip(assumed, row)} for row in pts]


def run_band(drive, scenario, coast_s, params_path=None, n=DEFAULT_RUNS, seed=SEED, only=None):
    """The nominal run and n ensemble runs: {"nominal", "band": {figure: (nom, low, high)},
    "sensitivity": {figure: {param: rho}}, "parameters": [(path, value, low, high)], "runs"}."""
    from scipy.stats import spearmanr
    raw = read_raw(params_path)
    nominal_p = load_params(params_path)
    assumed = [a for a in nominal_p.assumed() if (only is None or a[0] in only)
               and scenario in ACTS_IN.get(a[0], (scenario,))]
    nominal = simulate(drive, scenario, coast_s, nominal_p)
    nom = figures(nominal)
    pts = samples(assumed, n, seed)
    rows = []
    for values in pts:
        rows.append(figures(simulate(drive, scenario, coast_s, with_values(values, params_path, raw))))
    band, sens = {}, {}
    for key in nom:
        vals = np.array([r[key] for r in rows] + [nom[key]])
        band[key] = (nom[key], float(vals.min()), float(vals.max()))
        sens[key] = {}
        y = np.array([r[key] for r in rows])
        for a in assumed:
            x = np.array([v[a[0]] for v in pts])
            if np.ptp(y) == 0 or np.ptp(x) == 0:
                rho = 0.0
            else:
                rho = float(spearmanr(x, y)[0])
            sens[key][a[0]] = rho
    return {"scenario": scenario, "runs": n, "seed": seed, "nominal": nominal, "band": band,
            "sensitivity": sens, "parameters": assumed}


def band_text(b):
    """Each figure as nominal [low, high], then the strongest sensitivities."""
    unit = {"deg": "°", "m": " m"}
    lines = ["band over the assumed parameters (%d Latin-hypercube runs, seed %d; params.json 'assumed' ranges):"
             % (b["runs"], b["seed"])]
    for key in FIGURES:
        if key not in b["band"]:
            continue
        nom, lo, hi = b["band"][key]
        u = unit["deg"] if key.endswith("deg") else unit["m"]
        fmt = "%.1f" if key.endswith("deg") else "%.3f"
        lines.append("  %-11s %s%s [%s, %s]" % (key, fmt % nom, u, fmt % lo, fmt % hi))
    lines.append("most sensitive to (Spearman's rho over the ensemble):")
    for key in ("v1_dist_m", "v1_rot_deg"):
        top = sorted(b["sensitivity"][key].items(), key=lambda kv: -abs(kv[1]))[:3]
        lines.append("  %-11s %s" % (key, ", ".join("%s %+.2f" % kv for kv in top)))
    return "\n".join(lines)


def band_json(b):
    """The JSON form of a band (no Result objects)."""
    return {"scenario": b["scenario"], "runs": b["runs"], "seed": b["seed"],
            "band": {k: {"nominal": v[0], "low": v[1], "high": v[2]} for k, v in b["band"].items()},
            "sensitivity": b["sensitivity"],
            "parameters": [{"path": a[0], "value": a[1], "low": a[2], "high": a[3]} for a in b["parameters"]]}


def band_summary(device_log, scenario="rail", coast_s=18.0, n=12, params_path=None):
    """', FSS (rail) band: ΔY -0.55 [-1.38, -0.30] m, rotation +0.1 [-2.0, 5.3]°' for make sim's
    summary line, from a device run log; never raises (a failure becomes the text)."""
    try:
        from .runlog import read_runlog
        from .simulate import Drive
        b = run_band(Drive.from_runlog(read_runlog(device_log)), scenario, coast_s, params_path, n)
        dy, rot = b["band"]["v1_dy_m"], b["band"]["v1_rot_deg"]
        return ", FSS (%s) band over %d runs: ΔY %+.3f [%+.3f, %+.3f] m, rotation %+.1f [%+.1f, %+.1f]°" % (
            (scenario, n) + tuple(dy) + tuple(rot))
    except Exception as exc:   # the band must not fail `make sim`
        return ", FSS (%s) band: failed (%s: %s)" % (scenario, type(exc).__name__, exc)
