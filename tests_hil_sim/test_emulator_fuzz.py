"""Random bytes and malformed packets (seeded): the emulator stays up and
answers the next good packet correctly."""

import random

import pytest
import serial

from xh430emu import protocol as pr

SEEDS = (1, 2, 3)


def _good_ping(ser, chain, dxl_id=1):
    """Send a ping (after the wire settles); return the parsed status packets."""
    assert chain.wait_idle(1.0)
    ser.reset_input_buffer()
    ser.write(pr.build_instruction(dxl_id, pr.PING))
    rx = _read(ser, 14)
    return pr.parse_status_stream(rx)


def _read(ser, n, timeout=5.0):
    """n bytes of an answer that must come: a generous wait (read returns as soon
    as they are there), since a loaded host may run the emulator late."""
    kept, ser.timeout = ser.timeout, timeout
    try:
        return ser.read(n)
    finally:
        ser.timeout = kept


def _check_alive(ser, chain):
    pkts = _good_ping(ser, chain)
    assert len(pkts) == 1, "no answer to a good ping"
    st = pkts[0]
    assert st.id == 1 and st.inst == 0x55 and st.params[0] & 0x7F == 0
    assert st.params[1:] == bytes([0xF2, 0x03, 46])  # model 1010, firmware
    # and a read returns what the actuator really holds
    ser.write(pr.build_instruction(1, pr.READ, bytes([132, 0, 4, 0])))
    rd = pr.parse_status_stream(_read(ser, 15))
    assert len(rd) == 1
    assert int.from_bytes(rd[0].params[1:5], "little", signed=True) == chain.actuator(1).position


def _mutations(rng):
    """Malformed variants of valid instruction packets."""
    base = [
        pr.build_instruction(1, pr.PING),
        pr.build_instruction(1, pr.READ, bytes([132, 0, 4, 0])),
        pr.build_instruction(2, pr.WRITE, bytes([65, 0, 1])),
        pr.build_instruction(pr.BROADCAST_ID, pr.SYNC_READ, bytes([132, 0, 4, 0, 1, 2])),
        pr.build_instruction(pr.BROADCAST_ID, pr.BULK_READ, bytes([1, 132, 0, 4, 0, 2, 122, 0, 1, 0])),
        pr.build_instruction(pr.BROADCAST_ID, pr.SYNC_WRITE, bytes([65, 0, 1, 0, 1, 1, 2, 0])),
    ]
    pkt = bytearray(rng.choice(base))
    kind = rng.randrange(7)
    if kind == 0:      # flip a bit anywhere
        i = rng.randrange(len(pkt))
        pkt[i] ^= 1 << rng.randrange(8)
    elif kind == 1:    # truncate
        pkt = pkt[:rng.randrange(1, len(pkt))]
    elif kind == 2:    # random LEN field with a correct CRC over the lie
        body = bytes(pkt[7:-2])
        n = rng.choice([0, 1, 2, 3, rng.randrange(4, 1100), 0xFFFF])
        head = bytes(pkt[:5]) + bytes([n & 0xFF, n >> 8])
        raw = head + body
        c = pr.crc16(raw)
        pkt = bytearray(raw + bytes([c & 0xFF, c >> 8]))
    elif kind == 3:    # junk inserted in the middle
        i = rng.randrange(len(pkt))
        pkt[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 6)))
    elif kind == 4:    # a header inside the header
        pkt = bytearray(pr.HEADER[:rng.randrange(1, 4)]) + pkt
    elif kind == 5:    # valid CRC, random instruction and params to an absent id
        params = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 20)))
        pkt = bytearray(pr.build_instruction(rng.randrange(100, 200), rng.randrange(256), params))
    else:              # valid CRC, malformed params to a present actuator
        inst = rng.choice([pr.READ, pr.WRITE, pr.SYNC_READ, pr.SYNC_WRITE, pr.BULK_READ,
                           pr.BULK_WRITE, pr.CLEAR, pr.FACTORY_RESET, 0x00, 0x55, 0xFF])
        params = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 3)))
        dest = pr.BROADCAST_ID if inst in (pr.SYNC_READ, pr.SYNC_WRITE, pr.BULK_READ,
                                           pr.BULK_WRITE) else 2
        if inst == pr.FACTORY_RESET:
            params = bytes([rng.choice([0x00, 0x03, 0x7F])]) + params  # invalid options only
        pkt = bytearray(pr.build_instruction(dest, inst, params))
    return bytes(pkt)


@pytest.mark.parametrize("seed", SEEDS)
def test_random_bytes_then_good_packet(emulator, seed):
    rng = random.Random(seed)
    chain = emulator(ids=(1, 2), baud=1000000, bus_timing=False)
    chain.actuator(1).write("torque_enable", 1)  # EEPROM (id, baud) locked
    with serial.Serial(chain.device, baudrate=1000000, timeout=0.3) as ser:
        for _ in range(20):
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            if rng.random() < 0.3:
                junk += pr.HEADER  # leave a half packet open
            ser.write(junk)
            _check_alive(ser, chain)
    assert chain.record.events_of("garbage")


@pytest.mark.parametrize("seed", SEEDS)
def test_malformed_packets_then_good_packet(emulator, seed):
    rng = random.Random(100 + seed)
    chain = emulator(ids=(1, 2), baud=1000000, bus_timing=False)
    chain.actuator(1).write("torque_enable", 1)
    with serial.Serial(chain.device, baudrate=1000000, timeout=0.3) as ser:
        for _ in range(40):
            ser.write(b"".join(_mutations(rng) for _ in range(rng.randrange(1, 4))))
            _check_alive(ser, chain)
    assert chain.actuator(2).read("id") == 2 and chain.actuator(2).read("baud_rate") == 3


def test_fuzz_with_bus_timing(emulator):
    rng = random.Random(7)
    chain = emulator(ids=(1, 2, 3, 4), baud=1000000, return_delay=0)
    with serial.Serial(chain.device, baudrate=1000000, timeout=0.3) as ser:
        for _ in range(15):
            ser.write(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200))) + _mutations(rng))
            _check_alive(ser, chain)


def test_good_packet_after_stream_cut_mid_packet(emulator):
    chain = emulator(ids=(1,), baud=1000000, bus_timing=False)
    with serial.Serial(chain.device, baudrate=1000000, timeout=0.3) as ser:
        # a header claiming 300 bytes, then silence: dropped after the idle time-out
        ser.write(pr.HEADER + bytes([1, 44, 1, 2]))
        _check_alive(ser, chain)
        # the same header immediately followed by a good ping: the ping is
        # swallowed as payload, the bad CRC makes the parser resync, and the
        # embedded ping is still found
        ser.write(pr.HEADER + bytes([1, 20, 0, 2]) + pr.build_instruction(1, pr.PING) + bytes(11))
        pkts = pr.parse_status_stream(ser.read(28))
        assert any(p.id == 1 and p.params[0] == 0 and len(p.params) == 4 for p in pkts)
