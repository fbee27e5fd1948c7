"""The ARM-emulator count's build and bench rows (host_tools/perseus/m3emu.py),
the parts the emulator runs of test_m3_count.py do not reach: the incremental
build of the bench image (a flag change rebuilds, nothing changed relinks
nothing), the bench table's row texts and the refusal of a chain that used the
wrong read, and the console's input buffer bound. Made from `make mutants`
survivors (docs/testing.md)."""
import os
import shutil
import time

import pytest

from perseus import m3emu

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

TINY_LD = """ENTRY(Reset_Handler)
SECTIONS { .text 0x80000 : { *(.text*) *(.rodata*) } .bss : { *(.bss*) *(COMMON) } }
"""


def _fake_root(tmp_path):
    """A tree with the layout build() reads: the real flags script, one source in each place."""
    root = tmp_path / "root"
    (root / "scripts").mkdir(parents=True)
    shutil.copy(os.path.join(ROOT, "scripts", "m3_image.sh"), root / "scripts" / "m3_image.sh")
    (root / "firmware" / "lib" / "one").mkdir(parents=True)
    (root / "firmware" / "lib" / "one" / "one.cpp").write_text("int one(int x) { return x + 1; }\n")
    (root / "tests_native" / "m3_bench").mkdir(parents=True)
    (root / "tests_native" / "m3_bench" / "main.cpp").write_text(
        "int one(int);\nvolatile int sink;\nextern \"C\" void Reset_Handler() { sink = one(sink); for (;;) {} }\n")
    (root / "tests_native" / "m3_bench" / "bench.ld").write_text(TINY_LD)
    (root / "tests_native" / "m3_image").mkdir(parents=True)
    (root / "tests_native" / "m3_image" / "startup.cpp").write_text("extern \"C\" void _exit(int) { for (;;) {} }\n")
    return root


@pytest.mark.skipif(shutil.which("arm-none-eabi-g++") is None, reason="no arm-none-eabi-g++")
def test_build_compiles_and_links_then_redoes_only_what_changed(tmp_path):
    root = _fake_root(tmp_path)
    out = str(tmp_path / "out")
    said = []
    elf = m3emu.build(root=str(root), out=out, log=said.append)
    assert os.path.exists(elf) and os.path.getsize(elf) > 0        # linked
    assert said == ["m3 bench image: compiling 3 of 3 sources"]
    objs = [os.path.join(out, "obj", f) for f in os.listdir(os.path.join(out, "obj")) if f.endswith(".o")]
    assert len(objs) == 3
    # every object older than the image: a second build compiles and links nothing
    old = time.time() - 100
    for d, _, files in os.walk(str(root)):
        for f in files:
            os.utime(os.path.join(d, f), (old - 20, old - 20))
    for o in objs:
        os.utime(o, (old, old))
    os.utime(os.path.join(out, "flags.stamp"), (old - 10, old - 10))
    os.utime(elf, (old + 50, old + 50))
    said.clear()
    assert m3emu.build(root=str(root), out=out, log=said.append) == elf
    assert said == []
    assert os.path.getmtime(elf) == old + 50
    # a changed flag rebuilds every source
    script = root / "scripts" / "m3_image.sh"
    script.write_text(script.read_text().replace("-Wextra", "-Wextra -Wshadow"))
    m3emu.build(root=str(root), out=out, log=said.append)
    assert said == ["m3 bench image: compiling 3 of 3 sources"]
    assert os.path.getmtime(elf) > old + 50
    assert "-Wshadow" in open(os.path.join(out, "flags.stamp")).read()


@pytest.mark.skipif(shutil.which("arm-none-eabi-g++") is None, reason="no arm-none-eabi-g++")
def test_a_link_that_fails_is_an_error_with_the_linkers_words(tmp_path):
    root = _fake_root(tmp_path)
    (root / "firmware" / "lib" / "one" / "one.cpp").write_text("int two(int x) { return x + 2; }\n")
    with pytest.raises(m3emu.M3Error, match=r"(?s)linking the bench image:.*one\(int\)") as e:
        m3emu.build(root=str(root), out=str(tmp_path / "out"))
    assert "b'" not in str(e.value) and "\\n" not in str(e.value)    # the linker's own lines, as text


