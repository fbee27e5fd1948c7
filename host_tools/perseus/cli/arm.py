"""The arm commands of `perseus` (run on the lab's PC, over the host link of
docs/host-link.md): run, stop, status, logs, get-log, and the connection
options they share (--host/--port/--key-file, $PERSEUS_HOST, $PERSEUS_KEY_FILE).

Exit codes: 0 ok; 1 the arm refused or the run failed; 2 bad input; 3 the link failed.
"""
import argparse
import os
import re
import sys

from .. import runlog, units
from ..errors import PerseusError
from ..files import write_atomic
from ..link import Link, LinkError, LinkTimeout, parse_key, udp_stop
from ..link import split_host as link_split_host

EXIT_OK, EXIT_REFUSED, EXIT_BAD_INPUT, EXIT_LINK = 0, 1, 2, 3


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def parser(prog, description, key=True):
    p = Parser(prog="perseus " + prog, description=description,
               epilog="exit codes: 0 ok; 1 refused or failed; 2 bad input; 3 link failed",
               formatter_class=argparse.RawDescriptionHelpFormatter)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--host", help="the arm, HOST[:PORT] (TCP, port 7777); default $PERSEUS_HOST")
    where.add_argument("--port", help="the arm's USB serial device (the console: no key needed)")
    p.add_argument("--baud", type=int, default=115200, help="USB serial baud (default 115200)")
    if key:
        p.add_argument("--key-file", help="the link key file (TCP); default $PERSEUS_KEY_FILE")
    return p


def split_host(text):
    try:
        return link_split_host(text)
    except ValueError as e:
        raise UsageError(str(e)) from None


def read_key(path):
    try:
        with open(path) as f:
            return parse_key(f.read().strip())
    except OSError as e:
        raise UsageError("--key-file: cannot read %s: %s" % (path, e.strerror))
    except LinkError as e:
        raise UsageError("--key-file %s: %s" % (path, e.text))


def connect(a, need_key):
    """An open Link (authenticated over TCP when need_key or a key is given)."""
    host = a.host or (None if a.port else os.environ.get("PERSEUS_HOST"))
    if not host and not a.port:
        raise UsageError("where is the arm? --host HOST[:PORT] or --port /dev/ttyACM0 (or $PERSEUS_HOST)")
    key_path = getattr(a, "key_file", None) or os.environ.get("PERSEUS_KEY_FILE")
    key = None
    if host:
        if need_key and not key_path:
            raise UsageError("this command changes the arm: --key-file FILE (or $PERSEUS_KEY_FILE)")
        key = read_key(key_path) if key_path else None
    try:
        link = Link.tcp(*split_host(host)) if host else Link.serial(a.port, a.baud)
    except LinkError as e:
        raise ConnectionError(str(e))
    if key is not None:
        link.authenticate(key)
    return link


def run_cmd(name, fn, argv):
    """fn(argv) with the shared error handling; returns the exit code."""
    try:
        return fn(argv)
    except UsageError as e:
        print("perseus %s: %s" % (name, e), file=sys.stderr)
        return EXIT_BAD_INPUT
    except PerseusError as e:
        if isinstance(e, LinkError) and (isinstance(e, LinkTimeout) or e.kind in ("link", "closed", "auth")):
            print("perseus %s: link failed: %s" % (name, e), file=sys.stderr)
            return EXIT_LINK
        print("perseus %s: %s" % (name, e), file=sys.stderr)
        return EXIT_REFUSED
    except (ConnectionError, OSError) as e:
        print("perseus %s: link failed: %s" % (name, e), file=sys.stderr)
        return EXIT_LINK


# --- status ---------------------------------------------------------------

def kv(text):
    return {m.group(1): m.group(2) if m.group(2) is not None else m.group(3)
            for m in re.finditer(r'(\w+)=(?:"([^"]*)"|(\S*))', text)}


