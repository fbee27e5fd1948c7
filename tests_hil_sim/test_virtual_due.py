"""The Due image itself (make due) in the virtual Due: from the reset vector through the SAM
core's start-up, the board layer's setup (an SD card image with PERSEUS.CFG, no WiFi shield)
to the ready banner, the console's `status` over the UART, the control interrupt at its rate,
the servo chain brought up over USART0 (RS-485, PDC) by the XH430 chain emulator in simulated
time, and the same boot with no card (the SD library's time-out).
Skipped, in one line, where the SAM core / WiFi / SD sources are absent."""
import os
import re
import struct

import pytest

import due_image

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

due_image.require_sources()

from virtual_due import cortex, sdcard  # noqa: E402
from virtual_due.machine import VirtualDue  # noqa: E402
from xh430emu.simtime import SimChain  # noqa: E402
import rig  # noqa: E402

TC5 = cortex.IRQ_BASE + 32
SYSTICK = cortex.SYSTICK_EXC


def ready(d):
    """The whole ready banner line is out."""
    return re.search(rb"\* perseus ready[^\n]*\n", bytes(d.console_out)) is not None


def elf():
    return due_image.elf()


@pytest.fixture(scope="module")
def due(tmp_path_factory):
    card = str(tmp_path_factory.mktemp("card") / "card.img")
    sdcard.make_image(card, {"PERSEUS.CFG": "control_hz = 100\nbus_baud = 1000000\n"})
    chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=1000000, positions=rig.DEFAULT_POSITIONS)
    d = VirtualDue(elf(), chain=chain, card=card)
    d.chain = chain
    d.card_path = card
    d.run(until=ready, max_s=4.0, max_wall_s=240)
    return d


def test_it_boots_from_reset_to_the_ready_banner_with_the_card_mounted(due):
    text = bytes(due.console_out).decode("latin-1")
    assert "* due: SD card mounted" in text
    assert "* perseus ready board=due baud=1000000 rate_hz=100 config_errors=0" in text
    assert due.sim_s() < 0.1
    # the SD library's own initialisation, then reads of the FAT and writes of the store's folders
    for cmd in ("CMD0", "CMD8", "CMD55", "ACMD41", "CMD58", "CMD17", "CMD24", "CMD13"):
        assert due.card.commands.get(cmd), cmd
    assert due.failure is None


def test_without_a_card_it_boots_after_the_sd_time_out():
    d = VirtualDue(elf())
    d.run(until=ready, max_s=4.0, max_wall_s=240)
    text = bytes(d.console_out).decode("latin-1")
    assert "* perseus ready" in text
    assert "* due: no SD card answers on pin 4" in text
    # the SD library gives up on a silent card after its 2 s init time-out, by millis()
    assert 1.9 < d.sim_s() < 2.6
    # SysTick ran at 1 kHz all along: millis() is the simulated time
    assert abs(d.isr_count[SYSTICK] - d.sim_s() * 1000) <= 2
    # the watchdog, restarted before and after App::setup(), kept a margin
    assert d.wdt.min_margin is not None and d.wdt.min_margin > 0


def test_the_console_answers_status_and_the_control_interrupt_runs_at_its_rate(due):
    start, ticks0 = due.now, due.isr_count.get(TC5, 0)
    due.type("status\n")
    due.run(until=lambda d: b"ok status" in d.console_out, max_s=1.0, max_wall_s=120)
    text = bytes(due.console_out).decode("latin-1")
    assert "ok status" in text
    assert "board=due" in text and "network=off" in text
    assert "PERSEUS.CFG: not found" not in text           # read from the card
    assert re.search(r"isr_max_us=\d+", text)
    # the firmware's own DWT figure (due_control.cpp's longest, in cycles) and the virtual Due's
    # entry-to-exit time of TC5: the same clock, the handler's entry and prologue apart
    fw_max = struct.unpack("<I", due.mem_read(due.symbol("_ZN12_GLOBAL__N_112g_max_cyclesE"), 4))[0]
    ours = due.isr_max[TC5]
    assert 0 < fw_max <= ours <= fw_max + 200
    assert ours < 840000                          # within the 10 ms period
    due.run(max_s=0.5, max_wall_s=120)
    ticks = due.isr_count.get(TC5, 0) - ticks0
    seconds = (due.now - start) / 84e6
    assert abs(ticks - 100 * seconds) <= 2       # rate_hz=100 by default
    assert due.wdt.min_margin is not None and due.wdt.min_margin > 0


