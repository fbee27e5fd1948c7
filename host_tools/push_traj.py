#!/usr/bin/env python3
"""Upload trajectories to the PERSEUS arm, and optionally run one (`perseus push`).

  push_traj.py FILE... --host HOST[:PORT] --key-file KEY [--replace] [--run [--mode smooth|step]]
  push_traj.py FILE --port /dev/ttyACM0 [--name NAME] [--run]

The name on the arm is the file's `name` header, else its file name (1-8 of
A-Z 0-9 _ -; the arm stores names upper case). A file name that does not fit
is refused, never cut (a cut name could replace another trajectory), and so
are two different files of one invocation that map to one name. Before
uploading it says which stored trajectories it replaces; the arm keeps a
stored trajectory of the same name with other content unless --replace.

The file is checked here first (the device checks it again: it trusts no
host). Over TCP the upload needs the arm's pre-shared key (a file holding 64
hex digits, the link_key of the arm's PERSEUS.CFG); the USB console needs
none. With --run the arm runs it and the telemetry is followed to the end;
--log-out FILE.csv fetches the arm's log of the run. Ctrl-C during a run
sends `stop`.

Exit codes: 0 everything succeeded; 1 the file is unsafe, the device refused
it, or the run failed or was stopped; 2 bad input (flags, file); 3 the link
failed (no connection, authentication, time-out).
"""
import argparse
import os
import re
import sys
import time
import zlib


from perseus import check as chk                                    # noqa: E402
from perseus import trajectory as trj                               # noqa: E402
from perseus.errors import PerseusError                             # noqa: E402
from perseus.link import Link, LinkError, LinkTimeout, check_name, parse_key, stored_name
from perseus.link import split_host as link_split_host  # noqa: E402

EXIT_OK, EXIT_REFUSED, EXIT_BAD_INPUT, EXIT_LINK = 0, 1, 2, 3
END_RE = re.compile(r"^run (finished|stopped|failed|refused) ")


class UsageError(Exception):
    pass


