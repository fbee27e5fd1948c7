"""The virtual Due: the Due image (scripts/due_build.py's ELF) executed from its reset vector
in an emulated SAM3X8E, on unicorn 2.1 (the project's pin), with a simulated clock.

Runs on the developer's PC. The run loop alternates emulation slices with peripheral time:
the clock (clock.py, a C block hook) advances by the executed instructions' cycles and ends a
slice at the next peripheral event (SysTick, a TC compare, a UART byte, the watchdog); between
slices the models advance to the clock and pending interrupts are entered (cortex.py). Memory
hooks exist only on the peripheral and system regions (unicorn MMIO), so RAM and flash run at
unicorn's full speed. A WFI ends the slice and the clock jumps to the next event.

    due = VirtualDue("build/due/perseus-due.elf")
    due.run(until=lambda d: b"perseus ready" in d.console_out, max_s=5.0)
"""
import bisect
import ctypes
import os
import struct
import threading
import time

import unicorn as uc
from unicorn import arm_const as A

from . import clock as clock_mod
from . import cortex
from . import cycle_kinds
from . import peripherals as P
from . import sdcard
from . import usart
from .clock import m3emu

FLASH_BASE, FLASH_SIZE = 0x00080000, 512 * 1024
RAM_BASE, RAM_SIZE = 0x20070000, 96 * 1024      # SRAM0 (64 KB, also at 0x20000000) + SRAM1
SRAM0_ALIAS = 0x20000000
PERIPH_BASE, PERIPH_SIZE = 0x40000000, 0x100000
SYS_BASE, SYS_SIZE = 0xE0000000, 0x100000
SLICE_CYCLES = 84000        # at most 1 ms of simulated time per slice (host I/O is polled between)
WFI = 0xBF30

EXC_NAMES = {15: "SysTick", 14: "PendSV", 11: "SVCall"}
TC5_EXC = 16 + 32          # the control timer's exception number
IRQ_NAMES = {8: "UART", 17: "USART0", 24: "SPI0", 32: "TC5", 40: "UOTGHS", 41: "TRNG"}


class DueFailure(Exception):
    """The run failed as the chip would (watchdog, reset, fault) or the model cannot go on."""


