"""The push maneuver on the Due image: tools/virtual_due/run.py with the chain emulator on
USART0 and a card image, host_tools/push_traj.py over run.py's console pty (the USB link, no
key): generated, uploaded, stored on the virtual card, run smoothly at 1 Mbps, its log fetched.
About 40 s of wall time. Skipped, in one line, where the SAM core / WiFi / SD sources are absent."""
import os
import re
import select
import signal
import subprocess
import sys
import time

import pytest

import due_image

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

due_image.require_sources()

from virtual_due import sdcard  # noqa: E402

PY = sys.executable
# the tools' imports, as `make due-sim` sets them (Makefile DEVPATH)
DEV_ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(
    [os.path.join(ROOT, d) for d in ("host_tools", "tools", "tests_hil_sim", "scripts")] +
    [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))


def test_the_push_maneuver_runs_on_the_due_image_over_the_console(tmp_path):
    elf = due_image.elf()
    traj = str(tmp_path / "push.ptj")
    subprocess.run([PY, os.path.join(ROOT, "host_tools/gen_traj.py"), "--preset", "push", "-o", traj],
                   check=True, capture_output=True, timeout=120)
    cfg = tmp_path / "PERSEUS.CFG"
    cfg.write_text("control_hz = 100\nbus_baud = 1000000\n")
    card = str(tmp_path / "card.img")
    vlog = open(str(tmp_path / "virtual_due.log"), "w+")
    vd = subprocess.Popen([PY, os.path.join(ROOT, "tools/virtual_due/run.py"), elf,
                           "--pty", "--card", card, "--new-card", str(cfg), "--chain",
                           "--seconds", "300", "--wall", "400"], stdout=vlog, stderr=subprocess.STDOUT,
                          env=DEV_ENV)
    try:
        pty = None
        for _ in range(300):
            vlog.seek(0)
            m = re.search(r"console on (\S+)", vlog.read())
            if m:
                pty = m.group(1)
                break
            time.sleep(0.1)
        assert pty, "run.py printed no pty"
        # as after a reset of the real board: wait for the chain's bring-up before a run
        fd = os.open(pty, os.O_RDWR | os.O_NOCTTY)
        try:
            seen, t_end = b"", time.monotonic() + 120
            while b"* chain ok bring-up: done" not in seen and time.monotonic() < t_end:
                if select.select([fd], [], [], 1.0)[0]:
                    seen += os.read(fd, 4096)
        finally:
            os.close(fd)
        assert b"* perseus ready" in seen and b"* chain ok bring-up: done" in seen
        push = subprocess.run([PY, os.path.join(ROOT, "host_tools/push_traj.py"), traj, "--port", pty,
                               "--name", "PUSH", "--run", "--log-out", str(tmp_path / "run.csv")],
                              capture_output=True, text=True, timeout=300)
    finally:
        vd.send_signal(signal.SIGTERM)
        vd.wait(timeout=60)
    vlog.seek(0)
    report = vlog.read()
    assert push.returncode == 0, push.stdout + push.stderr + report[-3000:]
    m = re.search(r"run finished: name=PUSH planned_ms=(\d+) max_error=(\d+) actual_ms=(\d+) "
                  r"waypoints=(\d+)/(\d+)", push.stdout)
    assert m, push.stdout
    planned, max_error, actual, passed, total = (int(x) for x in m.groups())
    assert passed == total > 0
    assert abs(actual - planned) <= 20
    assert max_error <= 20
    # the run log came back from the virtual card, and the card holds the stored trajectory
    with open(str(tmp_path / "run.csv")) as f:
        lines = f.read().splitlines()
    assert lines[0].startswith("# PERSEUS run log") and "0 dropped, 0 write errors" in lines[-1]
    files = sdcard.read_files(card)
    assert any(name.upper().endswith("PUSH") or "PUSH" in name.upper() for name in files), sorted(files)
    # the figures run.py reports, and nothing that failed
    assert "FAILED" not in report
    assert re.search(r"TC5 \(control\): \d+ entries, longest [\d.]+ us", report)
    assert re.search(r"bus: \d+ transmissions to the chain, \d+ replies, 0 overruns, 0 collisions", report)


def test_make_due_sim_pushes_over_the_virtual_wifi_with_authentication(tmp_path):
    p = subprocess.run([PY, os.path.join(ROOT, "tools/virtual_due/due_sim.py"), "--out", str(tmp_path),
                        "--bauds", "1000000"], capture_output=True, text=True, timeout=600, env=DEV_ENV)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]
    m = re.search(r"summary: push smooth at 1000000 baud on the Due image: .* waypoints passed (\d+)/(\d+) \(device\), "
                  r"stops between waypoints 0, .*longest control interrupt ([\d.]+) µs \([\d.]+ µs after the bring-up\), "
                  r"longest loop\(\) ([\d.]+) µs, "
                  r"stack high-water (\d+) B, heap (\d+) B, watchdog margin ([\d.]+) s", p.stdout)
    assert m, p.stdout[-3000:]
    assert m.group(1) == m.group(2)
    assert 0 < float(m.group(3)) < 10000 and 0 < int(m.group(5)) < 20000 and float(m.group(7)) > 0
    # no loop() call over 20 ms (host_tools/perseus/m3emu.py LOOP_BUDGET_MS): the upload over the
    # WiFi shield, one SPI command a byte, held one call 68 ms before DUE_TCP_READ_PER_LOOP
    assert float(m.group(4)) < 20000
    assert "arm: stored PUSH" in p.stdout and "run finished" in p.stdout
