"""The Cortex-M3 system parts unicorn does not model: the NVIC, the SCB, SysTick and the DWT
cycle counter (the System Control Space at 0xE000E000 and 0xE0001000), and exception entry and
return. Runs in the virtual Due's process, called from unicorn's MMIO and interrupt hooks and
from the machine's run loop between emulation slices.

Unicorn (QEMU's ARMv7-M without its NVIC device) executes MSR/MRS, CPSID/CPSIE and BASEPRI
itself but cannot take an interrupt; here an exception is entered by hand as the architecture
does it (the 8-word frame on MSP, 8-byte aligned, EXC_RETURN in LR, IPSR, the vector's PC), and
a return is the EXCP_EXCEPTION_EXIT interrupt QEMU raises when handler code branches to an
EXC_RETURN value, unstacked here."""
import struct

from unicorn import arm_const as A

SYSTICK_EXC = 15
PENDSV_EXC = 14
IRQ_BASE = 16
N_IRQ = 45                  # SAM3X8E: peripheral ids 0..44
EXC_RETURN_THREAD_MSP = 0xFFFFFFF9
IT_BITS = (3 << 25) | (0x3F << 10)   # xPSR's IT/ICI state (EPSR)
EXC_RETURN_HANDLER = 0xFFFFFFF1
EXCP_EXCEPTION_EXIT = 8     # QEMU's exception number for a branch to EXC_RETURN
PRIO_BITS_MASK = 0xF0       # the SAM3X implements 4 priority bits

_FRAME_REGS = (A.UC_ARM_REG_R0, A.UC_ARM_REG_R1, A.UC_ARM_REG_R2, A.UC_ARM_REG_R3, A.UC_ARM_REG_R12,
               A.UC_ARM_REG_LR)


class Fault(Exception):
    """The image did something the chip would fault on (or the model cannot follow)."""