class VirtualDue(object):
    def __init__(self, elf, out_dir=None, seed=1, console_echo=None, chain=None, card=None, wifi=None,
                 profile_isr=False, bound="low"):
        self.elf = elf
        self.img = m3emu.image(elf)
        self.out_dir = out_dir or os.path.join(os.path.dirname(os.path.abspath(elf)), "virtual_due")
        mu = uc.Uc(uc.UC_ARCH_ARM, uc.UC_MODE_THUMB | uc.UC_MODE_MCLASS)
        mu.ctl_set_cpu_model(A.UC_CPU_ARM_CORTEX_M3)
        self.mu = mu
        # flash and RAM are host buffers mapped twice: at their address and at their alias
        self._flash = ctypes.create_string_buffer(b"\xff" * FLASH_SIZE, FLASH_SIZE)
        self._ram = ctypes.create_string_buffer(RAM_SIZE)
        mu.mem_map_ptr(FLASH_BASE, FLASH_SIZE, uc.UC_PROT_READ | uc.UC_PROT_EXEC, ctypes.addressof(self._flash))
        mu.mem_map_ptr(0, FLASH_SIZE, uc.UC_PROT_READ | uc.UC_PROT_EXEC, ctypes.addressof(self._flash))
        mu.mem_map_ptr(RAM_BASE, RAM_SIZE, uc.UC_PROT_ALL, ctypes.addressof(self._ram))
        mu.mem_map_ptr(SRAM0_ALIAS, 0x10000, uc.UC_PROT_ALL, ctypes.addressof(self._ram))
        for addr, data in self.img.segments:
            if FLASH_BASE <= addr < FLASH_BASE + FLASH_SIZE:
                ctypes.memmove(ctypes.addressof(self._flash) + addr - FLASH_BASE, data, len(data))
            else:
                raise DueFailure("segment at 0x%08x is not in flash" % addr)
        self.bound = bound        # the cost model's bound the clock counts (clock.py)
        self.clock = clock_mod.Clock(mu, self.img, FLASH_BASE, FLASH_SIZE, self.out_dir, bound)
        self.scs = cortex.Scs(self)
        self.console_out = bytearray()
        self._typed = bytearray()          # type()'s bytes, for the run loop's thread to deliver
        self._typed_lock = threading.Lock()
        self._run_thread = None            # the thread inside run(), None outside it
        self.console_echo = console_echo
        self.failure = None
        self.sleep_cycles = 0
        self.sleeps = 0
        self.slices = 0
        self.isr_open = {}        # exception -> clock at entry (innermost entry)
        self.isr_max = {}         # exception -> longest entry-to-exit, cycles
        self.isr_count = {}
        self.isr_max_since = {}   # the same, since mark() (e.g. after the chain's bring-up)
        self.kinds = cycle_kinds.CycleKinds()   # the control interrupt per cycle kind
        self._stop_reason = None
        self._in_run = False
        self.models = []
        self._bases = []
        self._add(P.Pmc(self, 0x400E0600))
        self._add(P.Eefc(self, 0x400E0A00))
        self._add(P.Eefc(self, 0x400E0C00))
        self.uart = self._add(P.Uart(self, 0x400E0800, self._console_tx))
        self.pio = {}
        for i, (name, base) in enumerate((("PIOA", 0x400E0E00), ("PIOB", 0x400E1000), ("PIOC", 0x400E1200),
                                          ("PIOD", 0x400E1400))):
            self.pio[name[-1]] = self._add(P.Pio(self, base, name))
        self.rstc = self._add(P.Rstc(self, 0x400E1A00))
        self.wdt = self._add(P.Wdt(self, 0x400E1A50))
        for i, base in enumerate((0x40080000, 0x40084000, 0x40088000)):
            self._add(P.Tc(self, base, i))
        self.trng = self._add(P.Trng(self, 0x400BC000, seed))
        self.spi = self._add(P.Spi(self, 0x40008000))
        self._add(P.Uotghs(self, 0x400AC000))
        self.usart = self._add(usart.Usart(self, 0x40098000, chain))
        # the WiFi shield's SD slot: chip select pin 4 = PC26, low = selected
        self.card = sdcard.SdCard(card) if card else None
        if self.card is not None:
            pioc = self.pio["C"]
            cs = 1 << 26
            self.spi.devices.append((lambda: (pioc.osr & cs) and not (pioc.odsr & cs), self.card.exchange))
        # the WiFi shield: chip select pin 10 = PC29, its handshake pin 7 = PC23 low = ready
        self.wifi = wifi
        self._wifi_at = 0
        if wifi is not None:
            wifi.clock = lambda: self.clock.c.cycles
            pioc = self.pio["C"]
            ss = 1 << 29
            pioc.inputs &= ~(1 << 23)
            self.spi.devices.append((lambda: (pioc.osr & ss) and not (pioc.odsr & ss), wifi.exchange))
        self._models_sorted()
        self.unknown = {}         # peripheral page -> accesses to a region no model covers
        mu.mmio_map(PERIPH_BASE, PERIPH_SIZE, self._pread, None, self._pwrite, None)
        mu.mmio_map(SYS_BASE, SYS_SIZE, self._sread, None, self._swrite, None)
        mu.hook_add(uc.UC_HOOK_INTR, self._on_intr)
        # loop() is inlined into the core's main(); its iterations are timed from one call of
        # serialEventRun() (which main() makes after every loop()) to the next, sleep excluded
        self.loop_max = 0
        self.loop_max_at = 0
        self.loop_max_where = {}   # function -> slices that ended in it, in the longest loop() call
        self._loop_hist = {}
        self.loop_calls = 0
        self._loop_mark = None
        # profile_isr: where each control interrupt's cycles go, per function (a Python block
        # hook: slow, for finding a long cycle, not for the figures' runs)
        self._profile = {} if profile_isr else None
        self._profile_at = 0
        if profile_isr:
            mu.hook_add(uc.UC_HOOK_BLOCK, self._on_profile_block)
        if "_Z14serialEventRunv" in self.img.symbols:
            a = self.img.addr("_Z14serialEventRunv") & ~1
            mu.hook_add(uc.UC_HOOK_CODE, self._on_loop_mark, begin=a, end=a)
        # reset: SP and PC from the vector table at 0 (flash, booted from flash)
        sp, pc = struct.unpack("<II", bytes(self._flash[0:8]))
        mu.reg_write(A.UC_ARM_REG_SP, sp)
        mu.reg_write(A.UC_ARM_REG_PC, pc)
        self.reset_pc = pc

    # --- wiring ---------------------------------------------------------------------
    def _add(self, model):
        self.models.append(model)
        return model

    def _models_sorted(self):
        self.models.sort(key=lambda m: m.base)
        self._bases = [m.base for m in self.models]

    def _model(self, addr):
        i = bisect.bisect_right(self._bases, addr) - 1
        if i >= 0:
            m = self.models[i]
            if addr < m.base + m.size:
                return m
        return None

    def _pread(self, mu, off, size, _):
        addr = PERIPH_BASE + off
        m = self._model(addr)
        if m is None:
            self.unknown[addr & ~0xFF] = self.unknown.get(addr & ~0xFF, 0) + 1
            return 0
        return m.read(addr - m.base, size) & ((1 << (8 * size)) - 1)

    def _pwrite(self, mu, off, size, value, _):
        addr = PERIPH_BASE + off
        m = self._model(addr)
        if m is None:
            self.unknown[addr & ~0xFF] = self.unknown.get(addr & ~0xFF, 0) + 1
            return
        m.write(addr - m.base, size, value)

    def _sread(self, mu, off, size, _):
        return self.scs.read(SYS_BASE + off, size) & ((1 << (8 * size)) - 1)

    def _swrite(self, mu, off, size, value, _):
        self.scs.write(SYS_BASE + off, size, value)

    # --- services for the models ----------------------------------------------------
    @property
    def now(self):
        return self.clock.c.cycles

    def awake_cycles(self):
        return self.clock.c.cycles - self.sleep_cycles

    def mem_read(self, addr, n):
        return bytes(self.mu.mem_read(addr, n))

    def mem_write(self, addr, data):
        self.mu.mem_write(addr, bytes(data))

    def reschedule(self):
        """Something changed the next event or the pending interrupts: end the slice."""
        if self._in_run:
            self._stop_reason = "reschedule"
            self.clock.arm(self.now)   # stop at the next block, after this instruction

    def fail(self, why):
        if self.failure is None:
            self.failure = why
        if self._in_run:
            self.clock.arm(self.now)

    def _console_tx(self, b):
        self.console_out.append(b)
        if self.console_echo:
            self.console_echo(b)

    def type(self, data):
        """Bytes typed on the console (the host link), delivered at the UART's byte rate. Safe
        from another thread than run()'s: they are handed over between slices (a UART feed from
        another thread re-armed the clock under a running slice: "stopped for no known reason")."""
        data = data.encode() if isinstance(data, str) else bytes(data)
        if self._run_thread in (None, threading.current_thread()):
            self.uart.feed(data)            # between slices already: at once, as before
            return
        with self._typed_lock:
            self._typed += data

    def _deliver_typed(self):
        if self._typed:
            with self._typed_lock:
                data, self._typed = bytes(self._typed), bytearray()
            self.uart.feed(data)

    def on_exception_entry(self, e):
        self.isr_open[e] = self.now
        self.isr_count[e] = self.isr_count.get(e, 0) + 1
        if e == TC5_EXC:
            self.kinds.enter(self.now)
            if self._profile is not None:
                self._profile, self._profile_at = {}, self.now

    def on_exception_return(self, e):
        t0 = self.isr_open.pop(e, None)
        if e == TC5_EXC:
            self.kinds.exit(self.now, self._profile)
        if t0 is not None:
            d = self.now - t0
            if d > self.isr_max.get(e, 0):
                self.isr_max[e] = d
            if d > self.isr_max_since.get(e, 0):
                self.isr_max_since[e] = d

    def _on_loop_mark(self, mu, addr, size, _):
        now, asleep = self.now, self.sleep_cycles
        if self._loop_mark is not None:
            d = (now - self._loop_mark[0]) - (asleep - self._loop_mark[1])
            if d > self.loop_max:
                self.loop_max = d
                self.loop_max_at = self._loop_mark[0]
                self.loop_max_where = self._loop_hist
            self.loop_calls += 1
        self._loop_hist = {}
        self._loop_mark = (now, asleep)

    def _on_profile_block(self, mu, addr, size, _):
        if TC5_EXC not in self.isr_open:
            return
        now = self.now
        f = self.img.function_at(addr)
        self._profile[f] = self._profile.get(f, 0) + now - self._profile_at
        self._profile_at = now

    def _on_intr(self, mu, intno, _):
        if intno == cortex.EXCP_EXCEPTION_EXIT:
            try:
                self.scs.exception_return(mu)
            except cortex.Fault as e:
                self.fail(str(e))
            self._stop_reason = "return"
            mu.emu_stop()
            return
        pc = mu.reg_read(A.UC_ARM_REG_PC)
        kinds = {1: "undefined instruction", 2: "SVC", 3: "prefetch abort", 4: "data abort", 7: "breakpoint"}
        self.fail("CPU exception %d (%s) at pc=0x%08x (%s)" % (intno, kinds.get(intno, "?"), pc,
                                                             self.img.function_at(pc)))
        mu.emu_stop()

    # --- running --------------------------------------------------------------------
    def _next_event(self):
        ev = [self.scs.next_event()] + [m.next_event() for m in self.models]
        ev = [e for e in ev if e is not None]
        return min(ev) if ev else None

    def _advance(self):
        now = self.now
        self.scs.advance(now)
        for m in self.models:
            m.advance(now)
        if self.wifi is not None and now - self._wifi_at >= 42000:   # every 0.5 ms
            self._wifi_at = now
            self.wifi.service()

    def _wakeable(self):
        """WFI wakes on any pending enabled interrupt, whatever PRIMASK says."""
        for e in self.scs.pending:
            if e < cortex.IRQ_BASE or (self.scs.enabled >> (e - cortex.IRQ_BASE)) & 1:
                return True
        return False

    def pc(self):
        return self.mu.reg_read(A.UC_ARM_REG_PC)

    def where(self):
        pc = self.pc()
        return "pc=0x%08x (%s)" % (pc, self.img.function_at(pc))

    def run(self, until=None, max_s=None, max_wall_s=None, poll=None):
        """Runs until until(self) is true (checked between slices), max_s of simulated time,
        max_wall_s of wall time, or a failure (raised as DueFailure). poll(self) runs between
        slices (host I/O). Returns the simulated seconds run."""
        t_end = None if max_s is None else self.now + int(max_s * clock_mod.MCK_HZ)
        w_end = None if max_wall_s is None else time.monotonic() + max_wall_s
        start = self.now
        self._run_thread = threading.current_thread()
        try:
            return self._run(until, t_end, w_end, start, poll)
        finally:
            self._run_thread = None

    def _run(self, until, t_end, w_end, start, poll):
        mu = self.mu
        while True:
            self._deliver_typed()
            self._advance()
            if self.failure:
                raise DueFailure("%s at %.6f s, %s" % (self.failure, self.now / clock_mod.MCK_HZ, self.where()))
            if until is not None and until(self):
                break
            if t_end is not None and self.now >= t_end:
                break
            if w_end is not None and time.monotonic() > w_end:
                break
            if poll is not None:
                poll(self)
            try:
                while self.scs.take_pending(mu):
                    pass
            except cortex.Fault as e:
                self.fail(str(e))
                continue
            now = self.now
            nxt = self._next_event()
            deadline = now + SLICE_CYCLES
            if nxt is not None and nxt < deadline:
                deadline = max(nxt, now + 1)
            if t_end is not None:
                deadline = min(deadline, max(t_end, now + 1))
            self.clock.arm(deadline)
            self._stop_reason = None
            self._in_run = True
            pc = mu.reg_read(A.UC_ARM_REG_PC)
            try:
                mu.emu_start(pc | 1, 0xFFFFFFFF)
            except uc.UcError as e:
                self._in_run = False
                pc = mu.reg_read(A.UC_ARM_REG_PC)
                self.fail("%s at pc=0x%08x (%s)" % (e, pc, self.img.function_at(pc)))
                continue
            self._in_run = False
            self.slices += 1
            f = self.img.function_at(mu.reg_read(A.UC_ARM_REG_PC))
            self._loop_hist[f] = self._loop_hist.get(f, 0) + 1
            if self.clock.c.hit or self._stop_reason == "return" or self.failure:
                continue
            pc = mu.reg_read(A.UC_ARM_REG_PC)
            if FLASH_BASE + 2 <= pc < FLASH_BASE + FLASH_SIZE and \
                    struct.unpack("<H", bytes(self._flash[pc - FLASH_BASE - 2:pc - FLASH_BASE]))[0] == WFI:
                self._advance()
                if self._wakeable():
                    continue
                nxt = self._next_event()
                if nxt is None:
                    self.fail("asleep (WFI) with nothing that could wake it")
                    continue
                if t_end is not None:
                    nxt = min(nxt, t_end)
                self.sleeps += 1
                if nxt > self.now:
                    self.sleep_cycles += nxt - self.now
                    self.clock.jump(nxt)
                continue
            self.fail("emulation stopped for no known reason")
        return (self.now - start) / clock_mod.MCK_HZ

    # --- figures --------------------------------------------------------------------
    def sim_s(self):
        return self.now / clock_mod.MCK_HZ

    def mark(self):
        """Start the isr_max_since figures afresh (a phase begins)."""
        self.isr_max_since = {}

    def isr_max_us(self, irq):
        return self.isr_max.get(cortex.IRQ_BASE + irq, 0) * 1e6 / clock_mod.MCK_HZ

    def symbol(self, name):
        return self.img.addr(name)

    def ram_high_water(self):
        """(stack, heap) bytes ever used above static RAM. RAM starts zeroed here; the heap
        grows up from _ebss, the stack down from the initial SP, and the longest run of bytes
        still zero between them is what neither ever reached."""
        ebss = (self.img.addr("_ebss") + 3) & ~3
        top = struct.unpack("<I", bytes(self._flash[0:4]))[0]
        data = bytes(self.mu.mem_read(ebss, top - ebss))
        best = (0, 0)
        i, n = 0, len(data)
        while i < n:
            if data[i] == 0:
                j = i
                while j < n and data[j] == 0:
                    j += 1
                if j - i > best[1] - best[0]:
                    best = (i, j)
                i = j
            else:
                i += 1
        return n - best[1], best[0]
