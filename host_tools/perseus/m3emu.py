"""The firmware's control cycle and loop() counted in real Thumb-2 instructions.

The whole App is built with the Due image's compiler flags (read from
scripts/m3_image.sh, so the two cannot drift apart) into a benchmark ELF
(tests_native/m3_bench: a board of fakes, a healthy four-servo chain), which
runs under the `unicorn` ARM emulator (Cortex-M3 model, Thumb-2). A block
hook counts every executed instruction; the harness calls `bench_mark()`
around each `App::control_cycle()` and `App::loop()` call, so each call gets
its own count, and the fakes' work between the calls is never counted. The
host drives the firmware through its console with the ordinary host-link
text protocol (docs/host-link.md): `put NAME SIZE CRC`, the data, `run`,
`stop`.

Instructions become cycles through a cost model of the SAM3X8E at 84 MHz
(see docs/performance.md, "Thumb-2 instructions under an ARM emulator"):
each instruction's cycles from the Cortex-M3 TRM's table (zero wait states),
and for flash wait states (FWS = 4, 128-bit flash reads, sequential code
prefetch on) a penalty per taken branch and per data read from flash:

    low:  TRM minimum (loads pipelined, branch refill P = 1), every fetch hits
          the flash read buffer: no wait state
    high: TRM maximum (P = 3, slow multiplies/divides), every taken branch and
          every data read from flash waits the full 4 wait states, and no
          straight-line run is faster than its 128-bit lines take to fetch
          (5 cycles per 16 bytes)

The stack is painted before start and each call's high-water mark is read
back at its end mark.
"""
import hashlib
import os
import re
import shlex
import subprocess
import time
import zlib
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

M3_HZ = 84e6
FWS = 4                 # flash wait states the Arduino core sets at 84 MHz (system_sam3xa.c)
FLASH_LINE = 16         # bytes per flash read (FAM = 0: 128-bit access)
FLASH_ACCESS = FWS + 1  # cycles per flash read
CYCLE_BUDGET = 8400     # 10 % of 84 MHz at 1 kHz
LOOP_BUDGET_MS = 20.0   # longest loop() call the control period tolerates (issue 12, item 5)

FLASH_BASE, FLASH_SIZE = 0x00080000, 512 * 1024
RAM_BASE, RAM_SIZE = 0x20070000, 96 * 1024
EXT_BASE = 0x60000000
PAINT = 0xA5

MARK_SETUP_BEGIN, MARK_SETUP_END = 1, 2
MARK_CYCLE_BEGIN, MARK_CYCLE_END = 3, 4
MARK_LOOP_BEGIN, MARK_LOOP_END = 5, 6


class M3Error(Exception):
    """The image could not be built or run as expected."""


# --- building ----------------------------------------------------------------------

def _bash_array(script, name):
    """The words of `NAME=(...)` in a bash script, "${OTHER[@]}" expanded."""
    text = open(script).read()
    m = re.search(r"^%s=\((.*?)\)\s*$" % name, text, re.M | re.S)
    if not m:
        raise M3Error("%s has no %s=(...) line" % (script, name))
    return shlex.split(m.group(1).replace("\n", " "))


def image_flags(root=ROOT):
    """CPU and C++ flags of the Due size image (scripts/m3_image.sh)."""
    script = os.path.join(root, "scripts", "m3_image.sh")
    cpu = _bash_array(script, "CPUFLAGS")
    lto = _bash_array(script, "LTOFLAGS")
    cxx = []
    for w in _bash_array(script, "CXXFLAGS"):
        cxx += cpu if w == "${CPUFLAGS[@]}" else (lto if w == "${LTOFLAGS[@]}" else [w])
    if "-mcpu=cortex-m3" not in cxx or not ({"-Os", "-O2"} & set(cxx)):
        raise M3Error("unexpected flags in %s: %s" % (script, " ".join(cxx)))
    return cpu, cxx


def _is_lto(flag):
    return flag.startswith("-flto") or flag == "-ffat-lto-objects"


def _sources(root):
    out = []
    for d, _, files in os.walk(os.path.join(root, "firmware", "lib")):
        out += [os.path.join(d, f) for f in files if f.endswith(".cpp")]
    bench = os.path.join(root, "tests_native", "m3_bench")
    out += [os.path.join(bench, f) for f in os.listdir(bench) if f.endswith(".cpp")]
    out.append(os.path.join(root, "tests_native", "m3_image", "startup.cpp"))
    return sorted(out)


def _stale(obj, dep, stamp):
    if not (os.path.exists(obj) and os.path.exists(dep)):
        return True
    t = os.path.getmtime(obj)
    if os.path.getmtime(stamp) > t:
        return True
    words = open(dep).read().replace("\\\n", " ").split()
    for w in words[1:]:
        if w.endswith(":"):
            continue
        if not os.path.exists(w) or os.path.getmtime(w) > t:
            return True
    return False


