"""SAM3X8E peripheral models of the virtual Due: PMC, EEFC, WDT, RSTC, PIO, UART (the console),
TC, TRNG, SPI0 and UOTGHS, as far as the Arduino core 1.6.12 and the PERSEUS board layer use
them (SAM3X datasheet register maps). Each is called from unicorn's MMIO hook with the clock
stopped at the accessing instruction (`due.now`, MCK cycles), and from the run loop between
slices (`advance`, `next_event`). A register a model does not know reads back as written.

Own models, not qiling's: qiling's SAM3X8E set has no TC, TRNG or USART, runs its models
per instruction, and needs unicorn 2.0.1 (docs/virtual-due.md)."""
import random

MCK_HZ = 84000000
SLCK_HZ = 32768


class Peripheral(object):
    """A register file; subclasses give the registers that do something."""
    name = "?"

    def __init__(self, due, base, size=0x200):
        self.due, self.base, self.size = due, base, size
        self.regs = {}

    def read(self, off, size):
        return self.regs.get(off, 0)

    def write(self, off, size, value):
        self.regs[off] = value

    def advance(self, now):
        pass

    def next_event(self):
        return None


class Pmc(Peripheral):
    """Power management: every oscillator, PLL and clock is ready at once; PCSR follows PCER/PCDR."""
    name = "PMC"

    def __init__(self, due, base):
        super().__init__(due, base)
        self.pcsr = [0, 0]

    def read(self, off, size):
        if off == 0x18:
            return self.pcsr[0]
        if off == 0x108:
            return self.pcsr[1]
        if off == 0x68:   # PMC_SR: MOSCXTS LOCKA MCKRDY LOCKU OSCSELS MOSCSELS MOSCRCS
            return (1 << 0) | (1 << 1) | (1 << 3) | (1 << 6) | (1 << 7) | (1 << 16) | (1 << 17)
        return super().read(off, size)

    def write(self, off, size, value):
        if off == 0x10:
            self.pcsr[0] |= value
        elif off == 0x14:
            self.pcsr[0] &= ~value
        elif off == 0x100:
            self.pcsr[1] |= value
        elif off == 0x104:
            self.pcsr[1] &= ~value
        else:
            super().write(off, size, value)


class Eefc(Peripheral):
    """Flash controller: FMR (wait states) kept, always ready, commands ignored."""
    name = "EEFC"

    def read(self, off, size):
        if off == 0x08:
            return 1   # FRDY
        return super().read(off, size)


class Wdt(Peripheral):
    """The watchdog: a restart (key 0xA5) reloads it; expiry is a failure of the run, not a reset.
    With WDIDLEHLT it stops while the core sleeps (WFI), as on the chip."""
    name = "WDT"

    def __init__(self, due, base):
        super().__init__(due, base, 0x10)
        self.mr = 0x3FFF2FFF     # reset value: enabled, WDV = 0xFFF (16 s)
        self.mr_written = False
        self.restart_at = 0
        self.awake_at_restart = 0
        self.min_margin = None   # the shortest time left at a restart, cycles

    def enabled(self):
        return not (self.mr & (1 << 15))

    def period(self):
        wdv = self.mr & 0xFFF
        return (wdv + 1) * 128 * MCK_HZ // SLCK_HZ

    def _elapsed(self):
        if self.mr & (1 << 29):   # WDIDLEHLT: counts only while awake
            return self.due.awake_cycles() - self.awake_at_restart
        return self.due.now - self.restart_at

    def read(self, off, size):
        if off == 0x04:
            return self.mr
        return super().read(off, size)

    def write(self, off, size, value):
        if off == 0x00 and (value >> 24) == 0xA5 and value & 1:
            if self.enabled():
                left = self.period() - self._elapsed()
                if self.min_margin is None or left < self.min_margin:
                    self.min_margin = left
            self.restart_at = self.due.now
            self.awake_at_restart = self.due.awake_cycles()
        elif off == 0x04:
            if self.mr_written:
                return    # WDT_MR is write-once after reset
            self.mr_written = True
            self.mr = value
            self.restart_at = self.due.now
            self.awake_at_restart = self.due.awake_cycles()

    def advance(self, now):
        if self.enabled() and self._elapsed() >= self.period():
            self.due.fail("the watchdog fired: no restart for %.3f s" % (self.period() / MCK_HZ))

    def next_event(self):
        if not self.enabled():
            return None
        return self.due.now + max(1, self.period() - self._elapsed())


class Rstc(Peripheral):
    """Reset controller: the last reset was a power-up; a software reset is a failure of the run."""
    name = "RSTC"

    def read(self, off, size):
        if off == 0x04:
            return 0     # RSTTYP 0: general (power-up) reset
        return super().read(off, size)

    def write(self, off, size, value):
        if off == 0x00 and (value >> 24) == 0xA5 and value & 1:
            self.due.fail("the firmware reset the processor (RSTC_CR PROCRST)")
        super().write(off, size, value)


