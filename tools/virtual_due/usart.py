"""USART0 of the virtual Due in RS-485 mode with its PDC channel: the servo bus, connected to
the Python XH430 chain emulator in simulated time (host_tools/xh430emu/simtime.py SimChain).
Runs in the virtual Due's process, from MMIO accesses and between slices.

Transmit: once TCR > 0 with the PDC's transmitter enabled, the bytes at TPR go out back to back,
10 bit times each at the rate of US_BRGR (MCK / (16 (CD + FP/8))), then TNPR/TNCR; RTS0 (the
transceiver's DE) is high from the first start bit to the last stop bit (TTGR 0). When the line
goes idle, the whole burst goes to the chain with the time its first bit was on the line, and the
chain's replies (Return Delay Time + the servo's latency, as the emulator has them) come back
byte by byte, each at the time its stop bit ends. Receive: the PDC writes each byte at RPR
(RCR, then RNPR/RNCR); without room the byte waits in RHR, and the next one overruns."""
from .peripherals import MCK_HZ, Peripheral

IRQ = 17


class Usart(Peripheral):
    name = "USART0"

    def __init__(self, due, base, chain=None, t0_s=1.0):
        super().__init__(due, base, 0x200)
        self.chain = chain
        self.t0_s = t0_s         # the chain's time at cycle 0
        self.mr = 0
        self.brgr = 0
        self.rx_on = self.tx_on = False
        self.ptsr = 0
        self.rpr = self.rcr = self.rnpr = self.rncr = 0
        self.tpr = self.tcr = self.tnpr = self.tncr = 0
        self.tx_t = None          # cycle the byte at TPR started (None: line idle)
        self.burst = bytearray()
        self.burst_start = 0
        self.burst_seq = None     # the control interrupt the burst started in (None: outside)
        self.rx_queue = []        # [(cycle its stop bit ends, byte)] in time order
        self.rhr = None
        self.csr_err = 0
        self.overruns = 0
        self.collisions = 0
        self.bursts = 0
        self.rts_high = []        # (start, end) cycles of the last few bursts
        self.first_byte_delay = []   # cycles from TC5 entry to the first start bit, per burst

    # --- timing ---------------------------------------------------------------------
    def baud(self):
        cd, fp = self.brgr & 0xFFFF, (self.brgr >> 16) & 7
        if cd == 0:
            return None
        return MCK_HZ / (16.0 * (cd + fp / 8.0))

    def line_baud(self):
        """The rate the servos hear: the divisor's rate (57 600 comes out as 57 613) is heard as
        the nearest XH430 rate when within 2 %, as a UART pair tolerates; else as it is."""
        b = self.baud()
        rates = getattr(self.chain, "BAUD_RATES", None) or (9600, 57600, 115200, 1000000, 2000000, 3000000,
                                                              4000000, 4500000)
        near = min(rates, key=lambda r: abs(r - b))
        return near if abs(near - b) <= 0.02 * near else int(round(b))

    def byte_cycles(self):
        b = self.baud()
        return int(round(10 * MCK_HZ / b)) if b else None

    def _s(self, cycles):
        return self.t0_s + cycles / float(MCK_HZ)

    def _cycles(self, s):
        return int(round((s - self.t0_s) * MCK_HZ))

    def _start_tx(self, now):
        if self.tx_t is None and self.tcr == 0 and self.tncr > 0:
            self.tpr, self.tcr, self.tnpr, self.tncr = self.tnpr, self.tncr, 0, 0
        if self.tx_t is None and self.tx_on and self.ptsr & 0x100 and self.tcr > 0 and self.byte_cycles():
            self.tx_t = now
            self.burst_start = now
            self.burst = bytearray()
            self.burst_seq = self.due.kinds.open_seq
            t5 = self.due.isr_open.get(16 + 32)
            if t5 is not None:
                self.first_byte_delay.append(now - t5)
                self.due.kinds.first_byte(self.burst_seq, now - t5)

    # --- the model ------------------------------------------------------------------
    def advance(self, now):
        bc = self.byte_cycles()
        while self.tx_t is not None and bc and self.ptsr & 0x100 and self.tcr > 0 and self.tx_t + bc <= now:
            self.burst.append(self.due.mem_read(self.tpr, 1)[0])
            self.tpr += 1
            self.tcr -= 1
            self.tx_t += bc
            if self.tcr == 0 and self.tncr > 0:
                self.tpr, self.tcr, self.tnpr, self.tncr = self.tnpr, self.tncr, 0, 0
            if self.tcr == 0:
                self._end_burst(self.tx_t)
        self._receive(now)

    def _end_burst(self, end):
        self.tx_t = None
        self.bursts += 1
        self.rts_high = (self.rts_high + [(self.burst_start, end)])[-16:]
        self.due.kinds.burst(self.burst_seq, self.burst)
        if any(self.burst_start <= t - (self.byte_cycles() or 0) < end for t, _ in self.rx_queue):
            self.collisions += 1
        if self.chain is None or not self.burst:
            return
        baud = self.line_baud()
        replies = self.chain.transmit(self._s(self.burst_start), baud, bytes(self.burst))
        for start_s, rbaud, pkt in replies:
            t = self._cycles(start_s)
            per = 10.0 * MCK_HZ / rbaud
            for i, b in enumerate(pkt):
                self.rx_queue.append((int(t + (i + 1) * per), b))
        self.rx_queue.sort(key=lambda x: x[0])

    def _receive(self, now):
        while self.rx_queue and self.rx_queue[0][0] <= now:
            _, b = self.rx_queue.pop(0)
            if not self.rx_on:
                continue
            if self.rhr is not None:
                self.overruns += 1
                self.csr_err |= 1 << 5
            self.rhr = b
            self._pdc_take()

    def _pdc_take(self):
        if self.rhr is None or not self.ptsr & 1:
            return
        if self.rcr == 0 and self.rncr > 0:
            self.rpr, self.rcr, self.rnpr, self.rncr = self.rnpr, self.rncr, 0, 0
        if self.rcr > 0:
            self.due.mem_write(self.rpr, bytes([self.rhr]))
            self.rpr += 1
            self.rcr -= 1
            self.rhr = None

    def next_event(self):
        ev = []
        bc = self.byte_cycles()
        if self.tx_t is not None and bc and self.tcr > 0:
            ev.append(self.tx_t + bc * (self.tcr + self.tncr))
        if self.rx_queue:
            ev.append(self.rx_queue[0][0])
        return min(ev) if ev else None

    # --- registers ------------------------------------------------------------------
    def _csr(self):
        v = self.csr_err
        if self.rhr is not None:
            v |= 1
        if self.tx_t is None:
            v |= (1 << 1) | (1 << 9)          # TXRDY, TXEMPTY
        if self.rcr == 0:
            v |= 1 << 3                       # ENDRX
        if self.tcr == 0:
            v |= 1 << 4                       # ENDTX
        if self.tcr == 0 and self.tncr == 0:
            v |= 1 << 11                      # TXBUFE
        if self.rcr == 0 and self.rncr == 0:
            v |= 1 << 12                      # RXBUFF
        return v

    def read(self, off, size):
        self.advance(self.due.now)
        r = {0x04: self.mr, 0x14: None, 0x20: self.brgr, 0x100: self.rpr, 0x104: self.rcr, 0x108: self.tpr,
             0x10C: self.tcr, 0x110: self.rnpr, 0x114: self.rncr, 0x118: self.tnpr, 0x11C: self.tncr,
             0x124: self.ptsr}
        if off == 0x14:
            return self._csr()
        if off == 0x18:
            v = self.rhr if self.rhr is not None else 0
            self.rhr = None
            return v
        if off in r:
            return r[off]
        return super().read(off, size)

    def write(self, off, size, value):
        now = self.due.now
        self.advance(now)
        if off == 0x00:
            if value & (1 << 2):       # RSTRX
                self.rhr = None
                self.rx_on = False
            if value & (1 << 3):       # RSTTX
                self.tx_on = False
                if self.tx_t is not None:
                    self._end_burst(now)
            if value & (1 << 4):
                self.rx_on = True
            if value & (1 << 5):
                self.rx_on = False
            if value & (1 << 6):
                self.tx_on = True
            if value & (1 << 7):
                self.tx_on = False
            if value & (1 << 8):       # RSTSTA
                self.csr_err = 0
        elif off == 0x04:
            self.mr = value
        elif off == 0x20:
            self.brgr = value
        elif off == 0x100:
            self.rpr = value
        elif off == 0x104:
            self.rcr = value & 0xFFFF
        elif off == 0x108:
            self.tpr = value
        elif off == 0x10C:
            self.tcr = value & 0xFFFF
        elif off == 0x110:
            self.rnpr = value
        elif off == 0x114:
            self.rncr = value & 0xFFFF
        elif off == 0x118:
            self.tnpr = value
        elif off == 0x11C:
            self.tncr = value & 0xFFFF
        elif off == 0x120:
            if value & 1:
                self.ptsr |= 1
            if value & 2:
                self.ptsr &= ~1
            if value & 0x100:
                self.ptsr |= 0x100
            if value & 0x200:
                self.ptsr &= ~0x100
        else:
            super().write(off, size, value)
        self._pdc_take()
        self._start_tx(now)
        self.due.reschedule()

    def rs485(self):
        return (self.mr & 0xF) == 1