def build(root=ROOT, out=None, jobs=2, log=None):
    """Compiles what changed and links build/m3-count/perseus-m3-bench.elf."""
    out = out or os.path.join(root, "build", "m3-count")
    objdir = os.path.join(out, "obj")
    os.makedirs(objdir, exist_ok=True)
    cpu, cxx = image_flags(root)
    includes = []
    lib = os.path.join(root, "firmware", "lib")
    for d in sorted(os.listdir(lib)):
        if os.path.isdir(os.path.join(lib, d)):
            includes += ["-I", os.path.join(lib, d)]
    # a change of flags rebuilds everything
    stamp = os.path.join(out, "flags.stamp")
    key = " ".join(cxx + includes)
    if not os.path.exists(stamp) or open(stamp).read() != key:
        with open(stamp, "w") as f:
            f.write(key)
    jobs_list = []
    objs = []
    # scripts/m3_image.sh (make m3, part of make test) compiles the same
    # sources with the same flags under the same names: its objects are
    # taken as they are when nothing they depend on (nor the script) changed
    image_obj = os.path.join(root, "build", "m3", "obj")
    script = os.path.join(root, "scripts", "m3_image.sh")
    for src in _sources(root):
        rel = os.path.relpath(src, root).replace(os.sep, "_")
        obj = os.path.join(objdir, rel + ".o")
        theirs = os.path.join(image_obj, rel + ".o")
        if _stale(obj, obj[:-2] + ".d", stamp) and not _stale(theirs, theirs[:-2] + ".d", script):
            obj = theirs
        objs.append(obj)
        if obj != theirs and _stale(obj, obj[:-2] + ".d", stamp):
            # the bench's own code stays out of link-time optimisation: the host
            # reads its variables (bench_now_lo, ...) by name
            flags = [w for w in cxx if not _is_lto(w)] if os.sep + "m3_bench" + os.sep in src else cxx
            jobs_list.append(["arm-none-eabi-g++"] + flags + includes + ["-MD", "-MF", obj[:-2] + ".d", "-c", src,
                                                                       "-o", obj])

    def compile_one(cmd):
        p = subprocess.run(cmd, capture_output=True, text=True)
        return cmd, p

    if jobs_list and log:
        log("m3 bench image: compiling %d of %d sources" % (len(jobs_list), len(objs)))
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
        for cmd, p in ex.map(compile_one, jobs_list):
            if p.returncode != 0:
                raise M3Error("compiling %s:\n%s" % (cmd[-3], (p.stdout + p.stderr)[-3000:]))
    elf = os.path.join(out, "perseus-m3-bench.elf")
    ld = os.path.join(root, "tests_native", "m3_bench", "bench.ld")
    if not os.path.exists(elf) or any(os.path.getmtime(o) > os.path.getmtime(elf) for o in objs + [ld]):
        lto = ["-O2", "-flto=auto"] if any(_is_lto(w) for w in cxx) else []
        cmd = (["arm-none-eabi-g++"] + cpu + lto + ["--specs=nano.specs", "--specs=nosys.specs", "-Wl,--gc-sections",
                                               "-T", ld, "-Wl,-Map=" + elf[:-4] + ".map"] + objs + ["-lm", "-o", elf])
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise M3Error("linking the bench image:\n%s" % (p.stdout + p.stderr)[-3000:])
    return elf


# --- the image: symbols and instructions -----------------------------------------

COND = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al")
LOADS = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrex", "ldrexb", "ldrexh", "ldrt", "ldrbt", "ldrht"}
STORES = {"str", "strb", "strh", "strex", "strexb", "strexh", "strt", "strbt", "strht"}
MULTI = {"ldm", "ldmia", "ldmfd", "ldmdb", "pop", "stm", "stmia", "stmea", "stmdb", "stmfd", "push"}
KNOWN = (LOADS | STORES | MULTI | {"ldrd", "strd", "mul", "muls", "mla", "mls", "umull", "smull", "umlal", "smlal",
                                    "udiv", "sdiv", "b", "bl", "blx", "bx", "cbz", "cbnz", "tbb", "tbh", "nop"})


def _base(mn):
    """Mnemonic without width qualifier and condition (IT blocks, conditional branches)."""
    mn = mn.lower().split(".")[0]
    if mn in KNOWN or mn.startswith("it"):
        return mn
    if len(mn) > 2 and mn[-2:] in COND and mn[:-2] in KNOWN:
        return mn[:-2]
    return mn


def _reglist_count(ops):
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1
    n = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"r(\d+)\s*-\s*r(\d+)$", part)
        n += int(r.group(2)) - int(r.group(1)) + 1 if r else 1
    return n


def instr_cost(mn, ops, after_mem):
    """(low, high) cycles of one instruction at zero wait states (Cortex-M3
    TRM, table 3-1), the refill of a taken branch not included. after_mem:
    the previous instruction was a load or store (a load then pipelines)."""
    b = _base(mn)
    if b in LOADS:
        return (1 if after_mem else 2, 2)
    if b in STORES:
        return (1, 2)
    if b in ("ldrd", "strd"):
        return (3, 3)
    if b in MULTI:
        n = 1 + _reglist_count(ops)
        return (n, n)
    if b in ("mla", "mls"):
        return (2, 2)
    if b in ("umull", "smull"):
        return (3, 5)
    if b in ("umlal", "smlal"):
        return (4, 7)
    if b in ("udiv", "sdiv"):
        return (2, 12)
    if b in ("tbb", "tbh"):
        return (2, 2)
    if b.startswith("it") and len(b) <= 5 and set(b[2:]) <= {"t", "e"}:
        return (0, 1)   # folded into the instruction before, or one cycle
    return (1, 1)


REGS = {"r%d" % i: i for i in range(16)}
REGS.update({"sb": 9, "sl": 10, "fp": 11, "ip": 12, "sp": 13, "lr": 14, "pc": 15})
COND_CODE = {"eq": 0, "ne": 1, "cs": 2, "hs": 2, "cc": 3, "lo": 3, "mi": 4, "pl": 5, "vs": 6, "vc": 7, "hi": 8,
             "ls": 9, "ge": 10, "lt": 11, "gt": 12, "le": 13, "al": 14}
LD_ABS, LD_REG = 1, 2  # a descriptor of 0: no read to count
NO_REG = 15     # as an index register: none (pc is never one)
_MEM_OPS = re.compile(r"\[(\w+)(?:,\s*#(-?\d+))?(?:,\s*(\w+)(?:,\s*lsl\s*#(\d+))?)?\](!?)(?:,\s*#(-?\d+))?")


