"""Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, packet building and a
streaming instruction-packet parser.

Written from the ROBOTIS e-manual (Protocol 2.0) and
/work/shared/spec/dynamixel-xh430.md; no code copied.
"""

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
STATUS_INST = 0x55

# Instructions.
PING = 0x01
READ = 0x02
WRITE = 0x03
REG_WRITE = 0x04
ACTION = 0x05
FACTORY_RESET = 0x06
REBOOT = 0x08
CLEAR = 0x10
SYNC_READ = 0x82
SYNC_WRITE = 0x83
FAST_SYNC_READ = 0x8A
BULK_READ = 0x92
BULK_WRITE = 0x93
FAST_BULK_READ = 0x9A

INSTRUCTION_NAMES = {
    PING: "ping", READ: "read", WRITE: "write", REG_WRITE: "reg_write",
    ACTION: "action", FACTORY_RESET: "factory_reset", REBOOT: "reboot",
    CLEAR: "clear", SYNC_READ: "sync_read", SYNC_WRITE: "sync_write",
    FAST_SYNC_READ: "fast_sync_read", BULK_READ: "bulk_read",
    BULK_WRITE: "bulk_write", FAST_BULK_READ: "fast_bulk_read",
    STATUS_INST: "status",
}

# Status packet error field (bits 0-6 result, bit 7 alert).
ERR_NONE = 0
ERR_RESULT_FAIL = 1
ERR_INSTRUCTION = 2
ERR_CRC = 3
ERR_DATA_RANGE = 4
ERR_DATA_LENGTH = 5
ERR_DATA_LIMIT = 6
ERR_ACCESS = 7
ERR_ALERT = 0x80

ERROR_NAMES = {
    ERR_NONE: "none", ERR_RESULT_FAIL: "result_fail", ERR_INSTRUCTION: "instruction",
    ERR_CRC: "crc", ERR_DATA_RANGE: "data_range", ERR_DATA_LENGTH: "data_length",
    ERR_DATA_LIMIT: "data_limit", ERR_ACCESS: "access",
}

# Largest LEN field the emulated actuator accepts; anything larger cannot be a
# real instruction for this chain and is treated as a corrupted header.
MAX_LEN = 1024


def _make_crc_table():
    # CRC-16, polynomial 0x8005, MSB first (not reflected), init 0, no final XOR.
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return table


_CRC_TABLE = _make_crc_table()


def crc16(data, crc=0):
    """CRC-16 of data as Protocol 2.0 defines it."""
    for b in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body):
    """Insert an extra 0xFD after every FF FF FD in body (the part after LEN)."""
    out = bytearray()
    run = 0  # how much of FF FF FD has just been seen
    for b in body:
        out.append(b)
        if run == 2 and b == 0xFD:
            out.append(0xFD)
            run = 0
        elif b == 0xFF:
            run = 2 if run >= 1 else 1
        else:
            run = 0
    return bytes(out)


def unstuff(body):
    """Remove the 0xFD that a sender inserted after every FF FF FD."""
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        b = body[i]
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF \
                and i + 1 < n and body[i + 1] == 0xFD:
            i += 2  # skip the stuffed FD
            # the FD we kept must not start a new FF FF FD match with later bytes
            continue
        i += 1
    return bytes(out)


def build_packet(dxl_id, inst_or_status, payload=b""):
    """Build a complete packet: header, id, stuffed LEN, body, CRC."""
    body = stuff(bytes([inst_or_status]) + bytes(payload))
    length = len(body) + 2
    head = HEADER + bytes([dxl_id & 0xFF, length & 0xFF, (length >> 8) & 0xFF])
    pkt = head + body
    c = crc16(pkt)
    return pkt + bytes([c & 0xFF, c >> 8])


def build_instruction(dxl_id, inst, params=b""):
    """Instruction packet (used by tests and the fuzzer)."""
    return build_packet(dxl_id, inst, params)


def build_status(dxl_id, error, params=b""):
    """Status packet: instruction 0x55, error byte, params."""
    return build_packet(dxl_id, STATUS_INST, bytes([error & 0xFF]) + bytes(params))


class Packet(object):
    """One received packet: raw bytes, id, instruction, unstuffed params."""

    __slots__ = ("raw", "id", "inst", "params", "crc_ok")

    def __init__(self, raw, dxl_id, inst, params, crc_ok):
        self.raw = raw
        self.id = dxl_id
        self.inst = inst
        self.params = params
        self.crc_ok = crc_ok

    def __repr__(self):
        return "Packet(id=%d inst=0x%02X params=%s crc_ok=%s)" % (
            self.id, self.inst, self.params.hex(), self.crc_ok)


