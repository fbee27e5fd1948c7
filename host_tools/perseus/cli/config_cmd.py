"""`perseus config`: check a PERSEUS.CFG as the device reads it, or write a new
commented one with a fresh link key and its key file (runs on the lab's PC).

  perseus config check PERSEUS.CFG [--build build/native]
  perseus config new -o PERSEUS.CFG [--key-file lab.key] [--ssid NET --password PASS] [--force]

Exit codes: 0 ok (warnings only); 1 the device refuses an entry; 2 bad input.
"""
import argparse
import os
import sys

from .. import config
from ..files import write_atomic


def check(a):
    try:
        host = config.read(a.file)
    except OSError as e:
        print("perseus config check: cannot read %s: %s" % (a.file, e.strerror), file=sys.stderr)
        return 2
    dev = config.device_verdict([a.file], a.build)
    if dev is None:
        print("note: %s is not built (make native): the host's reading only" % config.tool_path(a.build))
        for p in host.problems:
            print("%s: %s%s" % (a.file, "note: " if p.severity == "note" else "", p))
        refused = len(host.errors)
    else:
        d = dev[a.file]
        print("the device's verdict (firmware/lib/settings):")
        for r in d["reports"]:
            print("  " + r["text"])
        refused = d["refused"]
    for p in host.warnings:
        print("warning: %s: %s" % (a.file, p))
    if refused:
        print("%s: REFUSED: %d entr%s the device refuses (each keeps its default)" % (
            a.file, refused, "y" if refused == 1 else "ies"))
        return 1
    print("%s: ok%s" % (a.file, " (with warnings)" if host.warnings else ""))
    return 0


def new(a):
    key_file = a.key_file or os.path.splitext(a.output)[0] + ".key"
    for path in (a.output, key_file):
        if os.path.exists(path) and not a.force:
            print("perseus config new: %s exists: choose another name or pass --force" % path, file=sys.stderr)
            return 2
    if a.password and not 8 <= len(a.password) <= 63:
        print("perseus config new: --password must be 8-63 characters (WPA2)", file=sys.stderr)
        return 2
    key = config.new_key()
    text = config.template(key, a.ssid or "", a.password or "")
    problems = config.parse(text).errors
    if problems:   # e.g. an SSID over 32 characters
        print("perseus config new: %s" % "; ".join(str(p) for p in problems), file=sys.stderr)
        return 2
    # both hold the key: readable by the user only
    write_atomic(a.output, text, mode=0o600)
    write_atomic(key_file, key + "\n", mode=0o600)
    print("wrote %s (copy it to the SD card's root as PERSEUS.CFG) and %s (the PC's copy of the key:"
          " --key-file %s)" % (a.output, key_file, key_file))
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(prog="perseus config", description=__doc__.split("\n\n")[0],
                                epilog="exit codes: 0 ok; 1 the device refuses an entry; 2 bad input")
    sub = p.add_subparsers(dest="what", metavar="check|new")
    c = sub.add_parser("check", help="the device's verdict on a configuration file")
    c.add_argument("file")
    c.add_argument("--build", help="the native build holding the config_check tool (default build/native)")
    n = sub.add_parser("new", help="a new commented configuration with a fresh key and its key file")
    n.add_argument("-o", "--output", required=True, metavar="PERSEUS.CFG")
    n.add_argument("--key-file", help="where the key goes (default: beside it, .key)")
    n.add_argument("--ssid", help="the WiFi network (default: WiFi off)")
    n.add_argument("--password", help="the WiFi passphrase")
    n.add_argument("--force", action="store_true", help="replace existing files")
    a = p.parse_args(argv)
    if a.what == "check":
        return check(a)
    if a.what == "new":
        return new(a)
    p.print_help()
    return 2