def test_flags_change_is_seen_whichever_way_the_stamp_sorts(tmp_path):
    # a stamp whose text sorts after the flags now (a flag removed, say) is a change too
    root = _fake_root(tmp_path)
    out = tmp_path / "out"
    (out / "obj").mkdir(parents=True)
    cpu, cxx = m3emu.image_flags(str(root))
    stamp = out / "flags.stamp"
    stamp.write_text("~" + " ".join(cxx))     # '~' sorts after every flag
    try:
        m3emu.build(root=str(root), out=str(out))
    except m3emu.M3Error:
        pass                                    # no compiler needed: only the stamp is looked at
    assert stamp.read_text().startswith(" ".join(cxx))


class _FakeBench(object):
    """What bench_rows reads of a Bench after a run: its calls, counters and profile."""

    def __init__(self, calls, counters):
        self.calls, self._counters = calls, counters

    def counter(self, name):
        return self._counters[name]

    def function_profile(self):
        return [(3000, "dxl::Master::poll(unsigned int)"), (1000, "traj_sample(x)")]


def _cycles(fast, n=10):
    calls = [m3emu.Call("setup", 0, "", 1000, 1000, 1000, 1000, 0, 0, 300, 0)]
    for k in range(n):
        hi = 8400 if k == 3 else 6000
        calls.append(m3emu.Call("cycle", k, "smooth", 3000, 4200, 5040, hi, 120, 30, 512, 0, goals=k + 1))
        calls.append(m3emu.Call("loop", k, "smooth", 500, 500, 600, 700, 5, 1, 800, 0, goals=k + 1))
    return _FakeBench(calls, {"sync_writes": n, "sync_reads": 0 if fast else n, "fast_sync_reads": n if fast else 0})


def _upload():
    calls = [m3emu.Call("setup", 0, "", 1000, 1000, 1000, 1000, 0, 0, 300, 0),
             m3emu.Call("cycle", 0, "running", 3000, 4200, 5040, 6000, 0, 0, 500, 0),
             m3emu.Call("loop", 0, "put", 8400, 8400, 16800, 25200, 0, 0, 700, 0),
             m3emu.Call("loop", 1, "upload+commit", 84000, 84000, 168000, 252000, 0, 0, 900, 0)]
    return _FakeBench(calls, {})


def _patched(monkeypatch, fast=lambda servo_firmware: servo_firmware >= 45):
    """bench_rows on fake runs: servos of Firmware Version 45 or later read with Fast Sync Read."""
    monkeypatch.setattr(m3emu, "build", lambda log=None: "bench.elf")
    monkeypatch.setattr(m3emu, "measure_cycles",
                        lambda elf, cycles, servo_firmware, log: (_cycles(fast(servo_firmware)), None))
    monkeypatch.setattr(m3emu, "measure_upload", lambda elf, waypoints, log: (_upload(), None, 4321))


class _Row(object):
    def __init__(self, name, value, unit, target, kind, detail, fmt):
        self.name, self.value, self.unit, self.target, self.kind, self.detail, self.fmt = (
            name, value, unit, target, kind, detail, fmt)


def test_bench_rows_say_each_reads_figures(monkeypatch):
    _patched(monkeypatch)
    rows = {r.name: r for r in m3emu.bench_rows(_Row, cycles=10, waypoints=40)}
    for read in ("fast sync read", "sync read"):
        instr = rows["control_cycle, %s: Thumb-2 instructions (ARM emulator)" % read]
        assert instr.value == 3000 and instr.kind == "info"
        assert instr.detail == ("mean of 10 smooth 1 kHz cycles, goals moving in 10; worst 3000; top: "
                                "dxl::Master::poll 300, traj_sample 100")
        worst = rows["control_cycle, %s: worst M3 cycles" % read]
        assert (worst.value, worst.target, worst.kind) == (8400, m3emu.CYCLE_BUDGET, "max")
        assert worst.detail == ("high bound (CPI 2.80); buffer model 5040, low 4200 (CPI 1.68 / 1.40); "
                                "3000 instructions, 120 taken branches, 30 flash data reads")
        share = rows["control_cycle, %s: worst share of 84 MHz M3 @ 1 kHz" % read]
        assert share.value == pytest.approx(10.0) and share.target == 10.0
        assert share.detail == "high bound; buffer model 6.0 %, low 5.0 %"
    loop = rows["longest loop() call, 40-waypoint upload/commit/run/stop"]
    assert loop.value == pytest.approx(3.0) and loop.target == m3emu.LOOP_BUDGET_MS
    assert loop.detail == ("high bound; in 'upload+commit': 84000 instructions, buffer model 2.0 ms, low 1.0 ms; "
                           "longest per step: put 0.30, upload+commit 3.00")
    assert rows["stack high-water: control_cycle()"].value == 512
    assert rows["stack high-water: loop()"].value == 900
    assert rows["stack need: loop() + control interrupt"].value == 512 + 900 + 32