class StreamParser(object):
    """Finds packets in a byte stream.

    feed() returns a list of (kind, obj, end_index) events where kind is
    'packet' (obj = Packet, crc_ok may be False) or 'garbage' (obj = bytes that
    were skipped). end_index counts bytes fed so far, so a caller can find
    the time its last byte arrived. A packet cut short is dropped by
    expire() after an idle time-out, as a real actuator's receiver does.
    """

    def __init__(self):
        self.buf = bytearray()
        self.consumed = 0  # stream index of buf[0]

    def pending(self):
        """Bytes held that do not yet form a complete packet."""
        return len(self.buf)

    def feed(self, data):
        self.buf.extend(data)
        return self._scan()

    def expire(self):
        """Give up on a partial packet: skip its first byte and rescan."""
        events = []
        if self.buf:
            idx = self.buf.find(HEADER)
            if idx != 0:
                # no header at the front: everything before a header is junk
                cut = len(self.buf) if idx < 0 else idx
                events.append(("garbage", bytes(self.buf[:cut]), self.consumed + cut))
                self._drop(cut)
            else:
                events.append(("garbage", bytes(self.buf[:1]), self.consumed + 1))
                self._drop(1)
            events.extend(self._scan())
            if self.buf and self.buf.find(HEADER) < 0 and len(self.buf) >= 3:
                events.append(("garbage", bytes(self.buf), self.consumed + len(self.buf)))
                self._drop(len(self.buf))
        return events

    def _drop(self, n):
        del self.buf[:n]
        self.consumed += n

    def _scan(self):
        events = []
        while True:
            idx = self.buf.find(HEADER)
            if idx < 0:
                # keep a possible header prefix (up to 3 bytes) at the end
                keep = 0
                for k in (3, 2, 1):
                    if len(self.buf) >= k and bytes(self.buf[-k:]) == HEADER[:k]:
                        keep = k
                        break
                cut = len(self.buf) - keep
                if cut > 0:
                    events.append(("garbage", bytes(self.buf[:cut]), self.consumed + cut))
                    self._drop(cut)
                return events
            if idx > 0:
                events.append(("garbage", bytes(self.buf[:idx]), self.consumed + idx))
                self._drop(idx)
            if len(self.buf) < 7:
                return events
            length = self.buf[5] | (self.buf[6] << 8)
            if length < 3 or length > MAX_LEN:
                # impossible LEN: not a packet start
                events.append(("garbage", bytes(self.buf[:1]), self.consumed + 1))
                self._drop(1)
                continue
            total = 7 + length
            if len(self.buf) < total:
                return events
            raw = bytes(self.buf[:total])
            crc_rx = raw[-2] | (raw[-1] << 8)
            crc_ok = crc16(raw[:-2]) == crc_rx
            body = unstuff(raw[7:-2])
            pkt = Packet(raw, raw[4], body[0] if body else -1, body[1:], crc_ok)
            if crc_ok and body:
                events.append(("packet", pkt, self.consumed + total))
                self._drop(total)
            else:
                # A bad CRC means LEN may be wrong too: report it, then resync
                # one byte further so a good packet inside is not lost.
                events.append(("packet", pkt, self.consumed + total))
                self._drop(1)
        return events


def parse_status_stream(data):
    """Split bytes written by the emulator into status packets (for tests)."""
    parser = StreamParser()
    return [obj for kind, obj, _ in parser.feed(data) if kind == "packet"]


# ---- Fast Sync Read (0x8A) -------------------------------------------------
# e-manual, Protocol 2.0, "Fast Sync Read": the request is laid out as Sync
# Read's; the listed actuators answer with ONE status packet between them,
#   FF FF FD 00 FE LEN_L LEN_H 55 | ERR ID DATA(X) CRC | ERR ID DATA(X) CRC | ...
# LEN = 1 + n * (X + 4). The first actuator sends the header. Each CRC covers
# every byte on the line from the header up to it (earlier CRCs included),
# so the last one is the packet's CRC. No byte stuffing.

FAST_SYNC_READ_MIN_FIRMWARE = 45  # "X430/540 Series (Fw v45 or above)"


def fast_status_header(count, length):
    """Header of a Fast Sync Read reply declaring `count` sections of `length` bytes."""
    field = 1 + count * (length + 4)
    return HEADER + bytes([BROADCAST_ID, field & 0xFF, (field >> 8) & 0xFF, STATUS_INST])


def fast_status_section(line, error, dxl_id, data):
    """One actuator's section, given everything already on the line (header
    included): ERR ID DATA and the CRC over line + those bytes."""
    body = bytes([error & 0xFF, dxl_id & 0xFF]) + bytes(data)
    c = crc16(bytes(line) + body)
    return body + bytes([c & 0xFF, c >> 8])


def build_fast_status(sections, length, count=None):
    """A whole Fast Sync Read reply from [(error, id, data)] (for tests)."""
    n = len(sections) if count is None else count
    line = bytearray(fast_status_header(n, length))
    for err, dxl_id, data in sections:
        line += fast_status_section(line, err, dxl_id, data)
    return bytes(line)


def parse_fast_status(raw, length):
    """Split a Fast Sync Read reply into [(error, id, data, crc_ok)], checking
    each section's CRC against the bytes before it. Raises ValueError if the
    header is not one."""
    raw = bytes(raw)
    if len(raw) < 8 or raw[:5] != HEADER + bytes([BROADCAST_ID]) or raw[7] != STATUS_INST:
        raise ValueError("not a Fast Sync Read reply: %s" % raw[:8].hex())
    out = []
    i = 8
    step = length + 4
    while i + step <= len(raw):
        sec = raw[i:i + step]
        c = sec[-2] | sec[-1] << 8
        out.append((sec[0], sec[1], sec[2:2 + length], crc16(raw[:i + step - 2]) == c))
        i += step
    return out