def load_address(addr, mn, ops):
    """How a load's data address is formed, for counting reads from flash
    without a unicorn memory hook (unicorn 2.1's memory hooks corrupt the
    Thumb IT state, unicorn issue #2309): None if the instruction reads no
    memory or only the stack; else (kind, base, index, shift, imm, post,
    words, decrement, cond). kind LD_ABS: the address is imm (a literal pool
    or table at a fixed place); LD_REG: base register + imm (not if post)
    + (index << shift)."""
    b = _base(mn)
    m = mn.lower().split(".")[0]
    cond = COND_CODE[m[-2:]] if m != b and m[-2:] in COND_CODE else 14
    if b in LOADS or b in ("ldrd", "tbb", "tbh"):
        mm = _MEM_OPS.search(ops)
        if not mm:
            return None
        base = REGS.get(mm.group(1))
        imm = int(mm.group(2) or 0)
        index = REGS.get(mm.group(3), NO_REG) if mm.group(3) else NO_REG
        shift = int(mm.group(4) or 0)
        post = mm.group(6) is not None
        words = 2 if b == "ldrd" else 1
        if base is None or base == 13:
            return None
        if base == 15 and index == NO_REG:
            # literal: Align(PC, 4) + imm, with PC the instruction's address + 4
            return (LD_ABS, 0, NO_REG, 0, ((addr + 4) & ~3) + imm, False, words, False, cond)
        if post:
            imm = int(mm.group(6))
        return (LD_REG, base, index, shift, imm, post, words, False, cond)
    if b in ("ldm", "ldmia", "ldmfd", "ldmdb"):
        mm = re.match(r"\s*(\w+)!?\s*,", ops)
        base = REGS.get(mm.group(1)) if mm else None
        if base is None or base == 13:
            return None
        return (LD_REG, base, NO_REG, 0, 0, False, _reglist_count(ops), b == "ldmdb", cond)
    return None


def pack_load(d):
    """load_address()'s tuple as the (descriptor word, imm) pair m3hook.c reads."""
    kind, base, index, shift, imm, post, words, dec, cond = d
    return (kind | base << 2 | index << 6 | shift << 10 | cond << 12 | int(post) << 16 | words << 17
            | int(dec) << 22), imm


def is_mem(mn):
    b = _base(mn)
    return b in LOADS or b in STORES or b in ("ldrd", "strd") or b in MULTI


class Image(object):
    """The ELF: loadable segments, symbols, and each instruction from objdump."""

    def __init__(self, elf):
        from elftools.elf.elffile import ELFFile
        self.path = elf
        self.segments = []
        self.symbols = {}
        self.funcs = []
        with open(elf, "rb") as f:
            e = ELFFile(f)
            for seg in e.iter_segments():
                if seg["p_type"] == "PT_LOAD" and seg["p_filesz"]:
                    self.segments.append((seg["p_paddr"], seg.data()))
            symtab = e.get_section_by_name(".symtab")
            for s in symtab.iter_symbols():
                if not s.name:
                    continue
                self.symbols[s.name] = (s["st_value"], s["st_size"])
                if s["st_info"]["type"] == "STT_FUNC" and s["st_size"]:
                    self.funcs.append((s["st_value"] & ~1, s["st_size"], s.name))
        self.funcs.sort()
        self._starts = [f[0] for f in self.funcs]
        self.code = self._disassemble()

    def addr(self, name):
        if name not in self.symbols:
            raise M3Error("%s: no symbol %s" % (self.path, name))
        return self.symbols[name][0]

    def _disassemble(self):
        p = subprocess.run(["arm-none-eabi-objdump", "-d", self.path], capture_output=True, text=True)
        if p.returncode != 0:
            raise M3Error("objdump: %s" % p.stderr.strip())
        code = {}
        rx = re.compile(r"^\s*([0-9a-f]+):\s+((?:[0-9a-f]{4}\s?){1,2})\s+(\S+)\s*(.*)$")
        for line in p.stdout.splitlines():
            m = rx.match(line)
            if m:
                raw = m.group(2).split()
                code[int(m.group(1), 16)] = (m.group(3), m.group(4), 2 * len(raw))
        return code

    def function_at(self, addr):
        import bisect
        i = bisect.bisect_right(self._starts, addr) - 1
        if i >= 0:
            a, size, name = self.funcs[i]
            if a <= addr < a + size:
                return name
        return "?%08x" % addr


_IMAGES = {}


def image(elf):
    """Image(elf), kept while the file is unchanged (objdump of the image takes a while)."""
    key = (os.path.abspath(elf), os.path.getmtime(elf))
    if key not in _IMAGES:
        _IMAGES.clear()
        _IMAGES[key] = Image(elf)
    return _IMAGES[key]


def demangle(names):
    names = list(names)
    if not names:
        return {}
    try:
        p = subprocess.run(["arm-none-eabi-c++filt"], input="\n".join(names), capture_output=True, text=True,
                           timeout=60)
        out = p.stdout.splitlines()
        if len(out) == len(names):
            return dict(zip(names, out))
    except (OSError, subprocess.SubprocessError):
        pass
    return {n: n for n in names}


# --- one call's figures --------------------------------------------------------------

class Call(object):
    """One measured call: instructions, cycle bounds, taken branches, flash data reads, stack depth."""
    __slots__ = ("kind", "index", "phase", "instr", "lo", "sim", "hi", "taken", "flash_reads", "stack", "t_us",
                 "goals")

    def __init__(self, kind, index, phase, instr, lo, sim, hi, taken, flash_reads, stack, t_us, goals=0):
        self.goals = goals   # the chain's count of goal writes that moved a goal, at the call's end
        self.kind, self.index, self.phase = kind, index, phase
        self.instr, self.lo, self.sim, self.hi = instr, lo, sim, hi
        self.taken, self.flash_reads, self.stack, self.t_us = taken, flash_reads, stack, t_us

    @property
    def ms_hi(self):
        return self.hi * 1000.0 / M3_HZ

    @property
    def ms_sim(self):
        return self.sim * 1000.0 / M3_HZ

    @property
    def ms_lo(self):
        return self.lo * 1000.0 / M3_HZ


# --- the emulator ----------------------------------------------------------------------

class _Acc(object):
    """ctypes mirror of m3_acc in m3hook.c."""

    @staticmethod
    def make():
        import ctypes
        u64, u32, i32 = ctypes.c_uint64, ctypes.c_uint32, ctypes.c_int32

        class Acc(ctypes.Structure):
            _fields_ = [("instr", u64), ("lo", u64), ("hi", u64), ("sim", u64), ("taken", u64),
                        ("code_miss", u64), ("flash_reads", u64), ("data_miss", u64), ("end", u32),
                        ("cur_line", u32), ("data_line", u32), ("on", i32), ("profile_on", i32),
                        ("flash_base", u32), ("flash_size", u32)]
        return Acc


