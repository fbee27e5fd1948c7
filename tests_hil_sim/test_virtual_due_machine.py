"""The virtual Due's machine itself (tools/virtual_due), on a tiny hand-written image
(virtual_due/tiny.S): SysTick exceptions entered and returned with the frame restored, the
clock that counts them, the watchdog as a failure, WFI jumping the clock. Needs only Debian's
arm-none-eabi toolchain, not the SAM core."""
import os
import struct
import subprocess

import pytest

from virtual_due.machine import DueFailure, VirtualDue

HERE = os.path.dirname(os.path.abspath(__file__))

MODE = 0x20070010


@pytest.fixture(scope="module")
def tiny_elf(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    elf = str(out / "tiny.elf")
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m3", "-mthumb", "-nostdlib",
                    "-T", os.path.join(HERE, "virtual_due/tiny.ld"), os.path.join(HERE, "virtual_due/tiny.S"),
                    "-o", elf], check=True)
    return elf


def boot(elf, mode):
    due = VirtualDue(elf, out_dir=os.path.join(os.path.dirname(elf), "vd"))
    due.mem_write(MODE, struct.pack("<I", mode))
    return due


def word(due, addr):
    return struct.unpack("<I", due.mem_read(addr, 4))[0]


def test_systick_counts_milliseconds_and_interrupts_preserve_the_interrupted_code(tiny_elf):
    due = boot(tiny_elf, 1)
    due.run(max_s=0.25)
    ms = word(due, 0x20070000)
    assert 249 <= ms <= 250                      # one SysTick a millisecond of simulated time
    assert due.isr_count[15] == ms
    assert word(due, 0x20070008) == 0            # r2, r3, r12 and the flags came back after every tick
    assert word(due, 0x20070004) > 100000        # the main loop ran between the ticks
    assert due.sleeps == 0


def test_a_watchdog_that_is_not_restarted_fails_the_run(tiny_elf):
    due = boot(tiny_elf, 0)
    with pytest.raises(DueFailure) as e:
        due.run(max_s=1.0)
    assert "the watchdog fired" in str(e.value)
    # WDV = 15: (15 + 1) * 128 / 32768 s = 62.5 ms after the MR write
    assert 0.062 <= due.sim_s() <= 0.064


def test_a_restarted_watchdog_keeps_a_margin(tiny_elf):
    due = boot(tiny_elf, 1)
    due.run(max_s=0.2)
    assert due.wdt.min_margin > 0.99 * due.wdt.period()


def test_wfi_sleeps_until_the_next_interrupt(tiny_elf):
    due = boot(tiny_elf, 2)
    due.run(max_s=0.2)
    ms = word(due, 0x20070000)
    assert 199 <= ms <= 200
    passes = word(due, 0x20070004)
    assert ms - 1 <= passes <= ms + 1            # one pass per tick: it slept in between
    assert due.sleeps >= ms - 1
    assert due.sleep_cycles > 0.99 * due.now     # nearly all of the time asleep
    assert due.clock.c.instr < 100 * ms          # and not executing
    assert word(due, 0x20070008) == 0


def test_a_handler_starts_outside_the_it_block_it_interrupted(tiny_elf):
    """The chip clears the IT state on exception entry and restores it from the stacked
    xPSR on return. The virtual Due left it set: the Due image's SysTick_Handler, entered
    while loop() was inside an IT block, skipped its first load and wrote to flash."""
    from unicorn import arm_const as A
    it_bits = (3 << 25) | (0x3F << 10)               # EPSR's IT/ICI state
    due = boot(tiny_elf, 1)
    due.run(max_s=0.01)
    mu = due.mu
    it_state = (0x2 << 25) | (0x2C << 10)           # inside an ITT block, two to go
    mu.reg_write(A.UC_ARM_REG_XPSR, (1 << 24) | it_state)
    sp = mu.reg_read(A.UC_ARM_REG_SP)
    due.scs.pending.add(15)
    assert due.scs.take_pending(mu)
    assert mu.reg_read(A.UC_ARM_REG_XPSR) & it_bits == 0, "the handler runs under the IT condition"
    frame = struct.unpack("<8I", due.mem_read(mu.reg_read(A.UC_ARM_REG_SP), 32))
    assert frame[7] & it_bits == it_state      # kept for the return
    assert mu.reg_read(A.UC_ARM_REG_SP) < sp
