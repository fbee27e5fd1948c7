#!/usr/bin/env python3
"""make due-sim: the push maneuver of `make sim`, on the Due image in the virtual Due.

  tools/virtual_due/due_sim.py [--out due_sim_out] [--bauds 1000000,57600] [--preset push]

Runs on the developer's PC. For each bus rate: builds the image (scripts/due_build.py),
generates the maneuver (gen_traj.py), makes an SD card image with PERSEUS.CFG (WiFi on, a
fresh link key, that rate), starts tools/virtual_due/run.py with the chain emulator on USART0,
the card and the WiFi shield bridged to localhost, paced to wall time, and pushes the maneuver
with push_traj.py over the virtual WiFi with authentication; the upload is stored on the
virtual card and run smoothly. Then the same summary line as make sim (from the emulator's
record, host_tools/sim_run.py's analysis) plus the virtual Due's figures: the longest control
interrupt, the longest loop() call, the stack high-water mark, heap, watchdog margin.

Exit status: 0 every run passed; 1 a run failed (why is printed); 3 the SAM core / WiFi / SD
sources are absent (one line says what to install; scripts/due_build.py has the details).
"""
import argparse
import os
import re
import secrets
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
import due_build  # noqa: E402  (scripts/, on PYTHONPATH: `make due-sim` sets it)

PY = sys.executable


def log(msg):
    print("due-sim: %s" % msg, flush=True)


def figure(report, pattern, default="?"):
    m = re.search(pattern, report)
    return m.group(1) if m else default