class Scs(object):
    """NVIC + SCB + SysTick + DWT, and the exception state (active stack, pending set)."""

    def __init__(self, due):
        self.due = due
        self.enabled = 0        # NVIC ISER bits (ids 0..44)
        self.pending = set()    # exception numbers pending
        self.active = []        # exception numbers active, innermost last
        self.prio = bytearray(256)   # per exception number
        self.vtor = 0
        self.aircr = 0xFA050000
        self.scr = 0
        self.demcr = 0
        self.dwt_ctrl = 0
        self.dwt_base = 0        # CYCCNT = clock - dwt_base (mod 2^32)
        # SysTick
        self.st_ctrl = 0
        self.st_load = 0
        self.st_t0 = 0           # clock at the last reload
        self.regs = {}           # anything else written, read back as written
        self.entries = {}        # exception number -> times entered

    # --- SysTick --------------------------------------------------------------------
    def _st_period(self):
        return (self.st_load & 0xFFFFFF) + 1

    def systick_next(self):
        if not (self.st_ctrl & 1):
            return None
        p = self._st_period()
        now = self.due.now
        k = (now - self.st_t0) // p + 1
        return self.st_t0 + k * p

    def advance(self, now):
        """Wraps of SysTick up to now: COUNTFLAG, and the exception if TICKINT."""
        if not (self.st_ctrl & 1):
            return
        p = self._st_period()
        wraps = (now - self.st_t0) // p
        if wraps > 0:
            self.st_t0 += wraps * p
            self.st_ctrl |= 1 << 16
            if self.st_ctrl & 2:
                self.pending.add(SYSTICK_EXC)

    def next_event(self):
        return self.systick_next()

    # --- interrupts -----------------------------------------------------------------
    def set_irq(self, irq):
        """A peripheral raises its interrupt line (level: the caller re-raises while asserted)."""
        self.pending.add(IRQ_BASE + irq)

    def clear_irq(self, irq):
        self.pending.discard(IRQ_BASE + irq)

    def _exec_priority(self, mu):
        p = 256
        for e in self.active:
            p = min(p, self.prio[e])
        if mu.reg_read(A.UC_ARM_REG_PRIMASK) & 1:
            p = min(p, 0)
        bp = mu.reg_read(A.UC_ARM_REG_BASEPRI) & 0xFF
        if bp:
            p = min(p, bp)
        return p

    def _candidate(self, mu):
        best = None
        for e in self.pending:
            if e >= IRQ_BASE and not (self.enabled >> (e - IRQ_BASE)) & 1:
                continue
            if best is None or (self.prio[e], e) < (self.prio[best], best):
                best = e
        if best is None or self.prio[best] >= self._exec_priority(mu):
            return None
        return best

    def take_pending(self, mu):
        """Enters the most urgent pending exception that may pre-empt; True if one was entered."""
        e = self._candidate(mu)
        if e is None:
            return False
        self.pending.discard(e)
        sp = mu.reg_read(A.UC_ARM_REG_SP)
        pc = mu.reg_read(A.UC_ARM_REG_PC)
        xpsr = mu.reg_read(A.UC_ARM_REG_XPSR)
        align = sp & 4
        sp = (sp - 32) & ~7
        frame = [mu.reg_read(r) for r in _FRAME_REGS] + [pc & ~1, (xpsr & ~(1 << 9)) | (1 << 24) | (align << 7)]
        self.due.mem_write(sp, struct.pack("<8I", *frame))
        mu.reg_write(A.UC_ARM_REG_SP, sp)
        # The handler starts outside any IT block, as on the chip (the stacked
        # xPSR keeps the interrupted code's IT state for the return). Left set,
        # a thread stopped inside an IT block made the handler's first
        # instructions conditional: the Due image's SysTick_Handler skipped its
        # first load and wrote to flash (make due-sim at 57 600 baud).
        mu.reg_write(A.UC_ARM_REG_XPSR, xpsr & ~(IT_BITS | (1 << 9)))
        mu.reg_write(A.UC_ARM_REG_LR, EXC_RETURN_HANDLER if self.active else EXC_RETURN_THREAD_MSP)
        mu.reg_write(A.UC_ARM_REG_IPSR, e)
        vec = struct.unpack("<I", self.due.mem_read(self.vtor + 4 * e, 4))[0]
        if not vec & 1:
            raise Fault("vector %d (0x%08x) is not a Thumb address" % (e, vec))
        mu.reg_write(A.UC_ARM_REG_PC, vec)
        self.active.append(e)
        self.entries[e] = self.entries.get(e, 0) + 1
        self.due.on_exception_entry(e)
        return True

    def exception_return(self, mu):
        """QEMU's EXCP_EXCEPTION_EXIT: unstacks the frame (MSP only: the core never uses PSP)."""
        exc_return = mu.reg_read(A.UC_ARM_REG_PC) | 1
        if exc_return not in (EXC_RETURN_THREAD_MSP, EXC_RETURN_HANDLER):
            raise Fault("exception return 0x%08x (PSP or an unknown EXC_RETURN)" % exc_return)
        if not self.active:
            raise Fault("exception return with no exception active")
        e = self.active.pop()
        sp = mu.reg_read(A.UC_ARM_REG_SP)
        frame = struct.unpack("<8I", self.due.mem_read(sp, 32))
        for r, v in zip(_FRAME_REGS, frame[:6]):
            mu.reg_write(r, v)
        xpsr = frame[7]
        sp += 32 + (4 if xpsr & (1 << 9) else 0)
        mu.reg_write(A.UC_ARM_REG_SP, sp)
        mu.reg_write(A.UC_ARM_REG_XPSR, xpsr & ~(1 << 9))
        mu.reg_write(A.UC_ARM_REG_IPSR, self.active[-1] if self.active else 0)
        mu.reg_write(A.UC_ARM_REG_PC, frame[6] | 1)
        self.due.on_exception_return(e)

    # --- registers ------------------------------------------------------------------
    def read(self, addr, size):
        now = self.due.now
        if addr == 0xE0001004:
            return (now - self.dwt_base) & 0xFFFFFFFF
        if addr == 0xE0001000:
            return self.dwt_ctrl
        if addr == 0xE000E010:
            self.advance(now)
            v = self.st_ctrl
            self.st_ctrl &= ~(1 << 16)
            return v
        if addr == 0xE000E014:
            return self.st_load
        if addr == 0xE000E018:
            if not (self.st_ctrl & 1):
                return 0
            p = self._st_period()
            return (self.st_load & 0xFFFFFF) - ((now - self.st_t0) % p)
        if addr == 0xE000E01C:
            return 0x80000000 | 83999   # no reference clock; 10 ms = 84 000 cycles (not used by the core)
        if 0xE000E100 <= addr < 0xE000E180:
            return self._bits(self.enabled, addr - 0xE000E100, size)
        if 0xE000E180 <= addr < 0xE000E200:
            return self._bits(self.enabled, addr - 0xE000E180, size)
        if 0xE000E200 <= addr < 0xE000E300:
            p = 0
            for e in self.pending:
                if e >= IRQ_BASE:
                    p |= 1 << (e - IRQ_BASE)
            return self._bits(p, (addr - 0xE000E200) & 0x7F, size)
        if 0xE000E300 <= addr < 0xE000E380:
            a = 0
            for e in self.active:
                if e >= IRQ_BASE:
                    a |= 1 << (e - IRQ_BASE)
            return self._bits(a, addr - 0xE000E300, size)
        if 0xE000E400 <= addr < 0xE000E400 + N_IRQ + 3:
            i = addr - 0xE000E400
            return int.from_bytes(bytes(self.prio[IRQ_BASE + i:IRQ_BASE + i + size]), "little")
        if addr == 0xE000ED00:
            return 0x412FC230           # Cortex-M3 r2p0
        if addr == 0xE000ED04:
            self.advance(now)
            v = self.active[-1] if self.active else 0
            if SYSTICK_EXC in self.pending:
                v |= 1 << 26
            if PENDSV_EXC in self.pending:
                v |= 1 << 28
            return v
        if addr == 0xE000ED08:
            return self.vtor
        if addr == 0xE000ED0C:
            return self.aircr & 0xFFFF | 0xFA050000
        if addr == 0xE000ED10:
            return self.scr
        if 0xE000ED18 <= addr < 0xE000ED24:
            e = addr - 0xE000ED18 + 4
            return int.from_bytes(bytes(self.prio[e:e + size]), "little")
        if addr == 0xE000EDFC:
            return self.demcr
        return self.regs.get(addr, 0)

    @staticmethod
    def _bits(v, off, size):
        return (v >> (8 * off)) & ((1 << (8 * size)) - 1)

    def write(self, addr, size, value):
        now = self.due.now
        if addr == 0xE0001004:
            self.dwt_base = (now - value) & 0xFFFFFFFFFFFFFFFF
            return
        if addr == 0xE0001000:
            self.dwt_ctrl = value
            return
        if addr == 0xE000E010:
            self.advance(now)
            was = self.st_ctrl & 1
            self.st_ctrl = (self.st_ctrl & (1 << 16)) | (value & 7)
            if value & 1 and not was:
                self.st_t0 = now
            self.due.reschedule()
            return
        if addr == 0xE000E014:
            self.st_load = value & 0xFFFFFF
            return
        if addr == 0xE000E018:
            self.st_t0 = now
            self.st_ctrl &= ~(1 << 16)
            self.due.reschedule()
            return
        if 0xE000E100 <= addr < 0xE000E180:
            self.enabled |= value << (8 * (addr - 0xE000E100))
            self.due.reschedule()
            return
        if 0xE000E180 <= addr < 0xE000E200:
            self.enabled &= ~(value << (8 * (addr - 0xE000E180)))
            return
        if 0xE000E200 <= addr < 0xE000E280:
            for b in range(8 * size):
                if value >> b & 1:
                    self.pending.add(IRQ_BASE + 8 * (addr - 0xE000E200) + b)
            self.due.reschedule()
            return
        if 0xE000E280 <= addr < 0xE000E300:
            for b in range(8 * size):
                if value >> b & 1:
                    self.pending.discard(IRQ_BASE + 8 * (addr - 0xE000E280) + b)
            return
        if 0xE000E400 <= addr < 0xE000E400 + N_IRQ + 3:
            i = IRQ_BASE + addr - 0xE000E400
            for k in range(size):
                self.prio[i + k] = (value >> (8 * k)) & PRIO_BITS_MASK
            return
        if addr == 0xE000ED04:
            if value & (1 << 26):
                self.pending.add(SYSTICK_EXC)
            if value & (1 << 25):
                self.pending.discard(SYSTICK_EXC)
            if value & (1 << 28):
                self.pending.add(PENDSV_EXC)
            if value & (1 << 27):
                self.pending.discard(PENDSV_EXC)
            self.due.reschedule()
            return
        if addr == 0xE000ED08:
            self.vtor = value & 0x3FFFFF80
            return
        if addr == 0xE000ED0C:
            if (value >> 16) == 0x05FA:
                self.aircr = value
                if value & 4:
                    self.due.fail("the firmware asked for a system reset (AIRCR SYSRESETREQ)")
            return
        if addr == 0xE000ED10:
            self.scr = value
            return
        if 0xE000ED18 <= addr < 0xE000ED24:
            e = addr - 0xE000ED18 + 4
            for k in range(size):
                self.prio[e + k] = (value >> (8 * k)) & PRIO_BITS_MASK
            return
        if addr == 0xE000EDFC:
            self.demcr = value
            return
        self.regs[addr] = value