@pytest.mark.parametrize("read", ["fast sync read", "sync read"])
def test_bench_rows_refuse_a_chain_on_the_other_read(monkeypatch, read):
    # the servos say 52 (Fast Sync Read) or 44 (Sync Read only): a chain on the other one is refused, by name
    _patched(monkeypatch, fast=lambda servo_firmware: read == "sync read")
    with pytest.raises(m3emu.M3Error, match="the chain did not use the %s it was set up for" % read):
        m3emu.bench_rows(_Row, cycles=10, waypoints=40)


def test_console_takes_input_up_to_its_buffer_and_refuses_more():
    elf = m3emu.build()
    b = m3emu.Bench(elf)
    cap = b.img.symbols["bench_in"][1]
    assert cap >= 64
    b.type(b"x" * (cap - 1))
    b.type(b"y")                                   # exactly full is accepted
    assert b.counter("in_len") == cap
    with pytest.raises(m3emu.M3Error, match="console input over %d bytes" % cap):
        b.type(b"z")


def test_a_hook_unicorn_refuses_is_an_error_naming_it(monkeypatch):
    from unicorn.unicorn_py3 import unicorn as ucpy
    elf = m3emu.build()
    monkeypatch.setattr(ucpy.uclib, "uc_hook_add", lambda *args: 5)    # UC_ERR_HOOK... any non-zero code
    with pytest.raises(m3emu.M3Error, match=r"uc_hook_add\(\d+\) failed: 5"):
        m3emu.Bench(elf)


def test_a_marker_code_the_host_does_not_know_is_an_error_naming_it():
    from unicorn import arm_const
    b = m3emu.Bench(m3emu.build())
    b.mu.reg_write(arm_const.UC_ARM_REG_R0, 99)
    with pytest.raises(m3emu.M3Error, match=r"unexpected bench_mark\(99\)"):
        b._on_mark(b.mu, b.img.addr("bench_mark") & ~1, 2, None)


def test_cycle_figures_of_a_run_that_ends_on_a_counted_cycle():
    # the window's goal moves run from the loop before its first cycle to the call after
    # its last: when the run ends on that cycle, to the cycle itself
    calls = [m3emu.Call("loop", 0, "warm-up", 500, 500, 600, 700, 5, 1, 800, 0, goals=7)]
    for k in range(4):
        calls.append(m3emu.Call("cycle", k, "smooth", 3000 + k, 4200, 5040, 6000 + k, 120, 30, 512, 0, goals=8 + k))
    b = _FakeBench(calls, {"sync_writes": 4, "sync_reads": 0, "fast_sync_reads": 4})
    c = m3emu.cycle_figures(b)
    assert c["n"] == 4 and c["goal_changes"] == 11 - 7
    assert c["worst"].index == 3 and c["instr_max"] == 3003
    assert c["loop_stack_max"] == 800
    assert (c["instr_mean"], c["lo_mean"], c["sim_mean"], c["hi_mean"]) == (3001.5, 4200, 5040, 6001.5)
    assert (c["cpi_lo"], c["cpi_sim"], c["cpi_hi"]) == pytest.approx((4200 / 3001.5, 5040 / 3001.5, 6001.5 / 3001.5))
    lines = m3emu.report_lines(c, [])
    assert lines[5] == "  stack high-water: control_cycle 512 B, loop() 800 B in that run"
    assert lines[6] == "  chain: 4 goal writes and 4 reads in all; goals moved in 4 of the 4 cycles counted"


def test_the_swing_starts_and_ends_at_rest_where_the_fake_arm_rests():
    text = m3emu.swing_ptrj(41, 100, "SW").decode()
    rows = [line.split() for line in text.splitlines() if line[:1].isdigit()]
    assert len(rows) == 41 and rows[0][0] == "0" and rows[-1][0] == "4000"
    assert rows[0][1:] == ["2048", "2048", "2048", "1"] and rows[-1][1:] == ["2048", "2048", "2048", "1"]
    mid = [int(v) for v in rows[20][1:]]       # 2 s in, full swing: R2 and the gripper away from rest
    assert mid[2] < 2048 - 50 and mid[3] > 1 + 50


