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
    assert cost("umlal", "r0, r1, r2, r3", False) == (4, 7)
    assert cost("udiv", "r0, r1, r2", False) == (2, 12)
    assert cost("ittt", "eq", False) == (0, 1)
    assert cost("bne.n", "80c4", False) == (1, 1)              # the refill is added per taken branch
    assert cost("bls.n", "80c4", False) == (1, 1)
    assert cost("adds", "r0, #1", False) == (1, 1)


# Instruction sequences whose cycles are known from the facts the cost model
# rests on: the Cortex-M3 TRM's instruction timings (ADD 1, LDR 2, UDIV 2..12,
# a taken branch 1 + P with the pipeline refill P = 1..3, a not-taken one 1)
# and the SAM3X8E's flash at 84 MHz (4 wait states, FWS = 4: a 128-bit line
# every 5 cycles, and a fetch from a new line or a data read waits 4 cycles).
SEQUENCES = """
    .syntax unified
    .cpu cortex-m3
    .thumb
    .text
    .global wide_begin, wide_end, narrow_begin, narrow_end, loop_begin, loop_end
    .global lit_begin, lit_end, div_begin, div_end
    .balign 16
wide_begin:                 @ 8 x 4 bytes: two flash lines
    .rept 8
    add.w r0, r0, #1
    .endr
wide_end:
    nop
    .balign 16
narrow_begin:               @ 16 x 2 bytes: the same two lines
    .rept 16
    adds r0, #1
    .endr
narrow_end:
    nop
    .balign 16
loop_begin:                 @ 4 passes: the branch taken 3 times
    movs r0, #4
1:  subs r0, #1
    bne 1b
loop_end:
    nop
    .balign 16
lit_begin:                  @ a literal load: one data read from flash
    ldr r1, =0x12345678
    adds r0, #1
    adds r0, #1
    adds r0, #1
lit_end:
    nop
    .ltorg
    .balign 16
div_begin:                  @ 4 x udiv.w: one line
    .rept 4
    udiv r0, r1, r2
    .endr
div_end:
    nop
"""


@pytest.fixture(scope="module")
def sequences(tmp_path_factory):
    import subprocess
    d = tmp_path_factory.mktemp("m3seq")
    (d / "s.S").write_text(SEQUENCES)
    subprocess.run(["arm-none-eabi-as", "-mcpu=cortex-m3", "-mthumb", "-o", str(d / "s.o"), str(d / "s.S")],
                   check=True)
    subprocess.run(["arm-none-eabi-ld", "-Ttext=0x%x" % m3emu.FLASH_BASE, "-e", "wide_begin", "-o",
                    str(d / "s.elf"), str(d / "s.o")], check=True)
    return str(d / "s.elf")


def test_cost_model_gives_the_known_cycles_of_instruction_sequences(sequences):
    def run(name, **regs):
        d = m3emu.count_stretch(sequences, name + "_begin", name + "_end", regs=regs)
        return d["instr"], d["lo"], d["hi"], d["taken"], d["flash_reads"]
    assert (m3emu.FWS, m3emu.FLASH_LINE, m3emu.FLASH_ACCESS) == (4, 16, 5)
    # 8 ADD.W, 1 cycle each: low 8; the two lines take 2 x 5 cycles to arrive: high 10
    assert run("wide") == (8, 8, 10, 0, 0)
    # 16 ADDS: 16 cycles both ways, the fetch (10) keeps up
    assert run("narrow") == (16, 16, 16, 0, 0)
    # MOVS + 4 x (SUBS, BNE), the branch taken 3 times. Low: 9 + 3 x P(1) = 12.
    # High: each of the 4 blocks waits for its line (5 cycles, more than its 2-3
    # instructions) = 20, and each taken branch P(3) + FWS(4) = 21: 41
    assert run("loop") == (9, 12, 41, 3, 0)
    # LDR from the literal pool 2 + 3 ADDS: low 5; high: the line 5 + the data read's 4 wait states
    assert run("lit") == (4, 5, 9, 0, 1)
    # UDIV 2..12 cycles: 4 of them 8 low, 48 high
    assert run("div", r1=1000, r2=7) == (4, 8, 48, 0, 0)


def test_report_lines_say_the_figures():
    # a worst cycle of 8 400 high-bound cycles is 10.0 % of 84 MHz at 1 kHz
    worst = m3emu.Call("cycle", 7, "smooth", 3000, 4200, 6300, 8400, 120, 30, 900, 0)
    cyc = {"worst": worst, "n": 100, "fast_reads": 100, "instr_mean": 2500.4, "instr_max": 3000, "lo_mean": 3000,
           "sim_mean": 4000, "hi_mean": 6000, "cpi_lo": 1.2, "cpi_sim": 1.6, "cpi_hi": 2.4, "stack_max": 512,
           "loop_stack_max": 1024, "sync_writes": 100, "reads": 100, "goal_changes": 98}
    prof = [(150000, "dxl::Master::poll(unsigned int)"), (50000, "traj_sample")]
    long_call = m3emu.Call("loop", 3, "upload+commit", 84000, 84000, 168000, 252000, 0, 0, 700, 0)
    up = {"waypoints": 40, "bytes": 1234, "loops": 56, "longest_by_phase": [("upload+commit", long_call)],
          "loop_stack": 700, "cycle_stack": 500}
    lines = m3emu.report_lines(cyc, prof, up)
    assert lines[0] == "control_cycle: 100 cycles counted (phase smooth), Fast Sync Read read"
    assert lines[3] == ("  worst cycle (#7): 3000 instructions, 4200 / 6300 / 8400 cycles, 120 taken branches, "
                        "30 flash data reads")
    assert lines[4] == ("  CPI 1.20 / 1.60 / 2.40; worst share of 84 MHz at 1 kHz 5.0 / 7.5 / 10.0 % "
                        "(budget 8400 cycles)")
    assert "       1500  75.0 %  dxl::Master::poll(unsigned int)" in lines   # per cycle, share of all
    assert "        500  25.0 %  traj_sample" in lines
    assert "upload of 40 waypoints (1234 B), commit, run, stop: 56 loop() calls" in lines
    assert "  longest loop() in upload+commit:      84000 instructions, 1.00 / 2.00 / 3.00 ms (call #3)" in lines
    assert lines[-1] == "  stack high-water: loop() 700 B, control_cycle 500 B during it"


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
    # a depth in bytes: the cycle's frames (a dozen registers saved at least) below where it began
    assert isinstance(c["stack_max"], int) and c["stack_max"] >= 48
    for kind in ("cycle", "loop"):    # each kind's calls numbered 0, 1, 2, ... in the order they ran
        assert [x.index for x in b.calls if x.kind == kind] == list(range(sum(x.kind == kind for x in b.calls)))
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


def test_load_descriptor_packs_every_field_where_m3hook_reads_it():
    # m3hook.c: kind bits 0-1, base 2-5, index 6-9, shift 10-11, cond 12-15,
    # post 16, words 17-21, decrement 22; the immediate beside it
    d = (m3emu.LD_REG, 9, 3, 2, -8, True, 17, True, 11)
    word, imm = m3emu.pack_load(d)
    fields = (word & 3, (word >> 2) & 0xF, (word >> 6) & 0xF, (word >> 10) & 3, (word >> 12) & 0xF,
              (word >> 16) & 1, (word >> 17) & 0x1F, (word >> 22) & 1)
    assert fields == (m3emu.LD_REG, 9, 3, 2, 11, 1, 17, 1) and imm == -8
    assert word >> 23 == 0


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
