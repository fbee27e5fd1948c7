#!/usr/bin/env python3
"""PERSEUS trajectory tool: generate, check and plot arm trajectories.

  gen_traj.py [gen] --preset push -o push.ptj            generate (smooth timing)
  gen_traj.py --preset swing --fit-torque 0.7 -o s.ptj    retimed under 70 % of the servo curve
  gen_traj.py --r0 45:0 --r1 -90:0 --r2 45:0 --states 11 --gripper closed \\
              --gripper-change 0.085 --duration 2 --timing linear --legacy -o push2.txt
  gen_traj.py --preset push --timing linear --legacy --for step -o push.txt   the lab's push
  gen_traj.py --maneuver maneuvers/reach.man -o reach.ptj --plot reach.png
  gen_traj.py check FILE [--json] [--interval-ms 200 | --duration S] [--for step] [--no-torque]
  gen_traj.py plot FILE -o FILE.png
  gen_traj.py workspace -o ws.png

A file is written only if every check passes. Exit codes: 0 safe (written),
1 unsafe (report lists every violation, nothing written), 2 bad input,
3 internal error.

Timings: smooth (default) is a quintic time scaling sampled every --step-ms
(100 ms) or at least --states times; linear is the original equal spacing.
The push preset lasts 2.0 s (the lab's dynamics prediction used 2.0 s of
actuation) with the gripper opening 0.17 s after the start; swing reaches
30 deg on every joint, defined in 1.5 s, with the gripper held closed.

Torque check (host only; docs/dynamics.md "Can the servos do it?"): every
file checked for a smooth run is also checked by inverse dynamics against the
XH430's torque-speed curve; a joint beyond it is a `torque` violation
(INFEASIBLE, with joint, time, required and available torque). A smooth-timed
maneuver is retimed, never faster, to the fastest timing that keeps every
joint under 40 % of the curve (--fit-torque F for another share, --no-fit to
keep its timing): the swing preset is written at 3.5 s. The verdict is written
into the PTRJ file as a comment line
'# torque-check ok worst R2 40% crc <CRC-32 of the waypoint rows>'.
--no-torque leaves the check out (the device has no such check).
Legacy files carry no time: they are checked as the device runs them, with
--interval-ms (default 200, the device's legacy_interval_ms) between states.

--for smooth|step: the run mode the file is meant for (default smooth), checked
as the device checks it for `run NAME smooth` or `run NAME step`. For a step
run the device holds a legacy file to every rule except peak speed and
acceleration (it carries no time; each state is reached before the next is
sent), so `--preset push --timing linear --legacy --for step` writes the lab's
push, whose gripper opens in one step. A timed (PTRJ) file is held to every
rule in both modes, as on the device. The report names the mode and the rules
left out; what the device would refuse for that mode is refused here too.
"""
import argparse
import json
import math
import os
import sys


from perseus import check as chk                      # noqa: E402
from perseus import files                             # noqa: E402
from perseus import maneuver as man                   # noqa: E402
from perseus import trajectory as trj                 # noqa: E402
from perseus.errors import InputError, PerseusError   # noqa: E402

EXIT_SAFE, EXIT_UNSAFE, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class UsageError(PerseusError):
    """argparse's complaint, as one of ours."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting."""

    def error(self, message):
        raise UsageError(message)


# --- flag value types (each names what it expected) ------------------------

def _number(text, what):
    """A finite decimal number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number ({what}), got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number ({what}), got {text!r}")
    return v


def angle_pair(text):
    """'START:END' in degrees."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected START:END in degrees, e.g. 45:0, got {text!r}")
    return tuple(_number(p, "degrees") for p in parts)


def positive(text):
    """A number > 0."""
    v = _number(text, "greater than 0")
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a number greater than 0, got {text!r}")
    return v


def fraction(text):
    """A number in [0, 1]."""
    v = _number(text, "fraction 0..1")
    if not 0 <= v <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction 0 <= f <= 1, got {text!r}")
    return v