class Pio(Peripheral):
    """A parallel I/O controller: outputs kept (ODSR), inputs high (pull-ups) unless a device drives them."""

    def __init__(self, due, base, name):
        super().__init__(due, base)
        self.name = name
        self.psr = 0xFFFFFFFF    # 1: the PIO drives the pin (PER), 0: a peripheral does (PDR)
        self.osr = 0
        self.odsr = 0
        self.inputs = 0xFFFFFFFF
        self.watchers = []      # fn(pio, odsr) on every output change

    def read(self, off, size):
        if off == 0x08:
            return self.psr
        if off == 0x18:
            return self.osr
        if off == 0x38:
            return self.odsr
        if off == 0x3C:
            return (self.odsr & self.osr) | (self.inputs & ~self.osr)
        return super().read(off, size)

    def write(self, off, size, value):
        if off == 0x00:
            self.psr |= value
        elif off == 0x04:
            self.psr &= ~value
        elif off == 0x10:
            self.osr |= value
        elif off == 0x14:
            self.osr &= ~value
        elif off == 0x30:
            self._set(self.odsr | value)
        elif off == 0x34:
            self._set(self.odsr & ~value)
        elif off == 0x38:
            self._set(value)
        else:
            super().write(off, size, value)

    def _set(self, v):
        if v != self.odsr:
            self.odsr = v & 0xFFFFFFFF
            for w in self.watchers:
                w(self, self.odsr)


class Uart(Peripheral):
    """The console UART (the Due's programming port through the 16U2): bytes take their 10-bit
    time at the programmed rate (BRGR); received bytes come from `host_in`, one per byte time."""
    name = "UART"
    IRQ = 8

    def __init__(self, due, base, on_tx):
        super().__init__(due, base)
        self.on_tx = on_tx
        self.brgr = 46
        self.imr = 0
        self.tx_busy_until = 0
        self.rx = None           # the byte in RHR
        self.overruns = 0
        self.host_in = bytearray()
        self.rx_next_at = 0

    def byte_cycles(self):
        return 10 * 16 * max(1, self.brgr)

    def _sr(self):
        now = self.due.now
        sr = 0
        if now >= self.tx_busy_until:
            sr |= (1 << 1) | (1 << 9)   # TXRDY, TXEMPTY
        if self.rx is not None:
            sr |= 1
        if self.overruns_flag:
            sr |= 1 << 5
        return sr

    overruns_flag = False

    def _irq(self):
        if self._sr() & self.imr:
            self.due.scs.set_irq(self.IRQ)
        else:
            self.due.scs.clear_irq(self.IRQ)

    def read(self, off, size):
        self.advance(self.due.now)
        if off == 0x14:
            return self._sr()
        if off == 0x18:
            v = self.rx if self.rx is not None else 0
            self.rx = None
            self._irq()
            return v
        if off == 0x10:
            return self.imr
        if off == 0x20:
            return self.brgr
        return super().read(off, size)

    def write(self, off, size, value):
        now = self.due.now
        if off == 0x00:
            if value & (1 << 8):  # RSTSTA
                self.overruns_flag = False
        elif off == 0x08:
            self.imr |= value
        elif off == 0x0C:
            self.imr &= ~value
        elif off == 0x1C:
            start = max(now, self.tx_busy_until)
            self.tx_busy_until = start + self.byte_cycles()
            self.on_tx(value & 0xFF)
        elif off == 0x20:
            self.brgr = value & 0xFFFF
        else:
            super().write(off, size, value)
        self._irq()
        self.due.reschedule()

    def feed(self, data):
        """Bytes from the host; they arrive one per byte time from now."""
        if not self.host_in:
            self.rx_next_at = max(self.rx_next_at, self.due.now + self.byte_cycles())
        self.host_in += data
        self.due.reschedule()

    def advance(self, now):
        while self.host_in and now >= self.rx_next_at:
            if self.rx is not None:
                self.overruns += 1
                self.overruns_flag = True
            self.rx = self.host_in.pop(0)
            self.rx_next_at += self.byte_cycles()
        self._irq()

    def next_event(self):
        ev = []
        if self.host_in:
            ev.append(self.rx_next_at)
        if self.imr & (1 << 1) and self.tx_busy_until > self.due.now:
            ev.append(self.tx_busy_until)
        return min(ev) if ev else None


class TcChannel(object):
    def __init__(self):
        self.cmr = 0
        self.rc = 0
        self.ra = self.rb = 0
        self.imr = 0
        self.sr = 0
        self.running = False
        self.t0 = 0