def test_the_buffer_model_adds_wait_states_to_each_code_and_each_data_miss():
    d = {"lo": 100, "sim": 100, "hi": 100, "taken": 0, "code_miss": 1, "data_miss": 1, "flash_reads": 0}
    lo, sim, hi = m3emu.cycle_bounds(d)
    assert (lo, sim, hi) == (100, 100 + 2 * m3emu.FWS, 100)
    d.update(code_miss=3, data_miss=0)
    assert m3emu.cycle_bounds(d)[1] == 100 + 3 * m3emu.FWS


def test_goal_moves_are_counted_from_the_call_before_the_first_cycle():
    # two warm-up calls before the window: the moves are those after the second (goals 7),
    # not after the window's own first cycle
    calls = [m3emu.Call("setup", 0, "", 1000, 1000, 1000, 1000, 0, 0, 300, 0, goals=0),
             m3emu.Call("loop", 0, "warm-up", 500, 500, 600, 700, 5, 1, 800, 0, goals=7)]
    for k in range(4):
        calls.append(m3emu.Call("cycle", k, "smooth", 3000, 4200, 5040, 6000, 120, 30, 512, 0, goals=9 + k))
    calls.append(m3emu.Call("loop", 1, "smooth", 500, 500, 600, 700, 5, 1, 800, 0, goals=13))
    c = m3emu.cycle_figures(_FakeBench(calls, {"sync_writes": 4, "sync_reads": 0, "fast_sync_reads": 4}))
    assert c["goal_changes"] == 13 - 7


def test_the_worst_cycles_share_of_the_period_keeps_its_decimal():
    calls = [m3emu.Call("cycle", 0, "smooth", 3000, 4452, 6300, 8820, 120, 30, 512, 0, goals=1)]
    c = m3emu.cycle_figures(_FakeBench(calls, {"sync_writes": 1, "sync_reads": 0, "fast_sync_reads": 1}))
    line = [l for l in m3emu.report_lines(c, []) if "worst share" in l][0]
    # 4452 / 6300 / 8820 cycles of the 84 000 of a 1 kHz period
    assert line.endswith("worst share of 84 MHz at 1 kHz 5.3 / 7.5 / 10.5 %% (budget %d cycles)" % m3emu.CYCLE_BUDGET)


def test_the_swing_moves_r2_only_below_its_rest_and_the_gripper_only_above():
    text = m3emu.swing_ptrj(41, 100, "SW").decode()
    rows = [[int(v) for v in line.split()] for line in text.splitlines() if line[:1].isdigit()]
    r2, grip = [r[3] for r in rows], [r[4] for r in rows]
    assert all(1848 <= v <= 2048 for v in r2) and all(1 <= v <= 201 for v in grip)
    # 2 s in, the full swing: R2 half a period of its slow swing away (200 counts), the gripper a third (150)
    assert (r2[20], grip[20]) == (1848, 151)


def test_instructions_outside_the_flash_are_left_out_of_the_cost_tables(tmp_path):
    class _Img(object):
        code = {m3emu.FLASH_BASE: ("nop", "", 2),
                m3emu.FLASH_BASE + m3emu.FLASH_SIZE: ("nop", "", 2),      # the first address past the flash
                m3emu.FLASH_BASE - 2: ("nop", "", 2)}
    c = m3emu.Counting(None, _Img(), m3emu.build_hook(str(tmp_path)), count=False)
    t_len = c._tabs[0]
    assert t_len[0] == 2 and sum(t_len) == 2


def test_an_up_to_date_hook_is_not_compiled_again(tmp_path, monkeypatch):
    so = m3emu.build_hook(str(tmp_path))
    assert os.path.getmtime(so) >= os.path.getmtime(os.path.join(os.path.dirname(m3emu.__file__), "m3hook.c"))

    def no_compiler(*args, **kwargs):
        raise AssertionError("compiled again: %r" % (args,))
    monkeypatch.setattr(m3emu.subprocess, "run", no_compiler)
    assert m3emu.build_hook(str(tmp_path)) == so


def test_an_emulation_that_ends_before_its_driver_is_an_error_with_the_console():
    b = m3emu.Bench(m3emu.build())
    b.mu.emu_start = lambda begin, until: None        # returns at once: the driver never said stop
    with pytest.raises(m3emu.M3Error) as e:
        b.run(lambda bench: True)
    assert str(e.value) == "emulation ended before the driver was done; console:\n" + b.out_text[-2000:]


