"""The control interrupt's figures per cycle kind, in the virtual Due's process: each TC5
entry-to-exit time is filed under what the cycle before it put on the servo bus (whose replies
this one collects) and what this one put there, read from the bytes USART0 sent (the Protocol
2.0 instructions; a Read's length, a Write's address), not from the firmware's own idea of its
phase: "read -> sync read". A cycle that sent nothing sends "nothing".

    kinds = CycleKinds(); kinds.enter(now); kinds.exit(now); kinds.burst(seq, data)
    kinds.table() -> [(kind, cycles seen, longest in cycles, when)]
    kinds.first_bytes -> {kind: latest first start bit after the entry, cycles}"""

INSTRUCTIONS = {0x01: "ping", 0x02: "read", 0x03: "write", 0x08: "reboot", 0x82: "sync read",
                0x83: "sync write", 0x8A: "fast sync read"}
TORQUE_ENABLE = 64


def packet_names(data):
    """The instructions of the Protocol 2.0 packets in one transmission, in order (a Write to
    Torque Enable is "torque write")."""
    names = []
    i = 0
    while i + 8 <= len(data):
        if data[i:i + 4] != b"\xff\xff\xfd\x00":
            i += 1
            continue
        length = data[i + 5] | data[i + 6] << 8
        inst = data[i + 7]
        name = INSTRUCTIONS.get(inst, "instruction 0x%02x" % inst)
        params = data[i + 8:i + 5 + length]      # without the CRC
        if inst == 0x03 and len(params) >= 2 and (params[0] | params[1] << 8) == TORQUE_ENABLE:
            name = "torque write"
        names.append(name)
        i += 7 + max(length, 1)
    return names


class CycleKinds:
    def __init__(self):
        self.seq = 0            # the TC5 entry counter
        self.open_seq = None    # the entry now running, None between entries
        self._open_at = 0
        self._length = {}       # seq -> (entry-to-exit cycles, entry cycle), until its bursts are filed
        self._kind = {}         # seq -> instructions sent from it
        self.by_kind = {}       # kind -> [count, longest cycles, entry cycle of the longest]
        self._before = "start"  # what the cycle before sent
        self.profiles = {}      # kind -> {function: cycles} of its longest entry (if profiled)
        self.first_bytes = {}   # kind -> the latest its first start bit came after the entry, cycles
        self._first = {}        # seq -> cycles from the entry to its first start bit

    def enter(self, now):
        self.seq += 1
        self.open_seq = self.seq
        self._open_at = now

    def exit(self, now, profile=None):
        """profile: {function: cycles} of this entry, when the machine was asked to take it."""
        if self.open_seq is None:
            return
        self._length[self.open_seq] = (now - self._open_at, self._open_at, profile)
        self.open_seq = None
        self._settle(keep=4)

    def first_byte(self, seq, cycles):
        """Entry seq's first transmission began this many cycles after the entry."""
        if seq is not None:
            self._first.setdefault(seq, cycles)

    def burst(self, seq, data):
        """A transmission that started inside entry `seq` ended with these bytes."""
        if seq is not None:
            self._kind.setdefault(seq, []).extend(packet_names(data))

    def _settle(self, keep):
        # a cycle's transmission can outlast its interrupt: file it a few entries later
        for seq in sorted(self._length):
            if seq > self.seq - keep:
                break
            d, at, profile = self._length.pop(seq)
            names = self._kind.pop(seq, None)
            sent = " + ".join(dict.fromkeys(names)) if names else "nothing"
            kind = "%s -> %s" % (self._before, sent)
            self._before = sent
            fb = self._first.pop(seq, None)
            if fb is not None and fb > self.first_bytes.get(kind, -1):
                self.first_bytes[kind] = fb
            row = self.by_kind.setdefault(kind, [0, 0, 0])
            row[0] += 1
            if d > row[1]:
                row[1], row[2] = d, at
                if profile is not None:
                    self.profiles[kind] = profile

    def table(self):
        self._settle(keep=0)
        return sorted(((k, v[0], v[1], v[2]) for k, v in self.by_kind.items()), key=lambda r: -r[2])