def build_hook(out=None):
    """Compiles m3hook.c into a shared object (the host's C compiler)."""
    out = out or os.path.join(ROOT, "build", "m3-count")
    os.makedirs(out, exist_ok=True)
    src = os.path.join(HERE, "m3hook.c")
    so = os.path.join(out, "m3hook.so")
    if not os.path.exists(so) or os.path.getmtime(so) < os.path.getmtime(src):
        cc = os.environ.get("CC", "cc")
        p = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", so + ".tmp", src], capture_output=True, text=True)
        if p.returncode != 0:
            raise M3Error("compiling %s: %s" % (src, (p.stdout + p.stderr)[-2000:]))
        os.replace(so + ".tmp", so)
    return so


FIELDS = ("instr", "lo", "hi", "sim", "taken", "code_miss", "flash_reads", "data_miss")


def cycle_bounds(d):
    """(low, buffer model, high) cycles of a stretch of execution from its
    counts d (FIELDS: m3hook.c's sums, branch refills and wait states not in
    them). Per taken branch the Cortex-M3 TRM's pipeline refill P: 1 (low),
    2 (buffer model), 3 (high); the high bound adds the FWS wait states of
    the target's flash line to each taken branch and to each data read from
    flash, the buffer model only to those that miss the buffers."""
    lo = d["lo"] + d["taken"] * 1
    sim = d["sim"] + d["taken"] * 2 + (d["code_miss"] + d["data_miss"]) * FWS
    hi = d["hi"] + d["taken"] * (3 + FWS) + d["flash_reads"] * FWS
    return lo, sim, hi


class Counting(object):
    """m3hook.c's counting hooks on a unicorn instance: the cost tables of the
    image's instructions (instr_cost, load_address), the block and code hooks
    (count=False: none), the accumulator acc (m3_acc) and the profile."""

    def __init__(self, mu, img, hook_so, count=True):
        import ctypes
        import unicorn as uc
        from unicorn import arm_const as arm
        from unicorn.unicorn_py3 import unicorn as ucpy
        # the cost tables, one entry per halfword of flash
        n = FLASH_SIZE // 2
        tabs = [(ctypes.c_uint8 * n)() for _ in range(5)]
        t_len, t_lo_n, t_lo_m, t_hi, t_mem = tabs
        t_ld, t_ld_imm = (ctypes.c_uint32 * n)(), (ctypes.c_int32 * n)()
        for a, (mn, ops, ln) in img.code.items():
            if not FLASH_BASE <= a < FLASH_BASE + FLASH_SIZE:
                continue
            i = (a - FLASH_BASE) >> 1
            t_len[i] = ln
            t_lo_n[i], t_hi[i] = instr_cost(mn, ops, False)
            t_lo_m[i] = instr_cost(mn, ops, True)[0]
            t_mem[i] = 1 if is_mem(mn) else 0
            ld = load_address(a, mn, ops)
            if ld:
                t_ld[i], t_ld_imm[i] = pack_load(ld)
        self.prof = (ctypes.c_uint64 * n)()
        self._tabs = tabs + [t_ld, t_ld_imm]   # kept alive: m3hook.c reads them
        lib = ctypes.CDLL(hook_so)
        self.lib = lib
        lib.m3_acc_ptr.restype = ctypes.c_void_p
        lib.m3_setup.argtypes = [ctypes.c_uint32, ctypes.c_uint32] + [ctypes.c_void_p] * 6 + [ctypes.c_uint32]
        lib.m3_setup(FLASH_BASE, FLASH_SIZE, *([ctypes.addressof(t) for t in tabs] + [ctypes.addressof(self.prof)]
                                               + [FLASH_ACCESS]))
        self.acc = _Acc.make().from_address(lib.m3_acc_ptr())
        reg_ids = (ctypes.c_int32 * 17)(*([getattr(arm, "UC_ARM_REG_R%d" % r) for r in range(16)]
                                          + [arm.UC_ARM_REG_XPSR]))
        self._reg_ids = reg_ids
        lib.m3_setup_loads.argtypes = [ctypes.c_void_p] * 4
        lib.m3_setup_loads(ctypes.cast(ucpy.uclib.uc_reg_read, ctypes.c_void_p), ctypes.addressof(reg_ids),
                           ctypes.addressof(t_ld), ctypes.addressof(t_ld_imm))
        self._hooks = []
        # no UC_HOOK_MEM_READ: unicorn 2.1's memory hooks break Thumb IT blocks (see load_address)
        hooks = [(uc.UC_HOOK_BLOCK, lib.m3_on_block, 1, 0),
                 (uc.UC_HOOK_CODE, lib.m3_on_code, FLASH_BASE, FLASH_BASE + FLASH_SIZE - 1)] if count else []
        for kind, fn, begin, end in hooks:
            h = ctypes.c_size_t()
            err = ucpy.uclib.uc_hook_add(mu._uch, ctypes.byref(h), kind, ctypes.cast(fn, ctypes.c_void_p),
                                         None, ctypes.c_uint64(begin), ctypes.c_uint64(end))
            if err != 0:
                raise M3Error("uc_hook_add(%d) failed: %d" % (kind, err))
            self._hooks.append(h)

    def snap(self):
        return [getattr(self.acc, f) for f in FIELDS]


def count_stretch(elf, start, end, regs=None, hook_so=None):
    """Runs the image from symbol start until the address of symbol end, counting
    as a measured call is counted: {FIELDS..., "lo", "sim", "hi"} with the bounds
    of cycle_bounds (the cost model on a known instruction sequence: its test)."""
    import unicorn as uc
    from unicorn import arm_const as arm
    img = Image(elf)
    mu = uc.Uc(uc.UC_ARCH_ARM, uc.UC_MODE_THUMB | uc.UC_MODE_MCLASS)
    try:
        mu.ctl_set_cpu_model(arm.UC_CPU_ARM_CORTEX_M3)
    except (AttributeError, uc.UcError):
        pass
    mu.mem_map(FLASH_BASE, FLASH_SIZE, uc.UC_PROT_READ | uc.UC_PROT_EXEC)
    mu.mem_map(RAM_BASE, RAM_SIZE, uc.UC_PROT_ALL)
    for addr, data in img.segments:
        mu.mem_write(addr, data)
    mu.reg_write(arm.UC_ARM_REG_SP, RAM_BASE + RAM_SIZE)
    for r, v in (regs or {}).items():
        mu.reg_write(getattr(arm, "UC_ARM_REG_" + r.upper()), v)
    c = Counting(mu, img, hook_so or build_hook(os.path.dirname(elf)))
    a0, a1 = img.addr(start) & ~1, img.addr(end) & ~1
    c.acc.end = a0          # entering the stretch is not a taken branch
    c.acc.cur_line = a0 >> 4
    c.acc.on = 1
    mu.emu_start(a0 | 1, a1)
    c.acc.on = 0
    d = dict(zip(FIELDS, c.snap()))
    d["lo"], d["sim"], d["hi"] = cycle_bounds(d)
    return d