def test_a_conditional_load_carries_its_architecture_condition_code():
    # ARMv7-M's condition field (ARM ARM A7.3): what m3hook.c tests against the flags
    codes = ["eq", "ne", "cs", "cc", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le"]
    for value, cc in enumerate(codes):
        d = m3emu.load_address(0x80000, "ldr" + cc, "r0, [r1, #4]")
        assert d is not None and d[-1] == value, (cc, d)
    assert m3emu.load_address(0x80000, "ldrhs", "r0, [r1, #4]")[-1] == 2
    assert m3emu.load_address(0x80000, "ldrlo", "r0, [r1, #4]")[-1] == 3
    assert m3emu.load_address(0x80000, "ldr", "r0, [r1, #4]")[-1] == 14      # always


def test_the_cost_tables_cover_the_whole_512_kb_flash_of_the_sam3x8e(tmp_path):
    last = 0x00080000 + 512 * 1024 - 2                  # the SAM3X8E's flash: 0x80000, 512 KB (datasheet)

    class _Img(object):
        code = {last: ("nop", "", 2)}
    c = m3emu.Counting(None, _Img(), m3emu.build_hook(str(tmp_path)), count=False)
    assert c._tabs[0][(last - 0x00080000) >> 1] == 2


EXIDX_C = """int sink;
void __aeabi_unwind_cpp_pr0(void) {}
int twice(int x) { return 2 * x; }
void Reset_Handler(void) { sink = twice(sink); for (;;) {} }
"""
EXIDX_LD = """ENTRY(Reset_Handler)
SECTIONS { .text 0x80000 : { *(.text*) } .ARM.exidx : { *(.ARM.exidx*) } .bss : { *(.bss*) *(COMMON) } }
"""


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no arm-none-eabi-gcc")
def test_the_image_loads_its_pt_load_segment_and_not_the_unwind_table_header(tmp_path):
    """Image.segments: the PT_LOAD segments only, not the linker's PT_ARM_EXIDX header over the unwind table."""
    import subprocess
    from elftools.elf.elffile import ELFFile
    (tmp_path / "a.c").write_text(EXIDX_C)
    (tmp_path / "a.ld").write_text(EXIDX_LD)
    elf = str(tmp_path / "a.elf")
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m3", "-mthumb", "-O1", "-funwind-tables", "-nostdlib",
                    "-T", str(tmp_path / "a.ld"), str(tmp_path / "a.c"), "-o", elf], check=True)
    with open(elf, "rb") as f:
        segs = [(s["p_type"], s["p_paddr"], s["p_filesz"], s.data()) for s in ELFFile(f).iter_segments()]
    assert sorted(s[0] for s in segs) == ["PT_ARM_EXIDX", "PT_LOAD"]
    assert all(s[2] > 0 for s in segs)                     # both hold bytes: only the type tells them apart
    load = next(s for s in segs if s[0] == "PT_LOAD")
    assert load[1] == 0x80000
    assert m3emu.Image(elf).segments == [(0x80000, load[3])]


def test_the_upload_run_counts_200_loop_calls_after_stop(monkeypatch):
    """measure_upload: put, data, run, 1000 calls of running, `stop`, then 0.2 s (200 loop() calls) more."""
    typed, phases = [], []

    class _Bench(object):
        def __init__(self, elf, servo_firmware=52, log=None):
            self.out_text = "* chain ok bring-up\n"
            self.phase, self.profile_on = "", False

        def type(self, data):
            typed.append(data)
            text = data.decode() if isinstance(data, bytes) else data
            if text.startswith("put BIG "):
                self.out_text += "ok ready BIG\n"
            elif text.startswith("PTRJ 1"):
                self.out_text += "ok stored BIG\n"
            elif text == "run BIG smooth\n":
                self.out_text += "ok run BIG\n* run started\n"

        def run(self, driver):
            while driver(self):
                phases.append(self.phase)
            phases.append(self.phase)

    monkeypatch.setattr(m3emu, "Bench", _Bench)
    b, s, size = m3emu.measure_upload("bench.elf", waypoints=12, step_ms=100, run_s=1.0)
    assert s.failure is None and size == len(typed[1])
    assert [x if isinstance(x, str) else "<data>" for x in typed] == [
        m3emu.put_line("BIG", typed[1]), "<data>", "run BIG smooth\n", "stop\n"]
    assert phases.count("running") == 1000
    assert phases.count("stop") == 200
    assert phases[-1] == "stop"