def seconds(text):
    """A number >= 0."""
    v = _number(text, "seconds")
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected seconds >= 0, got {text!r}")
    return v


def states(text):
    """A whole number 2..1024."""
    if not text.isdigit() or not 2 <= int(text) <= trj.MAX_WAYPOINTS:
        raise argparse.ArgumentTypeError(f"expected a whole number 2..{trj.MAX_WAYPOINTS}, "
                                         f"got {text!r}")
    return int(text)


def interval(text):
    """Whole milliseconds >= 1."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected whole milliseconds >= 1, got {text!r}")
    return int(text)


def id_list(text):
    """Four different IDs 0..252, comma separated."""
    parts = text.split(",")
    if len(parts) != 4 or not all(p.isdigit() and int(p) <= 252 for p in parts) \
            or len(set(int(p) for p in parts)) != 4:
        raise argparse.ArgumentTypeError(f"expected 4 different IDs 0..252 like 1,2,3,4, got {text!r}")
    return tuple(int(p) for p in parts)


def _limit_flags(p):
    """Flags that change the check limits."""
    g = p.add_argument_group("check limits (defaults: docs/trajectory-format.md)")
    g.add_argument("--max-speed", type=positive, default=2389.0, metavar="CPS",
                   help="peak speed, counts/s (default 2389)")
    g.add_argument("--max-accel", type=positive, default=20000.0, metavar="CPS2",
                   help="peak acceleration, counts/s^2 (default 20000)")
    g.add_argument("--clearance", type=positive, default=0.03, metavar="M",
                   help="least L0/L2 distance, m (default 0.03)")
    g.add_argument("--sample-ms", type=positive, default=2.0, metavar="MS",
                   help="host sampling between waypoints (default 2)")
    g.add_argument("--ids", type=id_list, default=None,
                   help="expected actuator IDs R0,R1,R2,gripper (checked if given)")
    g.add_argument("--config", metavar="PERSEUS.CFG", default=None,
                   help="arm geometry, link clearance and body box of the device's "
                        "configuration file (replaces --clearance)")


def _limits(a):
    """Limits from the flags."""
    lim = chk.Limits(max_speed=a.max_speed, max_accel=a.max_accel, clearance=a.clearance,
                     sample_ms=a.sample_ms, ids=a.ids)
    if a.config:
        try:
            with open(a.config, encoding="ascii", errors="replace") as f:
                text = f.read()
        except OSError as e:
            raise InputError("--config", str(e))
        lim = chk.config_limits(text, lim, source=a.config)
    return lim


# the rules the device leaves out of a step run of a legacy file (app_traj_sink.cpp)
STEP_UNTIMED = ("speed", "accel")


def _mode_flag(p):
    """--for smooth|step."""
    p.add_argument("--for", dest="run_mode", choices=("smooth", "step"), default="smooth",
                   help="the run mode the file is for; checked as the device checks that mode "
                        "(default smooth)")


def check_for_mode(traj, limits, mode):
    """(violations, rules left out, violations the mode does not apply) of traj for `run NAME mode`."""
    violations = chk.check(traj, limits)
    if mode == "step" and traj.legacy:
        kept = [v for v in violations if v.check not in STEP_UNTIMED]
        return kept, STEP_UNTIMED, [v for v in violations if v.check in STEP_UNTIMED]
    return violations, (), []


def mode_note(traj, mode, skipped, waived):
    """One line saying which mode the checks were for and what they left out."""
    if mode == "smooth":
        return None
    if not skipped:
        return ("checked for `run NAME step`: a timed file is held to every rule in step mode too, "
                "as on the device")
    note = ("checked for `run NAME step`, as the device checks a legacy file for a step run: "
            "every rule but peak speed and acceleration (the file carries no time)")
    if waived:
        note += ("; not for smooth: `run NAME smooth` refuses it (%d speed/acceleration violation(s))"
                 % len(waived))
    return note


def torque_fraction(text):
    """A fraction 0 < f <= 1."""
    v = _number(text, "fraction 0..1")
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction 0 < f <= 1, got {text!r}")
    return v


# The default share of the servo's curve a fitted plan may use. The torque check is
# the plan's inverse dynamics; the servo's position loop lags it (stiffness 30 N m/rad,
# damping 0.5 N m s/rad: carrying the FSS through a held rail, damping ratio about
# 0.04), so the simulated servo saturates above about 45 % (swing preset: planned at
# 69 % of the curve, R2 at its limit for 3.5 s in `predict.py --scenario rail`; 51 %,
# 1.3 s; 40 %, never). 40 % leaves the lag its room.
TORQUE_FIT_DEFAULT = 0.4


def torque_settings(text):
    """A comma list of free and rail."""
    parts = [t.strip() for t in text.split(",") if t.strip()]
    if not parts or any(t not in ("free", "rail") for t in parts) or len(set(parts)) != len(parts):
        raise argparse.ArgumentTypeError(f"expected free, rail or free,rail, got {text!r}")
    return tuple(parts)


def _torque_flag(p):
    """--no-torque, --torque-settings."""
    p.add_argument("--no-torque", action="store_true",
                   help="leave out the torque check (inverse dynamics against the servo's "
                        "torque-speed curve; host-side only, the device has no such check)")
    p.add_argument("--torque-settings", type=torque_settings, default=("free", "rail"), metavar="LIST",
                   help="what the arm carries in the torque check: free (the base floats, the gripper "
                        "holds the other FSS), rail (the closed gripper holds a fixed rail), or both "
                        "(default free,rail: the worse counts)")


def torque_report(traj, a, mode):
    """The torque check of traj for a smooth run (None: not applicable or --no-torque).

    In step mode the servo's own profile generator sets the motion (as fast as it can,
    saturating), so there is no planned motion to check."""
    if a.no_torque or mode == "step":
        return None
    from perseus.dynamics.torque import torque_check
    return torque_check(traj, settings=a.torque_settings)


def _scaled(m, k):
    """A copy of maneuver m with every pose and timed gripper change k times later."""
    import copy
    out = copy.deepcopy(m)
    for pose in out.poses:
        pose.t *= k
    for c in out.changes:
        if c.time_s is not None:
            c.time_s *= k
    return out


def fit_maneuver(m, fraction, a):
    """(maneuver, scale, TorqueReport): m retimed (never faster) so that every joint
    stays under `fraction` of the servo's curve."""
    from perseus.dynamics.torque import fit_scale
    try:
        k, rep = fit_scale(lambda k: man.generate(_scaled(m, k), max_speed=a.max_speed,
                                                  max_accel=a.max_accel), fraction,
                           settings=a.torque_settings)
    except ValueError as e:
        raise InputError("--fit-torque", str(e)) from None
    return (_scaled(m, k) if k != 1.0 else m), k, rep