class Bench(object):
    """The benchmark image under unicorn, driven through its console."""

    def __init__(self, elf, servo_firmware=52, cfg=None, log=None, hook_so=None, count=True):
        import unicorn as uc
        from unicorn import arm_const
        self.uc_mod, self.arm = uc, arm_const
        self.img = image(elf)
        self.log = log or (lambda msg: None)
        # torque_check = warn: the bench's swing is a timing workload, not a torque-checked maneuver
        self.cfg = cfg or "bus_baud = 3000000\ncontrol_hz = 1000\nids = 1, 2, 3, 4\ntorque_check = warn\n"
        self.servo_firmware = servo_firmware
        self.calls = []
        self.profile_kind = None  # calls of this kind feed the per-function profile, once profile_on
        self.profile_index = None  # ... or only the call of this kind with this index
        self.profile_on = False
        self.phase = ""
        self.out_text = ""        # everything the console printed
        self._stop = False
        self._driver = None
        self._setup(hook_so or build_hook(os.path.dirname(elf)), count)

    # mapping, loading, hooks
    def _setup(self, hook_so, count):
        """count=False: only the marker, no counting hooks (to check they change nothing the firmware does)."""
        uc, arm = self.uc_mod, self.arm
        mu = uc.Uc(uc.UC_ARCH_ARM, uc.UC_MODE_THUMB | uc.UC_MODE_MCLASS)
        try:
            mu.ctl_set_cpu_model(arm.UC_CPU_ARM_CORTEX_M3)
        except (AttributeError, uc.UcError):
            pass
        self.mu = mu
        mu.mem_map(FLASH_BASE, FLASH_SIZE, uc.UC_PROT_READ | uc.UC_PROT_EXEC)
        mu.mem_map(RAM_BASE, RAM_SIZE, uc.UC_PROT_ALL)
        ext_end = max(a + s for a, s in self.img.symbols.values() if EXT_BASE <= a < EXT_BASE + 0x10000000)
        self.ext_size = (ext_end - EXT_BASE + 0xFFFF) & ~0xFFFF
        mu.mem_map(EXT_BASE, self.ext_size, uc.UC_PROT_READ | uc.UC_PROT_WRITE)
        for addr, data in self.img.segments:
            mu.mem_write(addr, data)
        # the host's side of the mailbox, before the first instruction
        cfg = self.cfg.encode() + b"\0"
        if len(cfg) > self.img.symbols["bench_cfg"][1]:
            raise M3Error("configuration text too long for bench_cfg")
        mu.mem_write(self.img.addr("bench_cfg"), cfg)
        self._w32("bench_servo_firmware", self.servo_firmware)
        self.ebss = (self.img.addr("_ebss") + 3) & ~3
        self.stack_top = self.img.addr("__StackTop")
        mu.mem_write(self.ebss, bytes([PAINT]) * (self.stack_top - self.ebss))
        self.pc0 = self._r32_addr(FLASH_BASE + 4)
        mu.reg_write(arm.UC_ARM_REG_SP, self._r32_addr(FLASH_BASE))

        self._counting = Counting(mu, self.img, hook_so, count)
        self.acc, self._prof = self._counting.acc, self._counting.prof
        mark = self.img.addr("bench_mark") & ~1
        mu.hook_add(uc.UC_HOOK_CODE, self._on_mark, begin=mark, end=mark)
        self._begin = None
        self._counts = {"cycle": 0, "loop": 0, "setup": 0}

    def _w32(self, name, v):
        self.mu.mem_write(self.img.addr(name), int(v).to_bytes(4, "little"))

    def _r32(self, name):
        return self._r32_addr(self.img.addr(name))

    def _r32_addr(self, a):
        return int.from_bytes(bytes(self.mu.mem_read(a, 4)), "little")

    def _snap(self):
        return self._counting.snap()

    # stack painting
    def _dirty_below(self, sp):
        """Lowest address below sp that is no longer paint, repainted; sp if none."""
        data = bytes(self.mu.mem_read(self.ebss, sp - self.ebss))
        clean = len(data) - len(data.lstrip(bytes([PAINT])))
        low = (self.ebss + clean) & ~3
        if low < sp:
            self.mu.mem_write(low, bytes([PAINT]) * (sp - low))
        return low

    def _on_mark(self, mu, addr, size, _):
        what = mu.reg_read(self.arm.UC_ARM_REG_R0)
        sp = mu.reg_read(self.arm.UC_ARM_REG_SP)
        begin_kind = {MARK_SETUP_BEGIN: "setup", MARK_CYCLE_BEGIN: "cycle", MARK_LOOP_BEGIN: "loop"}.get(what)
        if begin_kind:
            self._dirty_below(sp)   # what the fakes left below us is not this call's
            self._begin = (self._snap(), sp)
            if self.profile_index is not None:
                on = begin_kind == self.profile_kind and self._counts[begin_kind] == self.profile_index
            else:
                on = self.profile_on and begin_kind == self.profile_kind
            self.acc.profile_on = 1 if on else 0
            self.acc.on = 1
            return
        self.acc.on = 0
        kind = {MARK_SETUP_END: "setup", MARK_CYCLE_END: "cycle", MARK_LOOP_END: "loop"}.get(what)
        if kind is None or self._begin is None:
            raise M3Error("unexpected bench_mark(%d)" % what)
        a0, sp_begin = self._begin
        self._begin = None
        d = dict(zip(FIELDS, [x - y for x, y in zip(self._snap(), a0)]))
        lo, sim, hi = cycle_bounds(d)
        depth = sp_begin - self._dirty_below(sp_begin)
        idx = self._counts[kind]
        self._counts[kind] += 1
        self.calls.append(Call(kind, idx, self.phase, d["instr"], lo, sim, hi, d["taken"], d["flash_reads"], depth,
                               self._r32("bench_now_lo"), self._r32("bench_goal_changes")))
        if kind == "loop" or kind == "setup":
            self._console()
            if self._driver is not None and self._driver(self) is False:
                self._stop = True
        if self._stop:
            mu.emu_stop()

    # the console
    def _console(self):
        n = self._r32("bench_out_len")
        if n:
            self.out_text += bytes(self.mu.mem_read(self.img.addr("bench_out"), n)).decode("latin-1")
            self._w32("bench_out_len", 0)

    def type(self, data):
        """Bytes for the console (the firmware reads them 64 at a time)."""
        if isinstance(data, str):
            data = data.encode()
        used = self._r32("bench_in_len")
        cap = self.img.symbols["bench_in"][1]
        if used + len(data) > cap:
            raise M3Error("console input over %d bytes" % cap)
        self.mu.mem_write(self.img.addr("bench_in") + used, data)
        self._w32("bench_in_len", used + len(data))

    def counter(self, name):
        return self._r32("bench_" + name)

    def run(self, driver):
        """Runs until driver(self) returns False at a loop end."""
        self._driver = driver
        self._stop = False
        t0 = time.monotonic()
        try:
            self.mu.emu_start(self.pc0 | 1, 0xFFFFFFFF)
        except self.uc_mod.UcError as e:
            pc = self.mu.reg_read(self.arm.UC_ARM_REG_PC)
            raise M3Error("emulation stopped: %s at pc=0x%08x (%s); console:\n%s" % (
                e, pc, self.img.function_at(pc), self.out_text[-2000:]))
        if not self._stop:
            raise M3Error("emulation ended before the driver was done; console:\n%s" % self.out_text[-2000:])
        return time.monotonic() - t0

    def function_profile(self):
        """[(instructions, function)] of the profiled calls, largest first (exclusive: each
        block's instructions go to the function it starts in)."""
        per = {}
        prof = self._prof
        for i in range(len(prof)):
            v = prof[i]
            if v:
                f = self.img.function_at(FLASH_BASE + 2 * i)
                per[f] = per.get(f, 0) + v
        names = demangle(per.keys())
        return sorted(((v, names.get(k, k)) for k, v in per.items()), reverse=True)