def readable_status(lines):
    """The status reply's `|` lines as a lab reads them: counts also in degrees."""
    out = []
    for line in lines:
        m = re.match(r"(R0|R1|R2|GRIP\w*)\s+(.*)", line)
        if m:
            f = kv(m.group(2))
            ch = 3 if m.group(1).startswith("G") else int(m.group(1)[1])
            name = "gripper" if ch == 3 else m.group(1)

            def deg(key):
                try:
                    return "%+7.1f deg" % units.count_to_deg(ch, int(f[key]))
                except (KeyError, ValueError):
                    return "%-11s" % f.get(key, "?")   # e.g. goal=none: nothing sent yet
            out.append("  %-7s present %s  goal %s  reply %-3s misses %s%s" % (
                name, deg("present"), deg("goal"), f.get("reply", "?"), f.get("misses", "?"),
                "  ERROR %s" % f["error"] if f.get("error") not in (None, "", "0", "none") else ""))
        elif line.startswith("board="):
            f = kv(line)
            out.append("arm: %s (firmware %s), chain %s at %s baud, torque %s, running: %s" % (
                f.get("board", "?"), f.get("version", "?"), f.get("chain", "?"), f.get("baud", "?"),
                f.get("torque", "?"), {"no": "nothing"}.get(f.get("job", "?"), f.get("job", "?"))))
        elif line.startswith("phase="):
            f = kv(line)
            out.append("control: phase %s, %s Hz, worst cycle %s us" % (
                f.get("phase", "?"), f.get("rate_hz", "?"), f.get("max_cycle_us", "?")))
        else:
            out.append(line)
    return out


def status_main(argv):
    def go(argv):
        p = parser("status", "The arm's state: chain, joints (in degrees), last run, store.", key=False)
        p.add_argument("--key-file", help=argparse.SUPPRESS)
        p.add_argument("--raw", action="store_true", help="the device's lines as they came")
        a = p.parse_args(argv)
        with connect(a, need_key=False) as link:
            reply = link.command("status", timeout=10.0)
        print("\n".join(reply.data if a.raw else readable_status(reply.data)))
        return EXIT_OK
    return run_cmd("status", go, argv)


def stop_main(argv):
    def go(argv):
        a = parser("stop", "Stop the arm now: `stop` is always accepted, no key needed. Over the network\n"
                   "it goes as a UDP datagram first (no other client can keep it out: docs/host-link.md),\n"
                   "repeated until the arm answers, then over TCP if UDP got no answer.",
                   key=False).parse_args(argv)
        host = a.host or (None if a.port else os.environ.get("PERSEUS_HOST"))
        if host:
            try:
                print("arm: %s (udp)" % udp_stop(*split_host(host), timeout=1.5)[3:])
                return EXIT_OK
            except LinkError as e:
                print("perseus stop: %s; trying TCP" % e.text, file=sys.stderr)
        with connect(a, need_key=False) as link:
            print("arm: %s" % link.command("stop").text)
        return EXIT_OK
    return run_cmd("stop", go, argv)


# --- logs -----------------------------------------------------------------

def logs_main(argv):
    def go(argv):
        a = parser("logs", "List the run logs stored on the arm (fetch one with get-log).",
                   key=False).parse_args(argv)
        with connect(a, need_key=False) as link:
            reply = link.command("log", timeout=20.0)
        for line in reply.data:
            print(line)
        print("%s" % reply.text)
        return EXIT_OK
    return run_cmd("logs", go, argv)


def transcript_to_log(text, source="<transcript>"):
    """The run-log text inside a captured reply to `log NAME` (e.g. from nc):
    the `| ` data lines, without the banner, events and the `ok` line."""
    data, ok = [], False
    for line in text.replace("\r\n", "\n").split("\n"):
        if line.startswith("| ") or line == "|":
            data.append(line[2:])
        elif line.startswith("error "):
            raise PerseusError("%s: the arm answered %r" % (source, line))
        elif line == "ok" or line.startswith("ok "):
            ok = True
    if not data:
        raise PerseusError("%s holds no `| ` log lines (is it the reply to `log NAME`?)" % source)
    if not ok:
        raise PerseusError("%s ends before the reply's `ok` line: the log is cut" % source)
    return "\n".join(data) + "\n"


