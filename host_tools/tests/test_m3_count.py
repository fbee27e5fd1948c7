"""The ARM-emulator instruction count (host_tools/perseus/m3emu.py): the
benchmark image builds with the Due image's flags, runs under unicorn, and a
short run gives sane figures: the marker seen around every call, the chain
brought up over the emulated bus, every counted cycle writing moving goals,
the cost model's bounds in order, an upload's check the longest loop() call."""
import os
import re

import pytest

from perseus import m3emu

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def elf():
    return m3emu.build()


def test_flags_are_the_size_images():
    cpu, cxx = m3emu.image_flags()
    text = open(os.path.join(ROOT, "scripts", "m3_image.sh")).read()
    line = re.search(r"^CXXFLAGS=\((.*?)\)\s*$", text, re.M | re.S).group(1)
    lto = re.search(r"^LTOFLAGS=\((.*?)\)\s*$", text, re.M | re.S).group(1).split()
    for word in line.split():
        if word not in ('"${CPUFLAGS[@]}"', '"${LTOFLAGS[@]}"'):
            assert word in cxx
    assert cpu == ["-mcpu=cortex-m3", "-mthumb"] and cxx[:2] == cpu
    assert lto and all(w in cxx for w in lto)  # the bench image is link-time optimised as the Due is


def test_cost_model_reads_thumb2_mnemonics():
    cost = m3emu.instr_cost
    assert cost("ldr.w", "r3, [r2, #4]", False) == (2, 2)
    assert cost("ldrb", "r3, [r2, #1]", True) == (1, 2)       # pipelined after a load
    assert cost("ldrne", "r0, [r1]", False) == (2, 2)          # conditional in an IT block
    assert cost("pop", "{r4, r5, r6, pc}", False) == (5, 5)    # 1 + N
    assert cost("ldmia.w", "r3!, {r0-r3}", False) == (5, 5)
    assert cost("umull", "r0, r1, r2, r3", False) == (3, 5)
    assert cost("udiv", "r0, r1, r2", False) == (2, 12)
    assert cost("ittt", "eq", False) == (0, 1)
    assert cost("bne.n", "80c4", False) == (1, 1)              # the refill is added per taken branch
    assert cost("bls.n", "80c4", False) == (1, 1)
    assert cost("adds", "r0, #1", False) == (1, 1)


def test_control_cycles_counted_on_a_healthy_chain(elf):
    b, _ = m3emu.measure_cycles(elf, cycles=100, servo_firmware=52)
    c = m3emu.cycle_figures(b)
    assert "* chain ok bring-up" in b.out_text and "* run approached" in b.out_text
    assert c["n"] >= 99
    kinds = set(x.kind for x in b.calls)
    assert kinds == {"setup", "cycle", "loop"}          # the marker was seen around every call
    assert c["goal_changes"] >= 0.95 * c["n"]           # goals moved: the cycles did their work
    assert c["fast_reads"] > 0 and c["sync_writes"] >= c["n"]
    w = c["worst"]
    assert 1000 < c["instr_mean"] <= c["instr_max"] < 200000
    assert w.instr <= w.lo <= w.sim <= w.hi             # every bound is at least 1 cycle an instruction
    assert 0 < c["stack_max"] < 16384 and 0 < c["loop_stack_max"] < 16384
    prof = b.function_profile()
    assert prof and sum(v for v, _ in prof) == sum(x.instr for x in b.calls if x.kind == "cycle" and x.phase == "smooth")
    assert any(name.startswith("dxl::") for _, name in prof[:10])


def test_counting_changes_nothing_the_firmware_does(elf):
    # unicorn 2.1's memory hooks broke Thumb IT blocks (unicorn issue #2309):
    # with the old flash-read hook the -O2 image skipped two instructions after
    # a strlen() and faulted in store_path_join(). The counted run must do
    # exactly what a run with no counting hooks does.
    counted, _ = m3emu.measure_cycles(elf, cycles=50, servo_firmware=52, profile=False, warmup=100)
    bare, _ = m3emu.measure_cycles(elf, cycles=50, servo_firmware=52, profile=False, warmup=100, count=False)
    assert counted.out_text == bare.out_text
    for name in ("sync_writes", "sync_reads", "fast_sync_reads", "goal_changes", "now_lo"):
        assert counted.counter(name) == bare.counter(name), name
    assert [(c.kind, c.goals) for c in counted.calls] == [(c.kind, c.goals) for c in bare.calls]
    assert sum(c.instr for c in counted.calls) > 0 and sum(c.instr for c in bare.calls) == 0
    assert sum(c.flash_reads for c in counted.calls if c.kind == "cycle") > 0


def test_flash_reads_are_found_from_each_loads_registers():
    la = m3emu.load_address
    lit = la(0x80002, "ldr", "r3, [pc, #28]\t@ (80020 <x>)")
    assert lit[0] == m3emu.LD_ABS and lit[4] == 0x80020           # Align(PC, 4) + 28
    assert la(0x80000, "ldr", "r3, [sp, #4]") is None             # the stack is RAM
    assert la(0x80000, "pop", "{r4, pc}") is None
    assert la(0x80000, "str", "r0, [r1]") is None
    assert la(0x80000, "ldreq.w", "r3, [r1], #4")[1:] == (1, m3emu.NO_REG, 0, 4, True, 1, False, 0)
    assert la(0x80000, "ldr", "r3, [r2, r1, lsl #2]")[1:6] == (2, 1, 2, 0, False)
    assert la(0x80000, "ldrd", "r2, r3, [r0, #8]")[6] == 2
    assert la(0x80000, "ldmia.w", "r3!, {r0-r3}")[6] == 4
    assert la(0x80000, "ldmdb", "r0, {r1, r2}")[7] is True
    assert la(0x80000, "tbh", "[pc, r3, lsl #1]")[1:4] == (15, 3, 1)
    assert la(0x80000, "ldrbne.w", "r3, [r1, #1]!")[8] == 1         # ne


def test_sync_read_fallback_is_counted(elf):
    b, _ = m3emu.measure_cycles(elf, cycles=20, servo_firmware=44, profile=False, warmup=100)
    c = m3emu.cycle_figures(b)
    assert c["fast_reads"] == 0 and c["reads"] > c["n"]
    assert c["instr_mean"] > 1000


def test_upload_check_is_the_longest_loop_call(elf):
    b, _, nbytes = m3emu.measure_upload(elf, waypoints=40, run_s=0.05)
    up = m3emu.upload_figures(b, nbytes, 40)
    assert "ok stored BIG" in b.out_text and "* run started" in b.out_text
    phases = dict(up["longest_by_phase"])
    assert phases["upload+commit"].instr > 20 * phases["running"].instr   # the check dominates
    assert up["longest"].phase in ("upload+commit", "run")
    assert up["longest"].ms_hi > up["longest"].ms_lo > 0
    assert 0 < up["loop_stack"] < 16384
