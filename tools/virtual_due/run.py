#!/usr/bin/env python3
"""Runs the Due image in the virtual Due and reports how far it got (developer's PC).

  tools/virtual_due/run.py [ELF] [--seconds S] [--until TEXT] [--pty] [--type TEXT] [--wall S]
                           [--card IMAGE [--new-card CFG]] [--chain] [--realtime]

ELF defaults to build/due/perseus-due.elf (make due). The console (the programming port's
UART) is printed when the run ends; with --pty it is also a pseudo-terminal whose path is
printed first, so a terminal or host_tools' link client can talk to the firmware while it runs.
--until ends the run when TEXT appears on the console; --type sends TEXT (\\n for newlines)
to the console once --until's text has appeared (at once without --until), and the run then
lasts --seconds.

--card puts an SD card backed by IMAGE (FAT16/FAT32) in the slot; --new-card CFG first makes
IMAGE (it must not exist) with CFG as its PERSEUS.CFG. --chain connects the XH430 chain emulator
(ids 1-4, host_tools/xh430emu, in simulated time) to USART0. --realtime (the default with
--pty) keeps the simulated clock from running ahead of the wall clock, so a host program on the
pty sees the firmware's times.

Exit status: 0 the run ended as asked; 1 the image failed (watchdog, reset, fault: the reason
is printed); 2 bad argument or no ELF; 3 --until's text never came within --seconds.
"""
import argparse
import os
import sys
import signal
import time
import tty

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
# tools/ on PYTHONPATH (`make due-sim` sets it)
from virtual_due.machine import DueFailure, VirtualDue  # noqa: E402
from virtual_due import cortex, sdcard, wifi  # noqa: E402


def cortex_free_name(mangled):
    """A function's name for a report line (demangled when c++filt is there)."""
    try:
        import subprocess
        p = subprocess.run(["arm-none-eabi-c++filt", mangled], capture_output=True, text=True, timeout=5)
        return p.stdout.strip() or mangled
    except (OSError, subprocess.SubprocessError):
        return mangled