# --- what the host sends --------------------------------------------------------------

def swing_ptrj(n, step_ms, name, period_ms=2000, ramp_ms=2000, amp=(550, 450)):
    """PTRJ text: n waypoints step_ms apart. R0 and R1 swing 550 and 450
    counts in quadrature (sine and cosine of one period), so at every
    instant one of them moves at 1090 counts/s or more and the goals change
    every control cycle at 1 kHz; R2 and the gripper swing more slowly. The
    swing's amplitude ramps up over the first ramp_ms and down over the
    last, so the arm starts and ends at rest where the fake arm rests. The
    firmware's own checks pass it (PCHIP through 100 ms waypoints stays
    under 2389 counts/s and 20000 counts/s^2; finer steps of rounded counts
    would not)."""
    import math
    end = (n - 1) * step_ms
    lines = ["PTRJ 1", "# m3 bench trajectory (host_tools/perseus/m3emu.py)", "name " + name,
             "actuators 1 2 3 4", "units ms count", "waypoints %d" % n]
    for k in range(n):
        t = k * step_ms
        r = min(1.0, t / float(ramp_ms), (end - t) / float(ramp_ms))
        a = 0.5 * (1 - math.cos(math.pi * max(0.0, r)))
        w = 2 * math.pi * t / period_ms
        lines.append("%d %d %d %d %d" % (t, round(2048 + amp[0] * a * math.sin(w)), round(2048 + amp[1] * a * math.cos(w)),
                                         round(2048 - 100 * a * (1 - math.cos(w / 2))),
                                         round(1 + 100 * a * (1 - math.cos(w / 3)))))
    lines.append("end")
    return ("\n".join(lines) + "\n").encode()


def put_line(name, data):
    return "put %s %d %08x\n" % (name, len(data), zlib.crc32(data) & 0xFFFFFFFF)


class Script(object):
    """A driver: steps (text to wait for in the console output, then what to
    type and which phase the calls after it belong to), then a number of
    control cycles to run in the last phase. Fails on `error` or `run failed`."""

    def __init__(self, steps, tail_cycles, tail_phase, timeout_loops, stop_at_end=False):
        self.steps = list(steps)
        self.tail_cycles = tail_cycles
        self.tail_phase = tail_phase
        self.timeout_loops = timeout_loops
        self.stop_at_end = stop_at_end
        self.seen = 0
        self.loops = 0
        self.tail_left = None
        self.failure = None
        self.since = 0

    def _due(self, wait, text):
        """A step's wait is text to see in the output, or a number of loop() calls after the last step."""
        if isinstance(wait, int):
            return self.since >= wait
        return wait in text[self.seen:]

    def __call__(self, b):
        self.loops += 1
        self.since += 1
        text = b.out_text
        bad = re.search(r"^(error .*|\* run failed.*|\* chain failed.*)$", text[self.seen:], re.M)
        if bad:
            self.failure = bad.group(1)
            return False
        while self.steps and self._due(self.steps[0][0], text):
            wait, send, phase, profile = self.steps.pop(0)
            if isinstance(wait, int):
                self.since = 0
            else:
                self.seen = text.index(wait, self.seen) + len(wait)
            self.since = 0
            if send:
                b.type(send)
            b.phase = phase
            b.profile_on = profile
        if not self.steps:
            if self.tail_left is None:
                self.tail_left = self.tail_cycles
            self.tail_left -= 1
            if self.tail_left <= 0:
                return False
        if self.loops > self.timeout_loops:
            self.failure = "waiting for %r: not seen in %d loop() calls" % (
                self.steps[0][0] if self.steps else "the end", self.loops)
            return False
        return True