def test_the_chain_comes_online_over_usart0_in_rs485_mode(due):
    due.run(max_s=2.0, max_wall_s=240)
    due.console_out.clear()
    due.type("status\n")
    due.run(until=lambda d: b"ok status" in d.console_out, max_s=1.0, max_wall_s=120)
    text = bytes(due.console_out).decode("latin-1")
    assert "chain=online" in text
    assert len(re.findall(r"present=(\d+) goal=\S+ reply=ok misses=0 error=0", text)) == 4
    assert "present=2048" in text and "present=1 " in text   # the emulator's horn positions
    u = due.usart
    assert u.rs485() and abs(u.baud() - 1e6) < 1
    assert u.overruns == 0 and u.collisions == 0
    # every instruction went through the emulator (the oracle) and it answered them
    assert due.chain.transmissions == u.bursts > 50
    assert not [e for e in due.chain.record.events if e["kind"] == "sim_link"]
    sent = [r for r in due.chain.record.replies if r["fate"] == "sent"]
    assert len(sent) > 200
    # RTS0 high for exactly the burst: 10 bit times a byte at 1 Mbps
    start, end = u.rts_high[-1]
    assert (end - start) % 840 == 0 and end > start
    # the first start bit after the control interrupt's entry (docs/virtual-due.md)
    assert u.first_byte_delay and 10 * 84 < max(u.first_byte_delay[-20:]) < 100 * 84


def test_loop_sleeps_when_nothing_is_waiting_and_still_answers_at_once(due):
    asleep0, t0, instr0 = due.sleep_cycles, due.now, due.clock.c.instr
    due.run(max_s=1.0, max_wall_s=240)
    asleep = (due.sleep_cycles - asleep0) / float(due.now - t0)
    # idle at 100 Hz with the chain online: most of the time in WFI (due_loop's due_sleep())
    assert asleep > 0.5
    assert due.clock.c.instr - instr0 < 0.5 * (due.now - t0)
    due.console_out.clear()
    t1 = due.now
    due.type("status\n")
    due.run(until=lambda d: b"ok status" in d.console_out, max_s=1.0, max_wall_s=120)
    assert b"chain=online" in due.console_out
    # 7 bytes in at 115 200 baud (0.6 ms), the reply's ~1 KB out (~90 ms): no sleep held it up
    assert (due.now - t1) / 84e6 < 0.2


def test_bytes_typed_from_another_thread_reach_the_console_while_it_runs(due, monkeypatch):
    # a test talking to a virtual Due that runs in its own thread (test_virtual_due_faults.py):
    # a UART feed from the other thread re-armed the clock under a running slice, and the run
    # stopped "for no known reason" about one time in two. The bytes are handed to the UART by
    # the thread inside run(), between slices, and every line is answered.
    import threading
    import time
    n = 20
    before = bytes(due.console_out).count(b"ok status")
    errors, feeders = [], set()
    feed = due.uart.feed

    def spy(data):
        feeders.add(threading.current_thread().name)
        feed(data)
    monkeypatch.setattr(due.uart, "feed", spy)

    def run():
        try:
            due.run(until=lambda d: bytes(d.console_out).count(b"ok status") >= before + n, max_s=60,
                    max_wall_s=240)
        except Exception as e:  # reported below, not lost in the thread
            errors.append(e)
    t = threading.Thread(target=run, name="virtual-due")
    t.start()
    for k in range(n):
        due.type("status\n")
        time.sleep(0.01 + (k % 7) * 0.007)   # at every phase of the slices
    t.join(300)
    assert not t.is_alive() and not errors, errors
    assert bytes(due.console_out).count(b"ok status") == before + n
    assert feeders == {"virtual-due"}, feeders