def save_log(text, path, source, allow_gaps=False):
    """Validates the log text as every tool reads it, then writes it; returns the RunLog."""
    log = runlog.parse(text, source=source, allow_gaps=allow_gaps)
    write_atomic(path, text)
    return log


def fetch_log(link, name, path, allow_gaps=False):
    reply = link.command("log %s" % name, timeout=60.0)
    return save_log("\n".join(reply.data) + "\n", path, "log %s" % name, allow_gaps)


def getlog_main(argv):
    def go(argv):
        p = parser("get-log", "Fetch a run log from the arm (or out of a captured `log NAME` reply) into\n"
                   "the CSV file export, predict and analyse read; the file is checked first.", key=False)
        p.add_argument("name", nargs="?", help="the log, e.g. R00012 (perseus logs lists them)")
        p.add_argument("-o", "--output", required=True, metavar="FILE.csv")
        p.add_argument("--from-transcript", metavar="FILE", help="convert a saved `nc` transcript instead")
        p.add_argument("--allow-gaps", action="store_true", help="keep a log whose cycles have gaps")
        p.add_argument("--force", action="store_true", help="replace an existing output file")
        a = p.parse_args(argv)
        if os.path.exists(a.output) and not a.force:
            raise UsageError("%s exists: choose another -o or pass --force" % a.output)
        if a.from_transcript:
            with open(a.from_transcript, encoding="ascii", errors="replace") as f:
                text = transcript_to_log(f.read(), a.from_transcript)
            log = save_log(text, a.output, a.from_transcript, a.allow_gaps)
        else:
            if not a.name or not re.fullmatch(r"R\d{5}", a.name.upper()):
                raise UsageError("name the log, e.g. R00012 (perseus logs lists them)")
            with connect(a, need_key=False) as link:
                log = fetch_log(link, a.name.upper(), a.output, a.allow_gaps)
        print("saved %s: %s, trajectory %s, mode %s, %d samples" % (
            a.output, log.log_name, log.trajectory, log.mode, len(log.rows)))
        return EXIT_OK
    return run_cmd("get-log", go, argv)


# --- run ------------------------------------------------------------------

def run_main(argv):
    def go(argv):
        import push_traj
        p = parser("run", "Run a trajectory stored on the arm and follow it to its end.")
        p.add_argument("name", help="the stored trajectory (perseus push stores one)")
        p.add_argument("--mode", choices=("smooth", "step"), default="smooth")
        p.add_argument("--log-out", metavar="FILE.csv", help="fetch the run's log into this file")
        p.add_argument("--timeout", type=float, default=None, help="seconds (default planned + 60)")
        p.add_argument("--quiet", action="store_true")
        a = p.parse_args(argv)
        with connect(a, need_key=True) as link:
            started = link.command("run %s %s" % (a.name, a.mode), timeout=30.0)
            print("arm: %s" % started.text)
            planned = int(kv(started.text).get("planned_ms", "0") or 0)
            how, info, _ = push_traj.follow_run(link, a.name, a.timeout or planned / 1000.0 + 60.0, a.quiet)
            print("arm: run %s: %s" % (how, " ".join("%s=%s" % x for x in info.items())))
            if a.log_out and info.get("log", "").startswith("R"):
                log = fetch_log(link, info["log"], a.log_out)
                print("arm: log %s saved to %s (%d samples)" % (info["log"], a.log_out, len(log.rows)))
        return EXIT_OK if how == "finished" else EXIT_REFUSED
    return run_cmd("run", go, argv)