# --- the scenarios -------------------------------------------------------------------

def summary(calls):
    if not calls:
        return None
    worst = max(calls, key=lambda c: c.hi)
    n = float(len(calls))
    return {"n": len(calls),
            "instr_mean": sum(c.instr for c in calls) / n,
            "instr_max": max(c.instr for c in calls),
            "lo_mean": sum(c.lo for c in calls) / n,
            "sim_mean": sum(c.sim for c in calls) / n,
            "hi_mean": sum(c.hi for c in calls) / n,
            "worst_sim": max(calls, key=lambda c: c.sim),
            "worst": worst,
            "stack_max": max(c.stack for c in calls)}


def measure_cycles(elf, cycles=2000, servo_firmware=52, log=None, profile=True, profile_index=None, warmup=2200,
                   count=True):
    """A smooth run at 1 kHz, goals moving every cycle: `cycles` control
    cycles counted once the approach is over. Returns (bench, script).
    profile_index: profile only that control cycle (the emulation is
    deterministic: a second run can look inside the first one's worst).
    warmup: loop() calls between the approach and the window (the swing's
    amplitude ramps up over the first 2 s; a shorter warm-up counts part of it).
    count=False: the same run with no counting hooks."""
    b = Bench(elf, servo_firmware=servo_firmware, log=log, count=count)
    b.profile_kind = "cycle"
    b.profile_index = profile_index
    # long enough that the run is still on after the window
    # the ramp-up, 0.2 s of full swing before the window, the window, 0.5 s, the ramp-down
    step = 100
    dur_ms = (2000 + 200 + cycles + 500 + 2000 + step - 1) // step * step
    traj = swing_ptrj(dur_ms // step + 1, step, "CYC")
    steps = [("* chain ok bring-up", put_line("CYC", traj).encode() + traj, "upload", False),
             ("ok stored CYC", "run CYC smooth\n", "run-start", False),
             ("* run approached", "", "warm-up", False),
             (warmup, "", "smooth", profile)]
    s = Script(steps, cycles, "smooth", timeout_loops=60000)
    b.run(s)
    if s.failure:
        raise M3Error("the firmware refused: %s; console:\n%s" % (s.failure, b.out_text[-1500:]))
    return b, s


def measure_upload(elf, waypoints=1024, step_ms=100, run_s=1.0, servo_firmware=52, log=None):
    """The largest file through the console: `put`, its data, the commit,
    `run` of it for run_s past its start, `stop`, 0.2 s more. Every loop()
    call counted; the phase of a call is the step whose text it followed
    (the commit runs in the loop() call that takes the last data byte)."""
    b = Bench(elf, servo_firmware=servo_firmware, log=log)
    data = swing_ptrj(waypoints, step_ms, "BIG")
    steps = [("* chain ok bring-up", put_line("BIG", data), "put", False),
             ("ok ready BIG", data, "upload+commit", False),
             ("ok stored BIG", "run BIG smooth\n", "run", False),
             ("* run started", "", "running", False),
             (int(run_s * 1000), "stop\n", "stop", False)]
    s = Script(steps, 200, "stop", timeout_loops=120000)
    b.run(s)
    if s.failure:
        raise M3Error("the firmware refused: %s; console:\n%s" % (s.failure, b.out_text[-1500:]))
    return b, s, len(data)


def cycle_figures(b):
    """Figures of the counted control cycles (phase 'smooth')."""
    calls = [c for c in b.calls if c.kind == "cycle" and c.phase == "smooth"]
    sm = summary(calls)
    if sm is None:
        raise M3Error("no control cycle was counted")
    loops = [c for c in b.calls if c.kind == "loop"]
    # the servos see a cycle's goals after its end (between the calls): the
    # window's moves are those seen from its first cycle's end to the loop after its last
    first, last = b.calls.index(calls[0]), b.calls.index(calls[-1])
    sm["goal_changes"] = b.calls[min(last + 1, len(b.calls) - 1)].goals - b.calls[max(first - 1, 0)].goals
    sm["sync_writes"] = b.counter("sync_writes")
    sm["reads"] = b.counter("sync_reads") + b.counter("fast_sync_reads")
    sm["fast_reads"] = b.counter("fast_sync_reads")
    sm["cpi_lo"] = sum(c.lo for c in calls) / float(sum(c.instr for c in calls))
    sm["cpi_hi"] = sum(c.hi for c in calls) / float(sum(c.instr for c in calls))
    sm["cpi_sim"] = sum(c.sim for c in calls) / float(sum(c.instr for c in calls))
    sm["loop_stack_max"] = max(c.stack for c in loops) if loops else 0
    return sm


def report_lines(cyc, prof, up=None, top=10):
    """Human-readable lines of the figures (prof: the whole profile, top functions shown)."""
    out = []
    if cyc:
        out += _cycle_lines(cyc, prof, top)
    if up:
        out += _upload_lines(up)
    return out


def _cycle_lines(cyc, prof, top):
    w = cyc["worst"]
    out = ["control_cycle: %d cycles counted (phase smooth), %s read" % (
               cyc["n"], "Fast Sync Read" if cyc["fast_reads"] else "Sync Read"),
           "  Thumb-2 instructions: mean %.0f, worst %d" % (cyc["instr_mean"], cyc["instr_max"]),
           "  M3 cycles low / buffer model / high: mean %.0f / %.0f / %.0f" % (
               cyc["lo_mean"], cyc["sim_mean"], cyc["hi_mean"]),
           "  worst cycle (#%d): %d instructions, %d / %d / %d cycles, %d taken branches, %d flash data reads" % (
               w.index, w.instr, w.lo, w.sim, w.hi, w.taken, w.flash_reads),
           "  CPI %.2f / %.2f / %.2f; worst share of 84 MHz at 1 kHz %.1f / %.1f / %.1f %% (budget %d cycles)" % (
               cyc["cpi_lo"], cyc["cpi_sim"], cyc["cpi_hi"], w.lo * 1e5 / M3_HZ, w.sim * 1e5 / M3_HZ,
               w.hi * 1e5 / M3_HZ, CYCLE_BUDGET),
           "  stack high-water: control_cycle %d B, loop() %d B in that run" % (cyc["stack_max"],
                                                                               cyc["loop_stack_max"]),
           "  chain: %d goal writes and %d reads in all; goals moved in %d of the %d cycles counted" % (
               cyc["sync_writes"], cyc["reads"], cyc["goal_changes"], cyc["n"])]
    if prof:
        total = float(sum(v for v, _ in prof)) or 1.0
        out.append("  per-function profile (instructions per cycle, exclusive):")
        for v, name in prof[:top]:
            out.append("    %7.0f  %4.1f %%  %s" % (v / float(cyc["n"]), 100.0 * v / total, name[:100]))
    return out


def _upload_lines(up):
    out = []
    if up:
        out.append("upload of %d waypoints (%d B), commit, run, stop: %d loop() calls" % (
            up["waypoints"], up["bytes"], up["loops"]))
        for ph, c in up["longest_by_phase"]:
            out.append("  longest loop() in %-14s %10d instructions, %.2f / %.2f / %.2f ms (call #%d)" % (
                ph + ":", c.instr, c.ms_lo, c.ms_sim, c.ms_hi, c.index))
        out.append("  stack high-water: loop() %d B, control_cycle %d B during it" % (
            up["loop_stack"], up["cycle_stack"]))
    return out


def upload_figures(b, nbytes, waypoints):
    loops = [c for c in b.calls if c.kind == "loop"]
    cycles = [c for c in b.calls if c.kind == "cycle"]
    by = {}
    for c in loops:
        if c.phase and (c.phase not in by or c.hi > by[c.phase].hi):
            by[c.phase] = c
    order = [p for p in ("put", "upload+commit", "run", "running", "stop") if p in by]
    worst = max(loops, key=lambda c: c.hi)
    setup = [c for c in b.calls if c.kind == "setup"]
    return {"waypoints": waypoints, "bytes": nbytes, "loops": len(loops),
            "longest_by_phase": [(p, by[p]) for p in order], "longest": worst,
            "loop_stack": max(c.stack for c in loops), "cycle_stack": max(c.stack for c in cycles),
            "setup_stack": max([c.stack for c in setup] or [0])}


# --- tools/bench.py's part "m3cpu" -------------------------------------------------

def bench_rows(Row, cycles=2000, waypoints=1024, log=None):
    """The bench table's rows: worst control cycle (Fast Sync Read and the
    Sync Read fall-back) and the longest loop() call against their targets,
    judged on the cost model's high bound; instructions and stack as info."""
    log = log or (lambda m: None)
    elf = build(log=log)
    rows = []
    stacks = {}
    for read, fw in (("fast sync read", 52), ("sync read", 44)):
        b, _ = measure_cycles(elf, cycles=cycles, servo_firmware=fw, log=log)
        c = cycle_figures(b)
        if read == "fast sync read" and not c["fast_reads"] or read == "sync read" and c["fast_reads"]:
            raise M3Error("the chain did not use the %s it was set up for" % read)
        if c["goal_changes"] < c["n"] * 0.95:
            raise M3Error("the goals moved in only %d of %d counted cycles" % (c["goal_changes"], c["n"]))
        w = c["worst"]
        prof = b.function_profile()[:3]
        rows.append(Row("control_cycle, %s: Thumb-2 instructions (ARM emulator)" % read, c["instr_mean"], "instr",
                        None, "info", "mean of %d smooth 1 kHz cycles, goals moving in %d; worst %d; top: %s" % (
                            c["n"], c["goal_changes"], c["instr_max"],
                            ", ".join("%s %.0f" % (n.split("(")[0], v / float(c["n"])) for v, n in prof)), "%.0f"))
        rows.append(Row("control_cycle, %s: worst M3 cycles" % read, w.hi, "cycles", CYCLE_BUDGET, "max",
                        "high bound (CPI %.2f); buffer model %d, low %d (CPI %.2f / %.2f); %d instructions, "
                        "%d taken branches, %d flash data reads" % (w.hi / float(w.instr), w.sim, w.lo,
                                                                    w.sim / float(w.instr), w.lo / float(w.instr),
                                                                    w.instr, w.taken, w.flash_reads), "%.0f"))
        rows.append(Row("control_cycle, %s: worst share of 84 MHz M3 @ 1 kHz" % read, w.hi * 1e5 / M3_HZ, "%", 10.0,
                        "max", "high bound; buffer model %.1f %%, low %.1f %%" % (w.sim * 1e5 / M3_HZ,
                                                                               w.lo * 1e5 / M3_HZ), "%.1f"))
        stacks[read] = (c["stack_max"], c["loop_stack_max"])
    b, _, nbytes = measure_upload(elf, waypoints=waypoints, log=log)
    up = upload_figures(b, nbytes, waypoints)
    w = up["longest"]
    rows.append(Row("longest loop() call, %d-waypoint upload/commit/run/stop" % waypoints, w.ms_hi, "ms",
                    LOOP_BUDGET_MS, "max", "high bound; in '%s': %d instructions, buffer model %.1f ms, low %.1f ms; "
                    "longest per step: %s" % (w.phase, w.instr, w.ms_sim, w.ms_lo, ", ".join(
                        "%s %.2f" % (p, c.ms_hi) for p, c in up["longest_by_phase"])), "%.2f"))
    cyc_stack = max(max(v[0] for v in stacks.values()), up["cycle_stack"])
    loop_stack = max(max(v[1] for v in stacks.values()), up["loop_stack"])
    rows.append(Row("stack high-water: control_cycle()", cyc_stack, "B", None, "info",
                    "painted stack, ARM emulator; smooth runs and the upload", "%d"))
    rows.append(Row("stack high-water: loop()", loop_stack, "B", None, "info",
                    "smooth runs and the %d-waypoint upload, commit, run; setup() %d B" % (waypoints,
                                                                                         up["setup_stack"]), "%d"))
    rows.append(Row("stack need: loop() + control interrupt", loop_stack + cyc_stack + 32, "B", None, "info",
                    "the interrupt's cycle on top of loop()'s deepest, plus its 32-byte exception frame "
                    "(the board layer's own frames not included)", "%d"))
    return rows