def one_run(a, baud, traj_path, elf, traj):
    import sim_run
    work = os.path.join(a.out, str(baud))
    os.makedirs(work, exist_ok=True)
    for f in os.listdir(work):   # only what an earlier due-sim made here
        if f.startswith(("card.img", "emulator", "device_log", "PERSEUS.CFG", "key", "virtual_due.log")):
            os.remove(os.path.join(work, f))
    key = secrets.token_hex(32)
    with open(os.path.join(work, "key"), "w") as f:
        f.write(key + "\n")
    os.chmod(os.path.join(work, "key"), 0o600)
    cfg = os.path.join(work, "PERSEUS.CFG")
    with open(cfg, "w") as f:
        f.write("# written by tools/virtual_due/due_sim.py\ncontrol_hz = 100\nbus_baud = %d\n"
                "wifi_ssid = LabNet\nwifi_password = virtual-due-net\ntcp_port = 7777\nlink_key = %s\n" % (baud, key))
    card, rec = os.path.join(work, "card.img"), os.path.join(work, "emulator.csv")
    vlog_path = os.path.join(work, "virtual_due.log")
    vlog = open(vlog_path, "w+")
    t0 = time.monotonic()
    vd = subprocess.Popen([PY, os.path.join(HERE, "run.py"), elf, "--card", card, "--new-card", cfg, "--chain",
                           "--bus-baud", str(baud), "--wifi", "--realtime", "--record", rec,
                           "--seconds", "600", "--wall", "400"] + (["--profile-isr"] if a.profile_isr else []), stdout=vlog, stderr=subprocess.STDOUT)
    pushed = []
    try:
        port = None
        while port is None and time.monotonic() - t0 < 60 and vd.poll() is None:
            vlog.seek(0)
            m = re.search(r"WiFi server on 127\.0\.0\.1:(\d+)", vlog.read())
            port = int(m.group(1)) if m else None
            time.sleep(0.1)
        if port is None:
            log("FAILED at %d baud: the firmware never started its server on the virtual WiFi" % baud)
            return False
        log("%d baud: firmware up, its server on the virtual WiFi bridged to 127.0.0.1:%d" % (baud, port))
        rc = sim_run.run_tool([os.path.join(ROOT, "host_tools/push_traj.py"), traj_path, "--host",
                               "127.0.0.1:%d" % port, "--key-file", os.path.join(work, "key"), "--name",
                               a.preset.upper(), "--run", "--mode", "smooth", "--log-out",
                               os.path.join(work, "device_log.csv"), "--quiet"], 240, pushed)
        udp = None
        if rc == 0:
            # the stop no client can block: UDP on the link port, through the shield's UDP socket
            from perseus.link import LinkError, udp_stop
            try:
                udp = udp_stop("127.0.0.1", port, timeout=5.0)
                log("%d baud: UDP stop over the virtual WiFi: %s" % (baud, udp))
            except LinkError as e:
                log("FAILED at %d baud: UDP stop over the virtual WiFi: %s" % (baud, e))
                rc = 4
    finally:
        if vd.poll() is None:
            vd.send_signal(signal.SIGTERM)
        vd.wait(timeout=120)
    wall = time.monotonic() - t0
    vlog.seek(0)
    report = vlog.read()
    if rc != 0:
        log("FAILED at %d baud: push_traj.py exit code %d; the virtual Due said:\n%s" % (baud, rc, report[-2000:]))
        return False
    if "FAILED" in report:
        log("FAILED at %d baud: %s" % (baud, figure(report, r"(virtual-due: FAILED: .*)")))
        return False
    series = sim_run.read_record(rec)
    writes = sim_run.goal_writes(rec[:-4] + ".instructions.csv")
    s = sim_run.analyse(traj, series, writes)
    if s is None:
        log("FAILED at %d baud: the emulator's record does not show the trajectory" % baud)
        return False
    planned = traj.t_ms[-1]
    passed = sim_run.device_waypoints(pushed)
    finals = " ".join("%d:%+d" % (i, e) for i, e in sorted(s["final_error"].items()))
    print("summary: %s smooth at %d baud on the Due image: planned %.3f s, actual %.3f s (%+.1f %%), "
          "waypoints passed %s (device), stops between waypoints %d, largest tracking error %d counts, "
          "final error %s; longest control interrupt %s µs (%s µs after the bring-up), longest loop() %s µs, "
          "stack high-water %s B, heap %s B, watchdog margin %s s; %.0f s wall" % (
              a.preset, baud, planned / 1000.0, s["actual_ms"] / 1000.0,
              100.0 * (s["actual_ms"] - planned) / planned, passed or "?", s["stops"], s["max_tracking"], finals,
              figure(report, r"TC5 \(control\): \d+ entries, longest ([\d.]+) us"),
              figure(report, r"TC5 \(control\) after the bring-up: longest ([\d.]+) us",
                     figure(report, r"TC5 \(control\): \d+ entries, longest ([\d.]+) us")),
              figure(report, r"loop\(\): \d+ calls, longest ([\d.]+) us"),
              figure(report, r"stack high-water (\d+) B"), figure(report, r"heap (\d+) B"),
              figure(report, r"watchdog margin ([\d.]+) s"), wall), flush=True)
    within = abs(s["actual_ms"] - planned) <= 0.05 * planned and all(abs(e) <= 10 for e in s["final_error"].values())
    if passed != "%d/%d" % (traj.n, traj.n) or s["stops"] or not within:
        log("FAILED at %d baud: waypoints %s, %d stops, timing/final pose %s" % (
            baud, passed, s["stops"], "ok" if within else "missed"))
        return False
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description="The push maneuver on the Due image in the virtual Due.")
    ap.add_argument("--out", default=os.path.join(ROOT, "due_sim_out"))
    ap.add_argument("--bauds", default="1000000,57600", help="bus rates, comma-separated (default 1000000,57600)")
    ap.add_argument("--preset", choices=("push", "swing"), default="push")
    ap.add_argument("--profile-isr", action="store_true",
                    help="the virtual Due's log says where each kind of control cycle spends its cycles")
    a = ap.parse_args(argv)
    try:
        bauds = [int(b) for b in a.bauds.split(",") if b.strip()]
    except ValueError:
        print("due-sim: --bauds must be numbers separated by commas, not %r" % a.bauds, file=sys.stderr)
        return 2
    try:
        due_build.locate()
    except due_build.SourcesMissing:
        print("due-sim: skipped: the Arduino SAM core 1.6.12 / WiFi 1.2.7 / SD 1.3.0 sources are absent "
              "(ARDUINO_SAM_DIR etc.; scripts/due_build.py --locate says where it looked)")
        return 3
    out = os.path.join(ROOT, "build/due")
    if due_build.main(["--out", out]) != 0:
        return 1
    elf = os.path.join(out, "perseus-due.elf")
    os.makedirs(a.out, exist_ok=True)
    traj_path = os.path.join(a.out, "%s.ptj" % a.preset)
    import sim_run
    from perseus import trajectory as trj
    if sim_run.run_tool([os.path.join(ROOT, "host_tools/gen_traj.py"), "--preset", a.preset, "-o", traj_path],
                        120) != 0:
        log("FAILED: gen_traj.py refused the maneuver")
        return 1
    traj = trj.read(traj_path)
    ok = True
    for baud in bauds:
        ok = one_run(a, baud, traj_path, elf, traj) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
