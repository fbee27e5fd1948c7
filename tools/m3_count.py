#!/usr/bin/env python3
"""Counts the firmware's Thumb-2 instructions under an ARM emulator.

  m3_count.py [--cycles 2000] [--read fast|sync|both] [--upload] [--waypoints 1024]
              [--run-s 1.0] [--profile 10] [--no-cycles]

Builds tests_native/m3_bench (the whole App with the Due image's flags,
scripts/m3_image.sh) into build/m3-count/, runs it under unicorn and prints,
for a smooth 1 kHz run with the goals moving every cycle: the instructions
of App::control_cycle() (mean and worst), their cost in M3 cycles at 84 MHz
with the flash's wait states (low / buffer model / high, the cost model of
host_tools/perseus/m3emu.py and docs/performance.md), the per-function
profile and the stack high-water marks. With --upload: the longest loop()
call while a --waypoints file is uploaded through the console (`put`), made
live, run for --run-s seconds and stopped, and the stack high-water of
loop() through all of it. Exit 1 if the measurement could not be made.
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))

from perseus import m3emu  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(prog="m3_count.py", description=__doc__.split("\n")[0])
    p.add_argument("--cycles", type=int, default=2000, help="control cycles counted (default 2000)")
    p.add_argument("--read", choices=("fast", "sync", "both"), default="both",
                   help="the periodic read: Fast Sync Read (servo firmware 52), Sync Read (firmware 44), or both")
    p.add_argument("--upload", action="store_true", help="also the upload / commit / run of the largest file")
    p.add_argument("--no-cycles", action="store_true", help="skip the control-cycle part")
    p.add_argument("--waypoints", type=int, default=1024, help="waypoints of the uploaded file (default 1024)")
    p.add_argument("--run-s", type=float, default=1.0, help="seconds the uploaded file runs before `stop`")
    p.add_argument("--profile", type=int, default=10, help="functions shown in the profile (default 10)")
    p.add_argument("--worst-profile", type=int, default=0, metavar="N",
                   help="run again and show the N costliest functions inside the worst cycle")
    a = p.parse_args(argv)
    if a.cycles < 1 or a.waypoints < 2:
        p.error("--cycles >= 1, --waypoints >= 2")
    t = time.monotonic()
    try:
        elf = m3emu.build(log=lambda m: print(m, flush=True))
        if not a.no_cycles:
            for read in (("fast", "sync") if a.read == "both" else (a.read,)):
                fw = 52 if read == "fast" else 44
                b, _ = m3emu.measure_cycles(elf, cycles=a.cycles, servo_firmware=fw)
                cyc = m3emu.cycle_figures(b)
                prof = b.function_profile() if a.profile else []
                print("\n".join(m3emu.report_lines(cyc, prof, top=a.profile)), flush=True)
                if a.worst_profile:
                    w = cyc["worst"]
                    b2, _ = m3emu.measure_cycles(elf, cycles=a.cycles, servo_firmware=fw, profile_index=w.index)
                    print("  inside the worst cycle (#%d, %d instructions):" % (w.index, w.instr))
                    for v, name in b2.function_profile()[:a.worst_profile]:
                        print("    %7d  %s" % (v, name[:100]))
        if a.upload:
            b, _, nbytes = m3emu.measure_upload(elf, waypoints=a.waypoints, run_s=a.run_s)
            up = m3emu.upload_figures(b, nbytes, a.waypoints)
            print("\n".join(m3emu.report_lines(None, None, up)), flush=True)
    except m3emu.M3Error as e:
        print("m3_count: %s" % e, file=sys.stderr)
        return 1
    print("m3_count: %.0f s" % (time.monotonic() - t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
