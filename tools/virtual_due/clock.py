"""The virtual Due's simulated clock: builds vdue_clock.c (the host's C compiler) and installs
it as unicorn's block hook, with the per-instruction cycle table of the image.

Runs on the developer's PC, inside the virtual Due's process. Cycles per instruction come
from host_tools/perseus/m3emu.py's Cortex-M3 cost model (TRM minimum at zero wait states), so
the bench and the virtual Due count alike; bound="high" takes the model's high bound instead
(TRM maximum, flash wait states on literal loads and taken branches, 5 cycles per 16-byte line
at the least), as the bench's verdicts do. Flash data reads through a register are not seen
by a block hook: the virtual Due's high bound leaves their wait states out."""
import ctypes
import os
import subprocess

from perseus import m3emu

HERE = os.path.dirname(os.path.abspath(__file__))

MCK_HZ = 84000000


class ClockError(Exception):
    """The clock hook could not be built or installed."""


class _Clock(ctypes.Structure):
    _fields_ = [("cycles", ctypes.c_uint64), ("instr", ctypes.c_uint64), ("blocks", ctypes.c_uint64),
                ("deadline", ctypes.c_uint64), ("hit", ctypes.c_int32), ("end", ctypes.c_uint32)]


def build_hook(out_dir):
    """vdue_clock.so in out_dir, rebuilt when the source is newer."""
    src = os.path.join(HERE, "vdue_clock.c")
    so = os.path.join(out_dir, "vdue_clock.so")
    os.makedirs(out_dir, exist_ok=True)
    if not os.path.exists(so) or os.path.getmtime(so) < os.path.getmtime(src):
        cc = os.environ.get("CC", "cc")
        p = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", so + ".tmp", src], capture_output=True, text=True)
        if p.returncode != 0:
            raise ClockError("building %s failed: %s" % (src, p.stderr.strip()))
        os.replace(so + ".tmp", so)
    return so


class Clock(object):
    """cycles / instr / blocks of the running image, and the deadline that ends a slice."""

    def __init__(self, mu, image, flash_base, flash_size, out_dir, bound="low"):
        from unicorn import UC_HOOK_BLOCK
        from unicorn.unicorn_py3 import unicorn as ucpy
        n = flash_size // 2
        self._len = (ctypes.c_uint8 * n)()
        self._cyc = (ctypes.c_uint8 * n)()
        for a, (mn, ops, ln) in image.code.items():
            if flash_base <= a < flash_base + flash_size:
                i = (a - flash_base) >> 1
                self._len[i] = ln
                lo, hi = m3emu.instr_cost(mn, ops, False)
                if bound == "high":   # a literal load reads flash: its wait states
                    hi += m3emu.FWS if "[pc" in ops else 0
                self._cyc[i] = max(1, min(255, hi if bound == "high" else lo))
        lib = ctypes.CDLL(build_hook(out_dir))
        self._lib = lib
        lib.vdue_clock_ptr.restype = ctypes.c_void_p
        lib.vdue_clock_setup.argtypes = [ctypes.c_uint32, ctypes.c_uint32, ctypes.c_void_p, ctypes.c_void_p,
                                         ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32]
        lib.vdue_clock_setup(flash_base, flash_size, ctypes.addressof(self._len), ctypes.addressof(self._cyc),
                             ctypes.cast(ucpy.uclib.uc_emu_stop, ctypes.c_void_p),
                             3 + m3emu.FWS if bound == "high" else 1, m3emu.FLASH_ACCESS if bound == "high" else 0)
        self.c = _Clock.from_address(lib.vdue_clock_ptr())
        h = ctypes.c_size_t()
        err = ucpy.uclib.uc_hook_add(mu._uch, ctypes.byref(h), UC_HOOK_BLOCK,
                                     ctypes.cast(lib.vdue_on_block, ctypes.c_void_p), None,
                                     ctypes.c_uint64(1), ctypes.c_uint64(0))
        if err != 0:
            raise ClockError("uc_hook_add(UC_HOOK_BLOCK) failed: %d" % err)
        self._hook = h

    @property
    def now(self):
        return self.c.cycles

    def jump(self, cycles):
        """Sleep (WFI): the clock moves to the next event without executing."""
        if cycles > self.c.cycles:
            self.c.cycles = cycles

    def arm(self, deadline):
        self.c.deadline = deadline
        self.c.hit = 0

    @staticmethod
    def us(cycles):
        return cycles * 1e6 / MCK_HZ
