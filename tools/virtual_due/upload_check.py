#!/usr/bin/env python3
"""The upload check on the Due's time (issue 23 §5): the largest trajectory the firmware takes
(PERSEUS_MAX_WAYPOINTS = 1024 waypoints) uploaded to the Due image over the virtual WiFi,
authenticated, and the simulated time from the firmware taking the file's last byte from the
shield to the verdict (`ok stored ...`) leaving it.

  tools/virtual_due/upload_check.py [ELF] [--waypoints 1024] [--profile | --console]

Runs on the developer's PC, in one process: the virtual Due (chain emulator on USART0, a card
image, the WiFi shield bridged to localhost) in a thread, its simulated clock never ahead of
the wall clock (the figures are simulated time), and host_tools' Link over the bridge. Over the WiFi, not the console: the shield's
model knows when the firmware took the file's last byte (`WifiShield.watch`) and when each reply
left (`WifiShield.replies`), and TCP holds the bytes the firmware has not taken yet, so the
host can hand over the whole file at once and the firmware sets the pace: the hardest case
for the time after the last byte. --console: the same file over the console UART at 115 200
baud instead (no flow control: the firmware cannot hold it back, so its check may lag the
bytes further). --profile prints where the slices of that interval ended
(function of the PC, and of LR), the most frequent first.

Prints `upload check: N waypoints, B bytes: verdict T s after the last byte, upload U s
(simulated), W s wall` and exits 0; 1 when the upload was refused or the virtual Due failed;
3 when there is no ELF (make due).
"""
import argparse
import os
import secrets
import sys
import threading
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

from virtual_due import sdcard, wifi  # noqa: E402
from virtual_due.machine import VirtualDue  # noqa: E402
from unicorn import arm_const as A  # noqa: E402

MCK_HZ = 84e6
CFG = ("control_hz = 100\nbus_baud = 1000000\nwifi_ssid = LabNet\nwifi_password = virtual-due-net\n"
       "link_key = %s\n")


def largest_file(n=1024, name="BIG"):
    """The largest file the firmware takes: n waypoints 100 ms apart (host_tools' m3 swing)."""
    from perseus import m3emu
    return m3emu.swing_ptrj(n, 100, name)


def measure(elf, work, n=1024, profile=False, timeout_s=900, data=None, before=None):
    """Uploads the n-waypoint file (or data) as BIG; a dict: waypoints, bytes, after_last_byte_s,
    upload_s, wall_s, verdict (the final line), profile ({function: slices} over the interval),
    listing (the `list` reply's lines after it). before: a file stored as BIG first, so that
    the timed upload replaces it."""
    from xh430emu.simtime import SimChain
    from perseus.link import Link, LinkError
    key = secrets.token_bytes(32)
    card = os.path.join(work, "upload_check_card.img")
    if os.path.exists(card):
        os.remove(card)   # made by an earlier call of this function
    sdcard.make_image(card, {"PERSEUS.CFG": CFG % key.hex()})
    chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=1000000, positions={1: 2048, 2: 2048, 3: 2048, 4: 1})
    shield = wifi.WifiShield(0)
    due = VirtualDue(elf, chain=chain, card=card, wifi=shield)
    state = {"stop": False, "error": None, "window": None, "samples": [], "wall0": time.monotonic()}

    def poll(d):
        # never ahead of the wall clock: a host delayed by a loaded machine then costs the
        # firmware no more simulated time than it took (no stall it would not see on the arm);
        # the upload itself runs slower than real time anyway
        ahead = d.sim_s() - (time.monotonic() - state["wall0"])
        if ahead > 0.002:
            time.sleep(min(ahead, 0.02))
        w = state["window"]
        if w is not None and profile:
            pc = d.pc()
            lr = d.mu.reg_read(A.UC_ARM_REG_LR)
            state["samples"].append((d.now, pc, lr))

    def body():
        try:
            due.run(until=lambda d: state["stop"], max_s=600, max_wall_s=timeout_s, poll=poll)
        except Exception as e:  # noqa: BLE001 - reported by the caller, not lost in the thread
            state["error"] = e
    th = threading.Thread(target=body, name="virtual-due", daemon=True)
    wall0 = time.monotonic()
    th.start()
    data = largest_file(n) if data is None else data
    try:
        t_end = time.monotonic() + 180
        while not (shield.bridge_port and b"bring-up: done" in due.console_out):
            if state["error"] is not None or time.monotonic() > t_end or not th.is_alive():
                raise RuntimeError("the virtual Due did not come up: %s\n%s" % (
                    state["error"], bytes(due.console_out).decode("latin-1")[-1500:]))
            time.sleep(0.05)
        link = Link.tcp("127.0.0.1", shield.bridge_port, timeout=120)
        link.authenticate(key)
        if before is not None:
            link.upload("BIG", before, timeout=timeout_s)
        t_up = due.now
        # the file's last byte: what the firmware took so far, the put line, the file (the
        # host's keep-alive blank lines may follow it, so not "the last byte that came")
        put = "put BIG %d %08x%s\n" % (len(data), zlib.crc32(data) & 0xFFFFFFFF, "" if before is None else " replace")
        shield.watch = shield.taken + len(put) + len(data)
        state["window"] = True
        try:
            link.upload("BIG", data, timeout=timeout_s, replace=before is not None)
        except LinkError:
            pass   # a refusal: its line is among the shield's replies
        state["window"] = None
        listing = link.command("list", timeout=120).data
        link.close()
    finally:
        state["stop"] = True
        th.join(timeout=60)
        shield.close()
        due.card.close()
    if state["error"] is not None:
        raise state["error"]
    stored = [r for r in shield.replies if r[1].startswith(b"ok stored") or r[1].startswith(b"error upload")]
    if not stored:
        raise RuntimeError("no verdict among the replies: %r" % [r[1] for r in shield.replies])
    at, line, _ = stored[-1]
    last_rx = shield.watch_at
    if last_rx is None:
        raise RuntimeError("the firmware never took the file's last byte, yet replied %r" % line)
    hist = {}
    for t, pc, lr in state["samples"]:
        if last_rx <= t <= at:
            f = "%s <- %s" % (due.img.function_at(pc), due.img.function_at(lr & ~1))
            hist[f] = hist.get(f, 0) + 1
    return {"waypoints": n, "bytes": len(data), "after_last_byte_s": (at - last_rx) / MCK_HZ,
            "upload_s": (at - t_up) / MCK_HZ, "wall_s": time.monotonic() - wall0, "listing": listing,
            "verdict": line.decode("latin-1").strip(), "profile": hist}


