"""The command line of the emulated ROBOTIS XH430-W210-R servo chain on a pseudo-terminal.

    .venv/bin/xh430-emulator --link PATH [--ids 1,2,3,4] [--baud 57600]
        [--record FILE.csv] [--no-bus-timing] [--no-baud-check] [--fault SPEC ...]
        [--control SOCKET] [--rdt N] [--sample-rate HZ] [--clock-rate R]
        [--position ID:COUNTS ...]
    (or python -m xh430emu ...)

Opens a pty, makes PATH a symlink to its slave, prints one line
"xh430-emulator: serving ids 1,2,3,4 on /dev/pts/N (link PATH)", serves until
SIGINT/SIGTERM (or a "stop" on the control socket), writes the record and
exits 0. Bad flags: a message and exit code 2. Runs on the developer's or the
lab's PC (perseus sim, the full-loop tests, the bench).

--record FILE.csv writes FILE.csv (time series), FILE.instructions.csv,
FILE.replies.csv and FILE.events.csv (columns: xh430emu/record.py).
--fault SPEC: see xh430emu/faults.py (e.g. drop:2:3, hwerror:1:overload, block:3).
--control SOCKET: Unix stream socket, one request per line (xh430emu/control.py).
"""

import argparse
import os
import signal
import sys
import threading

from . import Chain, ChainError, ScaledClock, MonotonicClock
from . import faults as fl
from .control import ControlServer
from .control_table import BAUD_CODES


def _ids(text):
    try:
        ids = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError("ids must be comma-separated numbers, got %r" % text)
    if not ids:
        raise argparse.ArgumentTypeError("no ids given")
    if len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError("ids must be distinct, got %r" % text)
    for i in ids:
        if not 0 <= i <= 252:
            raise argparse.ArgumentTypeError("id %d outside 0..252" % i)
    return ids


def _baud(text):
    try:
        b = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("baud %r is not a number" % text)
    if b not in BAUD_CODES:
        raise argparse.ArgumentTypeError("baud %d is not an XH430 rate (%s)" % (
            b, ", ".join(str(x) for x in sorted(BAUD_CODES))))
    return b


def _fault(text):
    try:
        fl.parse(text)
    except fl.FaultSpecError as exc:
        raise argparse.ArgumentTypeError(str(exc))
    return text


def _rdt(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("rdt %r is not a number" % text)
    if not 0 <= v <= 254:
        raise argparse.ArgumentTypeError("rdt %d outside 0..254" % v)
    return v


def _position(text):
    try:
        i, c = text.split(":")
        return int(i), int(c)
    except ValueError:
        raise argparse.ArgumentTypeError("position must be ID:COUNTS, got %r" % text)


def _positive(kind):
    def conv(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError("%r is not a number" % text)
        if v < 0:
            raise argparse.ArgumentTypeError("%r must be >= 0" % text)
        return v
    return conv


def build_parser():
    p = argparse.ArgumentParser(prog="xh430-emulator",
                                description="Emulated XH430-W210-R chain on a pseudo-terminal.")
    p.add_argument("--link", required=True, help="symlink to create, pointing at the pty slave")
    p.add_argument("--ids", type=_ids, default=[1, 2, 3, 4], help="actuator ids (default 1,2,3,4)")
    p.add_argument("--baud", type=_baud, default=57600, help="initial baud of every actuator (default 57600)")
    p.add_argument("--record", metavar="FILE.csv", help="write the record here on exit")
    p.add_argument("--no-bus-timing", action="store_true", help="answer at once, no wire time")
    p.add_argument("--no-baud-check", action="store_true", help="ignore the line speed set on the pty")
    p.add_argument("--fault", type=_fault, action="append", default=[], metavar="SPEC",
                   help="inject a fault at start (repeatable)")
    p.add_argument("--control", metavar="SOCKET", help="Unix stream control socket path")
    p.add_argument("--rdt", type=_rdt, metavar="0..254",
                   help="Return Delay Time register of every actuator (default 250 = 500 us)")
    p.add_argument("--sample-rate", type=_positive(float), default=200.0, help="time series rate, Hz (0 = off)")
    p.add_argument("--clock-rate", type=_positive(float), default=1.0,
                   help="actuator clock speed relative to real time (default 1)")
    p.add_argument("--position", type=_position, action="append", default=[], metavar="ID:COUNTS",
                   help="initial horn position of an actuator (default 2048)")
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.clock_rate == 0:
        parser.error("--clock-rate must be > 0")
    if args.record and not os.path.isdir(os.path.dirname(os.path.abspath(args.record))):
        parser.error("--record %s: directory does not exist" % args.record)
    positions = dict(args.position)
    for i in positions:
        if i not in args.ids:
            parser.error("--position names id %d, which is not in --ids" % i)
    for spec in args.fault:
        if fl.parse(spec)[1] not in args.ids:
            parser.error("--fault %s names an id that is not in --ids" % spec)
    clock = MonotonicClock() if args.clock_rate == 1.0 else ScaledClock(args.clock_rate)
    try:
        chain = Chain(ids=args.ids, baud=args.baud, bus_timing=not args.no_bus_timing,
                      check_baud=not args.no_baud_check, clock=clock,
                      sample_rate=args.sample_rate, link=args.link, return_delay=args.rdt,
                      positions=positions, faults=args.fault)
    except ChainError as exc:
        parser.error(str(exc))
    done = threading.Event()

    def on_signal(signum, frame):
        done.set()
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    server = None
    try:
        if args.control:
            try:
                server = ControlServer(chain, args.control, on_stop=done.set)
            except OSError as exc:
                chain.stop()
                parser.error("--control %s: %s" % (args.control, exc.strerror or exc))
        extra = ", control %s" % server.path if server else ""
        print("xh430-emulator: serving ids %s on %s (link %s%s)" % (
            ",".join(str(i) for i in args.ids), chain.device, chain.link, extra), flush=True)
        while not done.wait(0.2):
            pass
    finally:
        chain.stop()
        if server:
            server.close()
    if args.record:
        paths = chain.record.write_csv(args.record)
        print("xh430-emulator: record written to %s" % ", ".join(
            paths[k] for k in ("samples", "instructions", "replies", "events")), flush=True)
    if chain.errors:
        sys.stderr.write("xh430-emulator: internal errors survived:\n%s\n" % "\n".join(chain.errors))
    return 0