def _legacy_timing_flags(p):
    """How to time a legacy file."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--interval-ms", type=interval, default=None,
                   help="legacy files: ms between states (default 200, as the device)")
    g.add_argument("--duration", type=positive, default=None,
                   help="legacy files: total seconds")


# --- generate --------------------------------------------------------------

def gen_parser():
    """Flags of generation."""
    p = Parser(prog="gen_traj.py", description="Generate a PERSEUS trajectory.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=("push", "swing"))
    src.add_argument("--maneuver", metavar="FILE", help="maneuver file (see perseus/maneuver.py)")
    p.add_argument("--states", type=states, help="number of states N (default 11)")
    for j in range(3):
        p.add_argument(f"--r{j}", type=angle_pair, metavar="START:END",
                       help=f"R{j} initial and final angle, degrees")
    p.add_argument("--gripper", choices=("open", "closed"), help="initial gripper state")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--gripper-change", type=fraction, metavar="F",
                   help="the gripper changes at fraction F of the maneuver")
    g.add_argument("--gripper-change-at", type=seconds, metavar="S",
                   help="the gripper changes S seconds after the start")
    g.add_argument("--no-gripper-change", action="store_true", help="the gripper does not change")
    p.add_argument("--duration", type=positive, metavar="S", help="maneuver duration, seconds")
    p.add_argument("--timing", choices=("smooth", "linear"), help="default smooth")
    p.add_argument("--step-ms", type=positive, help="smooth: longest waypoint spacing (100)")
    p.add_argument("--name", help="name in the file (1-8 of A-Z a-z 0-9 _ -)")
    p.add_argument("--actuators", type=id_list, help="IDs written to the file (default 1,2,3,4)")
    p.add_argument("-o", "--output", metavar="FILE", help="write the file (only if safe)")
    p.add_argument("--legacy", action="store_true", help="write the legacy one-line format")
    p.add_argument("--interval-ms", type=interval, default=None,
                   help="legacy: ms between states as the device runs it (default 200)")
    p.add_argument("--plot", metavar="PNG", help="also plot the trajectory")
    p.add_argument("--print", action="store_true", dest="print_file",
                   help="print the generated file to stdout (report to stderr)")
    p.add_argument("--json", action="store_true", help="report as JSON")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fit-torque", type=torque_fraction, default=None, metavar="F",
                   help="retime (only ever slower) so every joint stays under fraction F of the "
                        "servo's torque-speed curve (default %.1f for smooth timing)"
                        % TORQUE_FIT_DEFAULT)
    g.add_argument("--no-fit", action="store_true",
                   help="keep the maneuver's own timing (the torque check still applies)")
    _mode_flag(p)
    _torque_flag(p)
    _limit_flags(p)
    return p


def build_maneuver(a):
    """The Maneuver the flags describe."""
    if a.maneuver:
        m = man.read_maneuver(a.maneuver)
        for flag in ("r0", "r1", "r2", "gripper", "gripper_change", "gripper_change_at",
                     "duration"):
            if getattr(a, flag) not in (None, False):
                raise InputError("--" + flag.replace("_", "-"),
                                 "cannot be combined with --maneuver (set it in the file)")
        if a.no_gripper_change:
            raise InputError("--no-gripper-change", "cannot be combined with --maneuver")
    elif a.preset:
        m = man.preset(a.preset)
    else:
        missing = [f"--r{j}" for j in range(3) if getattr(a, f"r{j}") is None]
        if missing:
            raise InputError(missing[0], "required (START:END in degrees) unless --preset "
                                         "or --maneuver is given")
        if a.duration is None:
            raise InputError("--duration", "required: the maneuver's duration in seconds")
        if a.gripper is None:
            raise InputError("--gripper", "required: the initial gripper state, open or closed")
        m = man.Maneuver(poses=[man.Pose(0.0, (0, 0, 0), "--r0"),
                                man.Pose(a.duration, (0, 0, 0), "--duration")])
    if not a.maneuver:
        if a.duration is not None:
            m.poses[-1].t = a.duration
            m.poses[-1].origin = "--duration"
        start, end = list(m.poses[0].deg), list(m.poses[-1].deg)
        for j in range(3):
            v = getattr(a, f"r{j}")
            if v is not None:
                start[j], end[j] = v
                m.poses[0].origin = m.poses[-1].origin = f"--r{j}"
        m.poses[0].deg, m.poses[-1].deg = tuple(start), tuple(end)
        if a.gripper is not None:
            m.gripper = a.gripper
        other = "open" if m.gripper == "closed" else "closed"
        if a.no_gripper_change:
            m.changes = []
        elif a.gripper_change is not None:
            m.changes = [man.Change(other, fraction=a.gripper_change, origin="--gripper-change")]
        elif a.gripper_change_at is not None:
            m.changes = [man.Change(other, time_s=a.gripper_change_at, origin="--gripper-change-at")]
        else:
            for c in m.changes:
                c.state = other
    if a.states is not None:
        m.states = a.states
    if a.timing is not None:
        m.timing = a.timing
    if a.step_ms is not None:
        m.step_ms = a.step_ms
    if a.name is not None:
        m.name = a.name
    if a.actuators is not None:
        m.ids = a.actuators
    return m


def _write_atomic(path, text):
    """Write via a temporary file, so a failure leaves no partial file."""
    try:
        files.write_atomic(path, text)   # the user's umask, not mkstemp's 0600
    except OSError as e:
        raise InputError("-o", f"cannot write {path}: {e.strerror}") from None


def _emit_report(traj, violations, as_json, stream, mode="smooth", skipped=(), waived=(), torque=None,
                 fit_note=None):
    """Print the report, text or JSON, naming the run mode it was checked for."""
    note = mode_note(traj, mode, skipped, waived)
    if as_json:
        d = chk.report_dict(traj, violations)
        d["mode"] = mode
        d["not_checked"] = list(skipped)
        d["not_for_smooth"] = [v.to_dict() for v in waived]
        d["torque"] = None if torque is None else torque.to_dict()
        if fit_note:
            d["retimed"] = fit_note
        if note:
            d["note"] = note
        print(json.dumps(d, indent=1), file=stream)
    else:
        if fit_note:
            print(fit_note, file=stream)
        print(chk.report(traj, violations), file=stream)
        if torque is not None:
            print(torque.text(), file=stream)
        elif mode == "step":
            print("torque: not checked for a step run (the servo's own profile sets the motion)", file=stream)
        if note:
            print(note, file=stream)


def cmd_generate(argv):
    """gen_traj.py [gen] ..."""
    a = gen_parser().parse_args(argv)
    if a.interval_ms is not None and not a.legacy:
        raise InputError("--interval-ms", "only applies with --legacy")
    if a.output and a.plot and os.path.abspath(a.output) == os.path.abspath(a.plot):
        raise InputError("--plot", "must not be the same file as -o")
    m = build_maneuver(a)
    if a.fit_torque is not None and (a.legacy or a.run_mode == "step" or a.no_torque):
        raise InputError("--fit-torque", "retimes a timed file for a smooth run: not with --legacy "
                         "(the device times it), --for step or --no-torque")
    fit_note = None
    fraction = a.fit_torque if a.fit_torque is not None else TORQUE_FIT_DEFAULT
    # by default a smooth-timed maneuver is fitted; linear timing (the original's) is kept
    # as it is unless --fit-torque asks
    if not (a.no_fit or a.legacy or a.run_mode == "step" or a.no_torque) and \
            (a.fit_torque is not None or m.timing == "smooth"):
        m2, k, _ = fit_maneuver(m, fraction, a)
        if k != 1.0:
            fit_note = ("retimed for the servos: %.3f s -> %.3f s (x%.2f), the fastest timing that keeps "
                        "every joint under %.0f %% of the torque-speed curve"
                        % (m.duration, m2.duration, k, 100 * fraction))
        m = m2
    traj = man.generate(m, max_speed=a.max_speed, max_accel=a.max_accel)
    checked = traj
    if a.legacy:
        checked = trj.Trajectory(t_ms=trj.legacy_times(traj.n, a.interval_ms), counts=traj.counts,
                                 ids=traj.ids, name=traj.name, legacy=True,
                                 source=traj.source)
    violations, skipped, waived = check_for_mode(checked, _limits(a), a.run_mode)
    torque = torque_report(checked, a, a.run_mode)
    if torque is not None:
        violations += chk.torque_violations(checked, torque)
        if not a.legacy:
            from perseus.dynamics.torque import torque_comment
            traj.comments = list(traj.comments) + [torque_comment(torque, traj)]
    text = trj.write_legacy(traj) if a.legacy else trj.write_ptrj(traj)
    report_stream = sys.stderr if a.print_file else sys.stdout
    _emit_report(checked, violations, a.json, report_stream, a.run_mode, skipped, waived, torque, fit_note)
    if a.print_file:
        sys.stdout.write(text)
    if a.plot:
        from perseus import plot
        plot.plot_trajectory(checked, a.plot, violations)
    if violations:
        if a.output:
            print(f"not written: {a.output} (the trajectory is unsafe)", file=report_stream)
        return EXIT_UNSAFE
    if a.output:
        _write_atomic(a.output, text)
        if not a.json:
            print(f"wrote {a.output}", file=report_stream)
    return EXIT_SAFE


# --- check / plot / workspace ---------------------------------------------

def cmd_check(argv):
    """gen_traj.py check FILE [--json]"""
    p = Parser(prog="gen_traj.py check", description="Check a PTRJ or legacy trajectory file.")
    p.add_argument("file")
    p.add_argument("--json", action="store_true")
    _legacy_timing_flags(p)
    _mode_flag(p)
    _torque_flag(p)
    _limit_flags(p)
    a = p.parse_args(argv)
    traj = trj.read(a.file, interval_ms=a.interval_ms,
                    duration_ms=None if a.duration is None else a.duration * 1000,
                    source=a.file)
    v, skipped, waived = check_for_mode(traj, _limits(a), a.run_mode)
    torque = torque_report(traj, a, a.run_mode)
    if torque is not None:
        v += chk.torque_violations(traj, torque)
    _emit_report(traj, v, a.json, sys.stdout, a.run_mode, skipped, waived, torque)
    if torque is not None and not a.json:
        line = chk.torque_line_status(traj)
        if line:
            print(line)
    return EXIT_UNSAFE if v else EXIT_SAFE


def cmd_plot(argv):
    """gen_traj.py plot FILE -o FILE.png"""
    p = Parser(prog="gen_traj.py plot", description="Plot a trajectory file.")
    p.add_argument("file")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    _legacy_timing_flags(p)
    a = p.parse_args(argv)
    traj = trj.read(a.file, interval_ms=a.interval_ms,
                    duration_ms=None if a.duration is None else a.duration * 1000,
                    source=a.file)
    from perseus import plot
    v = chk.check(traj)
    plot.plot_trajectory(traj, a.output, v)
    print(f"wrote {a.output} ({'safe' if not v else f'{len(v)} violation(s)'})")
    return EXIT_SAFE


def cmd_workspace(argv):
    """gen_traj.py workspace -o FILE.png"""
    p = Parser(prog="gen_traj.py workspace", description="Plot the workspace map.")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--step-rad", type=positive, default=0.15)
    p.add_argument("--clearance", type=positive, default=0.03)
    a = p.parse_args(argv)
    from perseus import plot
    ok, bad = plot.plot_workspace(a.output, a.step_rad, a.clearance)
    print(f"wrote {a.output}: {ok} safe poses, {bad} keep-out poses")
    return EXIT_SAFE


COMMANDS = {"gen": cmd_generate, "check": cmd_check, "plot": cmd_plot,
            "workspace": cmd_workspace}


def _join_negative_values(argv):
    """'--r1 -90:0' -> '--r1=-90:0': argparse would take -90:0 for a flag."""
    out = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if tok.startswith("--") and "=" not in tok and len(nxt) > 1 and nxt[0] == "-" \
                and (nxt[1].isdigit() or nxt[1] == "."):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv=None):
    """Entry point: returns the exit code; never lets a traceback out."""
    argv = _join_negative_values(sys.argv[1:] if argv is None else list(argv))
    if argv and argv[0] in COMMANDS:
        cmd, argv = COMMANDS[argv[0]], argv[1:]
    else:
        cmd = cmd_generate
    try:
        return cmd(argv)
    except PerseusError as e:
        print(f"gen_traj: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("gen_traj: interrupted", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # a bug: say so in one line, not a traceback
        print(f"gen_traj: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