def measure_console(elf, work, n=1024, timeout_s=900):
    """The same over the console (the programming port's UART at 115 200 baud, no flow
    control: the firmware is never let to hold it back). The last byte is the UART's receive
    register read for the file's last byte; the verdict, the time its line is on the console.
    A dict as measure()'s (no profile, no listing)."""
    from xh430emu.simtime import SimChain
    card = os.path.join(work, "upload_check_card.img")
    if os.path.exists(card):
        os.remove(card)   # made by an earlier call of this module
    sdcard.make_image(card, {"PERSEUS.CFG": "control_hz = 100\nbus_baud = 1000000\n"})
    chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=1000000, positions={1: 2048, 2: 2048, 3: 2048, 4: 1})
    due = VirtualDue(elf, chain=chain, card=card)
    data = largest_file(n)
    put = b"put BIG %d %08x\n" % (len(data), zlib.crc32(data) & 0xFFFFFFFF)
    got = {"rhr": 0, "last": None, "verdict": None, "t_up": None, "from": 0}
    uart = due.uart
    read = uart.read

    def counting_read(off, size):   # the receive register read: the firmware took a byte
        full = off == 0x18 and uart.rx is not None
        v = read(off, size)
        if full:
            got["rhr"] += 1
            if got["rhr"] == len(put) + len(data):
                got["last"] = due.now
        return v
    uart.read = counting_read

    def until(d):
        if got["t_up"] is None and b"bring-up: done" in d.console_out:
            got["t_up"], got["from"] = d.now, len(d.console_out)
            d.type(put + data)
        if got["t_up"] is not None and got["verdict"] is None:
            tail = bytes(d.console_out[got["from"]:])
            for key in (b"ok stored", b"error upload"):
                i = tail.find(key)
                if i >= 0 and b"\n" in tail[i:]:
                    got["verdict"] = (d.now, tail[i:tail.index(b"\n", i)].decode("latin-1"))
        return got["verdict"] is not None
    wall0 = time.monotonic()
    try:
        due.run(until=until, max_s=600, max_wall_s=timeout_s)
    finally:
        due.card.close()
    if got["verdict"] is None or got["last"] is None:
        raise RuntimeError("no verdict over the console: %s" % bytes(due.console_out[-800:]).decode("latin-1"))
    at, line = got["verdict"]
    return {"waypoints": n, "bytes": len(data), "after_last_byte_s": (at - got["last"]) / MCK_HZ,
            "upload_s": (at - got["t_up"]) / MCK_HZ, "wall_s": time.monotonic() - wall0, "verdict": line,
            "profile": {}, "listing": []}


def main(argv=None):
    ap = argparse.ArgumentParser(description="The upload check's time after the last byte, on the virtual Due.")
    ap.add_argument("elf", nargs="?", default=os.path.join(ROOT, "build/due/perseus-due.elf"))
    ap.add_argument("--waypoints", type=int, default=1024)
    ap.add_argument("--profile", action="store_true", help="where the slices of the upload ended")
    ap.add_argument("--console", action="store_true", help="over the console UART (115 200 baud) instead")
    ap.add_argument("--work", default=os.path.join(ROOT, "build/due/virtual_due"))
    a = ap.parse_args(argv)
    if not os.path.isfile(a.elf):
        print("upload-check: no image %s (build it with make due)" % a.elf, file=sys.stderr)
        return 3
    os.makedirs(a.work, exist_ok=True)
    try:
        if a.console:
            r = measure_console(a.elf, a.work, a.waypoints)
        else:
            r = measure(a.elf, a.work, a.waypoints, a.profile)
    except Exception as e:  # noqa: BLE001 - one line for the user
        print("upload-check: FAILED: %s" % e)
        return 1
    print("upload check: %d waypoints, %d bytes: verdict %.3f s after the last byte, upload %.3f s "
          "(simulated), %.0f s wall; %s" % (r["waypoints"], r["bytes"], r["after_last_byte_s"], r["upload_s"],
                                            r["wall_s"], r["verdict"]))
    if a.profile:
        tot = sum(r["profile"].values()) or 1
        for f, k in sorted(r["profile"].items(), key=lambda kv: -kv[1])[:25]:
            print("  %5.1f %%  %s" % (100.0 * k / tot, f))
    return 0 if r["verdict"].startswith("ok stored") else 1


if __name__ == "__main__":
    sys.exit(main())
