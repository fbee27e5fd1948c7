"""The Due image itself (make due) in the virtual Due: from the reset vector through the SAM
core's start-up, the board layer's setup (no SD card, no WiFi shield, no servos) to the ready
banner, then the console's `status` over the UART and the control interrupt at its rate.
Skipped, in one line, where the SAM core / WiFi / SD sources are absent."""
import os
import re
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import due_build  # noqa: E402

try:
    due_build.locate()
except due_build.SourcesMissing:
    pytest.skip("Arduino SAM core 1.6.12 / WiFi 1.2.7 / SD 1.3.0 sources absent (ARDUINO_SAM_DIR etc.): "
                "no Due image for the virtual Due", allow_module_level=True)

from virtual_due import cortex  # noqa: E402
from virtual_due.machine import VirtualDue  # noqa: E402

TC5 = cortex.IRQ_BASE + 32
SYSTICK = cortex.SYSTICK_EXC


@pytest.fixture(scope="module")
def due():
    out = os.path.join(ROOT, "build/due")
    assert due_build.main(["--out", out]) == 0
    d = VirtualDue(os.path.join(out, "perseus-due.elf"))
    d.run(until=lambda d: b"* perseus ready" in d.console_out, max_s=4.0, max_wall_s=240)
    return d


def test_it_boots_from_reset_to_the_ready_banner(due):
    text = bytes(due.console_out).decode("latin-1")
    assert "* perseus ready" in text
    assert "* due: no SD card answers on pin 4" in text
    # the SD library gives up on a silent card after its 2 s init time-out, by millis()
    assert 1.9 < due.sim_s() < 2.6
    # SysTick ran at 1 kHz all along: millis() is the simulated time
    assert abs(due.isr_count[SYSTICK] - due.sim_s() * 1000) <= 2
    assert due.failure is None


def test_the_console_answers_status_and_the_control_interrupt_runs_at_its_rate(due):
    start, ticks0 = due.now, due.isr_count.get(TC5, 0)
    due.type("status\n")
    due.run(until=lambda d: b"ok status" in d.console_out, max_s=1.0, max_wall_s=120)
    text = bytes(due.console_out).decode("latin-1")
    assert "ok status" in text
    assert "board=due" in text and "network=off" in text
    due.run(max_s=0.5, max_wall_s=120)
    ticks = due.isr_count.get(TC5, 0) - ticks0
    seconds = (due.now - start) / 84e6
    assert abs(ticks - 100 * seconds) <= 2       # rate_hz=100 by default
    # the firmware's own DWT figure (µs, truncated) and the virtual Due's entry-to-exit time
    m = re.findall(r"isr_max_us=(\d+)", text)
    assert m
    assert 0 < due.isr_max_us(32) < 100
    assert abs(int(m[-1]) - due.isr_max_us(32)) <= 3
    # the watchdog was restarted in time, and with margin
    assert due.wdt.min_margin is not None and due.wdt.min_margin > 0