class Tc(Peripheral):
    """A timer counter block (three channels): clock selection TIMER_CLOCK1..4 (MCK/2, /8, /32,
    /128), waveform mode UP_RC; the RC compare sets CPCS (cleared by reading SR) and interrupts."""

    DIV = {0: 2, 1: 8, 2: 32, 3: 128}

    def __init__(self, due, base, index):
        super().__init__(due, base, 0x100)
        self.name = "TC%d" % index
        self.first_irq = 27 + 3 * index
        self.ch = [TcChannel() for _ in range(3)]

    def _period(self, c):
        return self.DIV.get(c.cmr & 7, 2) * max(1, c.rc)

    def _update(self, i, now):
        c = self.ch[i]
        if c.running and c.rc and c.cmr & (1 << 15):
            p = self._period(c)
            n = (now - c.t0) // p
            if n > 0:
                c.t0 += n * p
                c.sr |= 1 << 4          # CPCS
        if c.sr & c.imr:
            self.due.scs.set_irq(self.first_irq + i)
        else:
            self.due.scs.clear_irq(self.first_irq + i)

    def read(self, off, size):
        i, r = off // 0x40, off % 0x40
        if i > 2:
            return super().read(off, size)
        c = self.ch[i]
        now = self.due.now
        self._update(i, now)
        if r == 0x10:
            if not c.running:
                return 0
            return ((now - c.t0) // self.DIV.get(c.cmr & 7, 2)) & 0xFFFFFFFF
        if r == 0x1C:
            return c.rc
        if r == 0x04:
            return c.cmr
        if r == 0x2C:
            return c.imr
        if r == 0x20:
            v = c.sr | ((1 << 16) if c.running else 0)
            c.sr = 0
            self._update(i, now)
            return v
        return 0

    def write(self, off, size, value):
        i, r = off // 0x40, off % 0x40
        if i > 2:
            return super().write(off, size, value)
        c = self.ch[i]
        now = self.due.now
        self._update(i, now)
        if r == 0x00:
            if value & 2:
                c.running = False
            if value & 1 and not value & 2:
                c.running = True
            if value & 4 and c.running:
                c.t0 = now
        elif r == 0x04:
            c.cmr = value
        elif r == 0x14:
            c.ra = value
        elif r == 0x18:
            c.rb = value
        elif r == 0x1C:
            c.rc = value
        elif r == 0x24:
            c.imr |= value
        elif r == 0x28:
            c.imr &= ~value
        self._update(i, now)
        self.due.reschedule()

    def advance(self, now):
        for i in range(3):
            self._update(i, now)

    def next_event(self):
        ev = []
        for c in self.ch:
            if c.running and c.rc and c.imr & (1 << 4):
                p = self._period(c)
                ev.append(c.t0 + ((self.due.now - c.t0) // p + 1) * p)
        return min(ev) if ev else None


class Trng(Peripheral):
    """The true random number generator: a word ready 84 cycles after the last was read, when
    enabled with the key "RNG". Seeded, so a run can be repeated."""
    name = "TRNG"

    def __init__(self, due, base, seed):
        super().__init__(due, base, 0x100)
        self.rng = random.Random(seed)
        self.enabled = False
        self.ready_at = 0
        self.words = 0

    def write(self, off, size, value):
        if off == 0x00 and (value >> 8) == 0x524E47:
            self.enabled = bool(value & 1)
            self.ready_at = self.due.now + 84
        else:
            super().write(off, size, value)

    def read(self, off, size):
        if off == 0x1C:
            return 1 if self.enabled and self.due.now >= self.ready_at else 0
        if off == 0x50:
            self.ready_at = self.due.now + 84
            self.words += 1
            return self.rng.getrandbits(32)
        return super().read(off, size)


class Spi(Peripheral):
    """SPI0 as a master: a byte written to TDR is exchanged with the selected device at once
    (`devices`: fn(byte_out) -> byte_in, chosen by the chip-select pins the firmware drives);
    nothing selected reads 0xFF, as the bus's pull-up gives."""
    name = "SPI0"

    def __init__(self, due, base):
        super().__init__(due, base, 0x100)
        self.rdr = 0xFF
        self.rdrf = False
        self.devices = []       # (selected() -> bool, exchange(byte) -> byte)
        self.bytes = 0

    def read(self, off, size):
        if off == 0x10:
            return (1 if self.rdrf else 0) | (1 << 1) | (1 << 9) | (1 << 16)
        if off == 0x08:
            self.rdrf = False
            return self.rdr
        return super().read(off, size)

    def write(self, off, size, value):
        if off == 0x0C:
            out = value & 0xFF
            self.bytes += 1
            self.rdr = 0xFF
            for selected, exchange in self.devices:
                if selected():
                    self.rdr = exchange(out) & 0xFF
                    break
            self.rdrf = True
        else:
            super().write(off, size, value)


class Uotghs(Peripheral):
    """The native USB port (unused by PERSEUS, initialised by the core): clock usable at once."""
    name = "UOTGHS"

    def __init__(self, due, base):
        super().__init__(due, base, 0x4000)

    def read(self, off, size):
        if off == 0x804:
            return 1 << 14      # CLKUSABLE
        return super().read(off, size)
