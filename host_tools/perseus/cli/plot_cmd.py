"""`perseus plot`: a trajectory file, or a run log with the plan it ran overlaid,
as a PNG in degrees with a tracking-error panel (runs on the lab's PC).

  perseus plot push.ptj -o push.png
  perseus plot R00012.csv --plan push.ptj -o run.png

Exit codes: 0 written; 2 bad input (a file that does not read).
"""
import argparse
import sys

from .. import runlog
from .. import trajectory as trj
from ..errors import PerseusError


def is_run_log(path):
    try:
        with open(path, encoding="ascii", errors="replace") as f:
            return f.readline().startswith("# PERSEUS run log")
    except OSError:
        return False


def main(argv=None):
    argv = list(argv or [])
    p = argparse.ArgumentParser(prog="perseus plot", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 written; 2 bad input")
    p.add_argument("file", help="a trajectory (.ptj, legacy) or a run log (Rnnnnn.csv)")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--plan", metavar="FILE.ptj", help="run logs: the trajectory it ran, overlaid")
    p.add_argument("--allow-gaps", action="store_true", help="run logs: plot a log with cycle gaps")
    if argv and argv[0] in ("-h", "--help"):
        p.print_help()
        return 0
    if argv and not is_run_log(argv[0]):
        import gen_traj
        return gen_traj.main(["plot"] + argv)
    a = p.parse_args(argv)
    try:
        log = runlog.read(a.file, allow_gaps=a.allow_gaps)
        plan = trj.read(a.plan) if a.plan else None
        from .. import plot
        plot.plot_run(log, a.output, plan)
    except PerseusError as e:
        print("perseus plot: %s" % e, file=sys.stderr)
        return 2
    print("wrote %s (%s %s, %d samples%s)" % (a.output, log.log_name, log.trajectory, len(log.rows),
                                             ", plan %s" % a.plan if a.plan else ""))
    return 0