class ArgParser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def parse_args(argv):
    p = ArgParser(prog="push_traj.py", description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="+", metavar="FILE", help="trajectory files (.ptj, or legacy)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--host", help="the arm's address, HOST or HOST:PORT (TCP, default port 7777)")
    where.add_argument("--port", help="the arm's USB serial device (the console; no key needed)")
    p.add_argument("--baud", type=int, default=115200, help="USB serial baud (default 115200)")
    p.add_argument("--name", help="name on the arm, one FILE only (default: its name header, else its file name)")
    p.add_argument("--replace", action="store_true",
                   help="store over trajectories of the same name with other content")
    p.add_argument("--key-file", help="file with the 64-hex-digit link key (TCP); default $PERSEUS_KEY_FILE")
    p.add_argument("--run", action="store_true", help="run it after the upload and follow it to the end")
    p.add_argument("--mode", choices=("smooth", "step"), default="smooth", help="run mode (default smooth)")
    p.add_argument("--log-out", help="with --run: save the arm's log of the run as CSV here")
    p.add_argument("--live", nargs="?", const=8765, type=int, metavar="PORT",
                   help="with --run: serve the run live to Foxglove on ws://127.0.0.1:PORT (default 8765)")
    p.add_argument("--interval-ms", type=int, default=200,
                   help="legacy files: time between states for the local check (default 200, as the arm)")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds to wait for the run to end (default: planned duration + 60)")
    p.add_argument("--no-check", action="store_true", help="skip the local check (the arm still checks)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    if (a.log_out or a.live is not None) and not a.run:
        raise UsageError("--log-out and --live need --run")
    if len(a.files) > 1 and (a.name or a.run):
        raise UsageError("--name and --run take one FILE (%d given)" % len(a.files))
    if a.interval_ms <= 0:
        raise UsageError("--interval-ms must be a positive number of milliseconds")
    if a.timeout is not None and a.timeout <= 0:
        raise UsageError("--timeout must be a positive number of seconds")
    return a


def default_name(path, header_name=""):
    """The stored name of a file: its `name` header, else its file name; never cut."""
    if header_name:
        return stored_name(header_name)
    stem = os.path.splitext(os.path.basename(path))[0]
    try:
        return stored_name(stem)
    except LinkError:
        raise UsageError("%s: the file name %r is not a name the arm takes (1-8 of A-Z a-z 0-9 _ -) "
                         "and the file has no `name` header: give --name" % (path, stem))


def split_host(text):
    try:
        return link_split_host(text)
    except ValueError as e:
        raise UsageError(str(e)) from None


def read_key(path):
    if not path:
        raise UsageError("TCP uploads need the arm's key: --key-file FILE (or $PERSEUS_KEY_FILE)")
    try:
        with open(path) as f:
            return parse_key(f.read().strip())
    except OSError as e:
        raise UsageError("--key-file: cannot read %s: %s" % (path, e.strerror))
    except LinkError as e:
        raise UsageError("--key-file %s: %s" % (path, e.text))


class Progress(object):
    """A one-line bar on stderr."""

    def __init__(self, label, quiet):
        self.label = label
        self.quiet = quiet or not sys.stderr.isatty()
        self.started = time.monotonic()

    def __call__(self, done, total):
        if self.quiet:
            return
        width = 30
        filled = int(width * done / total) if total else width
        sys.stderr.write("\r%s [%s%s] %3d%% %d/%d B" % (
            self.label, "#" * filled, " " * (width - filled), 100 * done // max(total, 1), done, total))
        if done >= total:
            sys.stderr.write("  %.2f s\n" % (time.monotonic() - self.started))
        sys.stderr.flush()


def fields(text):
    """key=value pairs of an event line (values may be "quoted")."""
    return {m.group(1): m.group(2) if m.group(2) is not None else m.group(3)
            for m in re.finditer(r'(\w+)=(?:"([^"]*)"|(\S+))', text)}


def follow_run(link, name, timeout, quiet, on_line=None):
    """Wait for the run's end event; returns (how, fields). Ctrl-C stops the arm.
    on_line(event), if given, sees every telemetry line and event first."""
    deadline = time.monotonic() + timeout
    planned = None
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            link.command("stop")
            raise LinkTimeout("the run did not end within %.0f s; sent stop" % timeout)
        try:
            ev = link.read_event(timeout=min(left, 1.0))
        except KeyboardInterrupt:
            print("push_traj.py: interrupted: stopping the arm", file=sys.stderr)
            link.command("stop")
            deadline = time.monotonic() + 5.0
            continue
        if ev is not None and on_line is not None:
            on_line(ev)
        if ev is None or ev.telemetry:
            continue
        text = ev.text
        if text.startswith("run started"):
            planned = fields(text).get("planned_ms")
            if not quiet:
                print("arm: %s" % text)
        elif text.startswith("run approached") and not quiet:
            print("arm: %s" % text)
        m = END_RE.match(text)
        if m and fields(text).get("name", "").upper() == name.upper():
            return m.group(1), fields(text), planned
        if text.startswith("run failed") or text.startswith("chain failed"):
            if not quiet:
                print("arm: %s" % text)


def stored_on_arm(link):
    """{NAME: crc32 hex} of the trajectories the arm holds (`list`)."""
    out = {}
    for line in link.command("list", timeout=20.0).data:
        words = line.split()
        if words:
            out[words[0].upper()] = fields(line).get("crc32", "").lower()
    return out


def load_files(a):
    """[(path, stored name, bytes)] of every FILE, checked; raises UsageError or returns an exit code."""
    out, by_name = [], {}
    for path in a.files:
        try:
            with open(path, "rb") as f:
                data = f.read()
        except OSError as e:
            raise UsageError("cannot read %s: %s" % (path, e.strerror))
        traj = None
        try:
            traj = trj.read(data.decode("ascii", "replace"), interval_ms=a.interval_ms, source=path)
        except PerseusError as e:
            if not a.no_check:
                print("push_traj.py: %s" % e, file=sys.stderr)
                return EXIT_BAD_INPUT
        if a.name:
            try:
                name = stored_name(a.name)
            except LinkError as e:
                raise UsageError("--name: %s" % e.text)
        else:
            name = default_name(path, traj.name if traj is not None else "")
        if name in by_name and by_name[name][1] != data:
            raise UsageError("%s and %s would both be stored as %s: rename one (its `name` header or --name)"
                             % (by_name[name][0], path, name))
        if name in by_name:
            continue   # the same content twice: one upload
        by_name[name] = (path, data)
        if not a.no_check:
            violations = chk.check(traj)
            if traj.legacy and a.mode == "step":
                # legacy files carry no time: a step run waits for the arm at every state
                violations = [v for v in violations if v.check not in ("speed", "accel")]
            if violations:
                print(chk.report(traj, violations), file=sys.stderr)
                print("push_traj.py: %s is unsafe: not uploaded" % path, file=sys.stderr)
                return EXIT_REFUSED
        out.append((path, name, data))
    return out


def main(argv=None):
    try:
        a = parse_args(sys.argv[1:] if argv is None else argv)
        uploads = load_files(a)
        if isinstance(uploads, int):
            return uploads
        key = None
        if not a.host and not a.port:
            a.host = os.environ.get("PERSEUS_HOST")
            if not a.host:
                raise UsageError("where is the arm? --host HOST[:PORT] or --port DEVICE (or $PERSEUS_HOST)")
        if a.host:
            host, port = split_host(a.host)
            key = read_key(a.key_file or os.environ.get("PERSEUS_KEY_FILE"))
    except UsageError as e:
        print("push_traj.py: %s" % e, file=sys.stderr)
        return EXIT_BAD_INPUT

    try:
        link = Link.tcp(host, port) if a.host else Link.serial(a.port, a.baud)
    except (LinkError, OSError) as e:
        print("push_traj.py: cannot connect to %s: %s" % (a.host or a.port, e), file=sys.stderr)
        return EXIT_LINK
    try:
        with link:
            if key is not None:
                try:
                    link.authenticate(key)
                except LinkError as e:
                    print("push_traj.py: authentication refused: %s" % e, file=sys.stderr)
                    return EXIT_LINK
            held = stored_on_arm(link)
            for path, name, data in uploads:
                crc = "%08x" % (zlib.crc32(data) & 0xFFFFFFFF)
                if name in held and held[name] != crc:
                    if not a.replace:
                        print("push_traj.py: the arm already holds a different %s (crc32 %s): not replaced; "
                              "pass --replace to store %s over it" % (name, held[name], path), file=sys.stderr)
                        return EXIT_REFUSED
                    print("push: %s replaces the stored %s (crc32 %s -> %s)" % (path, name, held[name], crc))
                elif name in held:
                    print("push: %s: the arm holds this same %s already" % (path, name))
                try:
                    reply = link.upload(name, data, progress=Progress("upload %s" % name, a.quiet), timeout=30.0,
                                        replace=a.replace)
                except LinkError as e:
                    if isinstance(e, LinkTimeout) or e.kind == "link":
                        raise
                    print("push_traj.py: the arm refused %s (%s): %s" % (name, path, e), file=sys.stderr)
                    return EXIT_REFUSED
                print("arm: %s" % reply.text)
            if not a.run:
                return EXIT_OK
            name = uploads[0][1]
            live = None
            if a.live is not None:
                from perseus.cli import watch
                server, scene = watch.start_foxglove("127.0.0.1", a.live)
                live = watch.LiveFeed(scene)
                link.command("watch on")
                print("foxglove: open ws://127.0.0.1:%d in Foxglove" % server.port, flush=True)
            try:
                started = link.command("run %s %s" % (name, a.mode))
            except LinkError as e:
                print("push_traj.py: the arm did not start %s: %s" % (name, e), file=sys.stderr)
                return EXIT_REFUSED
            print("arm: %s" % started.text)
            planned_ms = int(fields(started.text).get("planned_ms", "0"))
            timeout = a.timeout if a.timeout else planned_ms / 1000.0 + 60.0
            try:
                how, info, _ = follow_run(link, name, timeout, a.quiet, live.feed if live else None)
            finally:
                if live is not None:
                    server.stop()
            print("arm: run %s: %s" % (how, " ".join("%s=%s" % kv for kv in info.items())))
            if a.log_out and info.get("log", "").startswith("R"):
                from perseus.cli.arm import fetch_log
                try:
                    log = fetch_log(link, info["log"], a.log_out, allow_gaps=True)
                except PerseusError as e:
                    print("push_traj.py: log %s: %s" % (info["log"], e), file=sys.stderr)
                    return EXIT_REFUSED
                print("arm: log %s saved to %s (%d lines)" % (info["log"], a.log_out, len(log.rows)))
            return EXIT_OK if how == "finished" else EXIT_REFUSED
    except (LinkError, OSError) as e:
        print("push_traj.py: link failed: %s" % e, file=sys.stderr)
        return EXIT_LINK


if __name__ == "__main__":
    sys.exit(main())
