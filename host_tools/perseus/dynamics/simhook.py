"""The FSS part of `make sim`: the rail prediction for the run just made."""
import os
import time


BAND_RUNS = 12      # make sim's band: a dozen Latin-hypercube runs (a few seconds)


def fss_summary(device_log, out_dir, traj_path=None, coast_s=18.0, animate=True, band_runs=BAND_RUNS):
    """', FSS (rail): ΔX … m, rotation …° (…), band over 12 runs: ΔY […, …] m, rotation […, …]°'
    for the summary line, and the animation in out_dir.

    Driven by the device log's joint positions; the band is the same run over the
    assumed parameters' ranges (band.py; band_runs 0 leaves it out). Never raises
    (the firmware run is what `make sim` checks): a failure becomes the text."""
    try:
        from .runlog import read_runlog
        from .simulate import Drive, simulate
        started = time.perf_counter()
        drive = Drive.from_runlog(read_runlog(device_log))
        res = simulate(drive, "rail", coast_s)
        gif = None
        if animate:
            from .viz import animate as anim, plot_path
            gif = os.path.join(out_dir, "fss_rail.gif")
            anim(res, gif)
            plot_path(res, os.path.join(out_dir, "fss_rail.png"))
        tot = res.total
        text = ", FSS (rail): ΔX %+.3f m, rotation %+.1f° (ΔY %+.3f m, away from the rail, in %.0f s)" % (
            tot["v1_dx_m"], tot["v1_rot_deg"], tot["v1_dy_m"], tot["dt_s"])
        if band_runs:
            from .band import run_band
            b = run_band(drive, "rail", coast_s, n=band_runs)
            text += ", band over %d runs: ΔY [%+.3f, %+.3f] m, rotation [%+.1f, %+.1f]°" % (
                (band_runs,) + b["band"]["v1_dy_m"][1:] + b["band"]["v1_rot_deg"][1:])
        return text, gif, time.perf_counter() - started
    except Exception as exc:   # the prediction must not fail `make sim`
        return ", FSS (rail): prediction failed (%s: %s)" % (type(exc).__name__, exc), None, 0.0