def report(due, wall):
    c = due.clock.c
    lines = ["virtual-due: %.3f s simulated, %d instructions in %.1f s wall: %.2f M instructions/s, "
             "%d slices, %d sleeps (%.1f%% of the time asleep)"
             % (due.sim_s(), c.instr, wall, c.instr / max(wall, 1e-9) / 1e6, due.slices, due.sleeps,
                100.0 * due.sleep_cycles / max(1, due.now))]
    names = {cortex.SYSTICK_EXC: "SysTick"}
    for irq, n in (8, "UART"), (32, "TC5 (control)"), (17, "USART0"):
        names[cortex.IRQ_BASE + irq] = n
    for e in sorted(due.isr_count):
        lines.append("virtual-due: %s: %d entries, longest %.1f us" % (
            names.get(e, "exception %d" % e), due.isr_count[e], due.isr_max.get(e, 0) * 1e6 / 84e6))
    tc5 = cortex.IRQ_BASE + 32
    if due.isr_max_since.get(tc5) is not None and due.isr_max_since.get(tc5) != due.isr_max.get(tc5):
        lines.append("virtual-due: TC5 (control) after the bring-up: longest %.1f us (%d cycles)" % (
            due.isr_max_since[tc5] * 1e6 / 84e6, due.isr_max_since[tc5]))
    for kind, n, longest, at in due.kinds.table():
        fb = due.kinds.first_bytes.get(kind)
        lines.append("virtual-due: control cycle %s: %d, longest %.1f us (%d cycles) at %.3f s%s" % (
            kind, n, longest / 84.0, longest, at / 84e6,
            ", first start bit %.1f us after the entry at the latest" % (fb / 84.0) if fb is not None else ""))
        prof = due.kinds.profiles.get(kind)
        if prof:
            top = sorted(prof.items(), key=lambda kv: -kv[1])[:10]
            lines.append("virtual-due:   where: %s" % ", ".join(
                "%s %d" % (cortex_free_name(f), c) for f, c in top))
    fb = due.usart.first_byte_delay
    if fb:
        lines.append("virtual-due: first start bit on the bus after the control interrupt's entry: %.1f-%.1f us "
                     "(%d transmissions from it)" % (min(fb) / 84.0, max(fb) / 84.0, len(fb)))
    if due.loop_calls:
        lines.append("virtual-due: loop(): %d calls, longest %.1f us awake (interrupts included), at %.3f s" % (
            due.loop_calls, due.loop_max * 1e6 / 84e6, due.loop_max_at / 84e6))
        top = sorted(due.loop_max_where.items(), key=lambda kv: -kv[1])[:4]
        lines.append("virtual-due: the longest loop() call, where its slices ended: %s" % ", ".join(
            "%s x%d" % (cortex_free_name(f), n) for f, n in top))
    if due.wdt.min_margin is not None:
        lines.append("virtual-due: watchdog margin %.3f s (period %.3f s)" % (
            due.wdt.min_margin / 84e6, due.wdt.period() / 84e6))
    stack, heap = due.ram_high_water()
    lines.append("virtual-due: stack high-water %d B, heap %d B, TRNG words %d, SPI bytes %d" % (
        stack, heap, due.trng.words, due.spi.bytes))
    if due.unknown:
        lines.append("virtual-due: accesses to unmodelled peripherals: %s" % ", ".join(
            "0x%08x x%d" % kv for kv in sorted(due.unknown.items())))
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description="Run the Due image in the virtual Due (docs/virtual-due.md).")
    ap.add_argument("elf", nargs="?", default=os.path.join(ROOT, "build/due/perseus-due.elf"))
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds at most (default 5)")
    ap.add_argument("--wall", type=float, default=600.0, help="wall seconds at most (default 600)")
    ap.add_argument("--until", help="stop when this text is on the console")
    ap.add_argument("--type", help="console input (\\n = newline), sent after --until's text")
    ap.add_argument("--pty", action="store_true", help="also put the console on a pseudo-terminal")
    ap.add_argument("--seed", type=int, default=1, help="TRNG seed (default 1)")
    ap.add_argument("--card", help="SD card image (FAT16/FAT32)")
    ap.add_argument("--new-card", metavar="CFG", help="make --card's image first, with this PERSEUS.CFG file")
    ap.add_argument("--chain", action="store_true", help="the XH430 chain emulator (ids 1-4) on USART0")
    ap.add_argument("--bus-baud", type=int, default=1000000, help="the chain's baud at start (default 1000000)")
    ap.add_argument("--realtime", action="store_true", help="simulated time no faster than wall time")
    ap.add_argument("--wifi", action="store_true", help="the WiFi shield, its server bridged to localhost")
    ap.add_argument("--record", help="with --chain: write the emulator's record here at the end (CSV, as the rig's)")
    ap.add_argument("--bound", choices=("low", "high"), default="low",
                    help="the cost model's bound the clock counts (default low; high: the bench's verdicts)")
    ap.add_argument("--profile-isr", action="store_true",
                    help="report where the longest control interrupt of each kind spends its cycles (slower)")
    ap.add_argument("--tcp-port", type=int, default=0, help="with --wifi: the localhost port (default: any free)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    if not os.path.isfile(args.elf):
        print("virtual-due: no image %s (build it with make due)" % args.elf, file=sys.stderr)
        return 2
    if args.seconds <= 0:
        print("virtual-due: --seconds must be above 0, not %g" % args.seconds, file=sys.stderr)
        return 2
    if args.new_card:
        if not args.card:
            print("virtual-due: --new-card needs --card IMAGE", file=sys.stderr)
            return 2
        try:
            with open(args.new_card) as f:
                cfg = f.read()
            sdcard.make_image(args.card, {"PERSEUS.CFG": cfg})
        except (OSError, FileExistsError) as e:
            print("virtual-due: cannot make the card image: %s" % e, file=sys.stderr)
            return 2
    if args.card and not os.path.isfile(args.card):
        print("virtual-due: no card image %s" % args.card, file=sys.stderr)
        return 2
    chain = None
    if args.chain:
        from xh430emu.simtime import SimChain
        import rig  # tests_hil_sim/, on PYTHONPATH
        chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=args.bus_baud, positions=rig.DEFAULT_POSITIONS)
    realtime = args.realtime or args.pty
    master = None
    echo = None
    if args.pty:
        master, slave = os.openpty()
        tty.setraw(slave)     # no echo of the firmware's output back into its input
        os.set_blocking(master, False)
        print("virtual-due: console on %s" % os.ttyname(slave), flush=True)

        def echo(b):
            try:
                os.write(master, bytes([b]))
            except OSError:
                pass
    shield = wifi.WifiShield(args.tcp_port) if args.wifi else None
    due = VirtualDue(args.elf, seed=args.seed, console_echo=echo, chain=chain, card=args.card, wifi=shield,
                     profile_isr=args.profile_isr, bound=args.bound)
    wall0 = time.monotonic()
    typed = [False]
    pending = (args.type or "").replace("\\n", "\n")

    announced = [False]

    def poll(d):
        # the port is announced once a push can run: the server is up and (with the chain) the
        # chain's bring-up is done, as a host would wait for both on the real arm
        if shield is not None and shield.bridge_port and not announced[0] and \
                (chain is None or b"bring-up: done" in d.console_out):
            print("virtual-due: WiFi server on 127.0.0.1:%d" % shield.bridge_port, flush=True)
            announced[0] = True
            d.mark()   # the control interrupt's figure after the bring-up: the push's own cycles
        if realtime:
            ahead = d.sim_s() - (time.monotonic() - wall0)
            if ahead > 0.002:
                time.sleep(min(ahead, 0.02))
        if pending and not typed[0] and (args.until is None or args.until.encode() in d.console_out):
            d.type(pending)
            typed[0] = True
        if master is not None:
            try:
                data = os.read(master, 256)
            except (BlockingIOError, OSError):
                data = b""
            if data:
                d.type(data)

    want = args.until.encode() if args.until and not pending else None

    def until(d):
        return ended[0] or (want is not None and want in d.console_out)
    # a SIGTERM ends the run with the report, as Ctrl-C does (a flag: the signal may come while
    # unicorn is inside a callback, where an exception would be lost)
    ended = [False]

    def _end(signum, frame):
        ended[0] = True
    signal.signal(signal.SIGTERM, _end)
    t0 = time.monotonic()
    rc = 0
    try:
        due.run(until=until, max_s=args.seconds, max_wall_s=args.wall, poll=poll)
    except DueFailure as e:
        print("virtual-due: FAILED: %s" % e)
        rc = 1
    except KeyboardInterrupt:   # Ctrl-C or SIGTERM: end the run, report as usual
        print("virtual-due: interrupted")
    wall = time.monotonic() - t0
    sys.stdout.write(bytes(due.console_out).decode("latin-1"))
    if due.console_out and not due.console_out.endswith(b"\n"):
        sys.stdout.write("\n")
    for line in report(due, wall):
        print(line)
    if chain is not None and args.record:
        chain.record.write_csv(args.record)
    if chain is not None:
        print("virtual-due: bus: %d transmissions to the chain, %d replies, %d overruns, %d collisions" % (
            chain.transmissions, len(chain.record.replies), due.usart.overruns, due.usart.collisions))
    if due.card is not None:
        print("virtual-due: card: %d block reads, %d block writes" % (due.card.reads, due.card.writes))
        due.card.close()
    print("virtual-due: ended at %s" % due.where())
    if ended[0]:
        print("virtual-due: ended by SIGTERM")
    if rc == 0 and args.until and args.until.encode() not in due.console_out:
        print("virtual-due: '%s' did not appear within %g s" % (args.until, args.seconds))
        rc = 3
    return rc


if __name__ == "__main__":
    sys.exit(main())
