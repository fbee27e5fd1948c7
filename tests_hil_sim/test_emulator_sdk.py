"""The emulator driven by the official ROBOTIS dynamixel_sdk (Protocol 2.0).

If the SDK cannot tell it from real XH430-W210-R actuators, the firmware's
full-loop tests can trust it. Motion checks use a manual clock, so they are
exact and fast.
"""

import time

import pytest
import serial
from dynamixel_sdk import (COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, GroupBulkRead,
                           GroupBulkWrite, GroupSyncRead, GroupSyncWrite)

from xh430emu import ManualClock, WriteRefused
from xh430emu import profile as pf
from xh430emu import protocol as pr

ALERT = 0x80
ADDR = dict(model_number=0, id=7, baud=8, rdt=9, drive_mode=10, operating_mode=11,
            homing_offset=20, max_pos=48, min_pos=52, shutdown=63, torque=64, led=65,
            srl=68, registered=69, hw_error=70, p_gain=84, watchdog=98, goal_velocity=104,
            profile_acc=108, profile_vel=112, goal=116, tick=120, moving=122,
            moving_status=123, present_velocity=128, present=132)


def s32(v):
    return v - (1 << 32) if v & 0x80000000 else v


@pytest.fixture
def chain4(emulator, sdk_port):
    chain = emulator(ids=(1, 2, 3, 4), baud=1000000, clock=ManualClock())
    port, pk = sdk_port(chain, 1000000)
    return chain, port, pk


def ok(result):
    """Assert an SDK (value..., comm, error) tuple succeeded with no error."""
    assert result[-2] == COMM_SUCCESS, "comm result %d" % result[-2]
    assert result[-1] == 0, "status error 0x%02X" % result[-1]
    return result[0] if len(result) == 3 else None


# ---- identity -------------------------------------------------------------------

def test_ping_model_number_and_firmware(chain4):
    chain, port, pk = chain4
    for i in (1, 2, 3, 4):
        assert ok(pk.ping(port, i)) == 1010
    with port.silence():
        assert pk.ping(port, 5)[1] == COMM_RX_TIMEOUT  # nobody there: silence
    assert ok(pk.read2ByteTxRx(port, 3, ADDR["model_number"])) == 1010


def test_broadcast_ping_lists_every_actuator_in_id_order(chain4):
    chain, port, pk = chain4
    found, result = pk.broadcastPing(port)
    assert result == COMM_SUCCESS
    assert sorted(found) == [1, 2, 3, 4]
    assert all(v[0] == 1010 for v in found.values())
    sent = [r["id"] for r in chain.record.replies[-4:]]
    assert sent == [1, 2, 3, 4]
    # each reply after the previous one plus its Return Delay Time (500 us)
    t = [r["t_wire"] for r in chain.record.replies[-4:]]
    reply_s = 14 * 10 / 1e6
    for a, b in zip(t, t[1:]):
        assert b - a >= reply_s + 500e-6 - 1e-6


# ---- reads and writes ------------------------------------------------------------

def test_read_write_1_2_4_bytes(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 2, ADDR["led"], 1))
    assert ok(pk.read1ByteTxRx(port, 2, ADDR["led"])) == 1
    ok(pk.write2ByteTxRx(port, 2, ADDR["p_gain"], 640))
    assert ok(pk.read2ByteTxRx(port, 2, ADDR["p_gain"])) == 640
    ok(pk.write4ByteTxRx(port, 2, ADDR["profile_vel"], 12345))
    assert ok(pk.read4ByteTxRx(port, 2, ADDR["profile_vel"])) == 12345
    ok(pk.write4ByteTxRx(port, 2, ADDR["homing_offset"], (-1000) & 0xFFFFFFFF))
    assert s32(ok(pk.read4ByteTxRx(port, 2, ADDR["homing_offset"]))) == -1000
    # other actuators keep their own tables
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["led"])) == 0
    assert chain.actuator(2).read("position_p_gain") == 640
    assert chain.actuator(1).read("position_p_gain") == 800


def test_factory_defaults(chain4):
    chain, port, pk = chain4
    data, comm, err = pk.readTxRx(port, 1, 0, 71)
    assert comm == COMM_SUCCESS and err == 0
    u = lambda a, n: int.from_bytes(bytes(data[a:a + n]), "little")
    assert u(0, 2) == 1010
    assert u(9, 1) == 250 and u(11, 1) == 3 and u(68, 1) == 2 and u(63, 1) == 52
    assert u(48, 4) == 4095 and u(52, 4) == 0 and u(64, 1) == 0
    fresh = emulator_default_baud(chain)
    assert fresh == 3  # this fixture starts at 1 Mbps; the register says so


def emulator_default_baud(chain):
    return chain.actuator(1).read("baud_rate")


def test_factory_default_baud_is_57600(emulator):
    c = emulator(ids=(1,))
    assert c.actuator(1).read("baud_rate") == 1


def test_reg_write_then_action(chain4):
    chain, port, pk = chain4
    for i in (1, 2):
        ok(pk.write1ByteTxRx(port, i, ADDR["torque"], 1))
        ok(pk.regWriteTxRx(port, i, ADDR["goal"], 4, list((1000 + i).to_bytes(4, "little"))))
        assert ok(pk.read1ByteTxRx(port, i, ADDR["registered"])) == 1
        assert chain.actuator(i).goal == 2048  # not yet
    pk.action(port, pr.BROADCAST_ID)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["registered"])) == 0  # also the barrier
    assert chain.actuator(1).goal == 1001 and chain.actuator(2).goal == 1002
    chain.clock.advance(2.0)
    assert chain.actuator(2).position == 1002
    # Action with nothing registered: instruction error
    pkt = pr.build_instruction(3, pr.ACTION)
    port.clearPort()
    port.writePort(pkt)
    rx, comm = pk.rxPacket(port, False) if _set_timeout(port) else (None, None)
    assert comm == COMM_SUCCESS and rx[8] == pr.ERR_INSTRUCTION


def _set_timeout(port, ms=None):
    """The status wait of a packet sent by hand: the port's (conftest's SdkPort) unless ms."""
    port.setPacketTimeoutMillis(port.wait_ms if ms is None else ms)
    return True


def test_sync_write_and_sync_read(chain4):
    chain, port, pk = chain4
    sw = GroupSyncWrite(port, pk, ADDR["torque"], 1)
    for i in (1, 2, 3, 4):
        sw.addParam(i, [1])
    assert sw.txPacket() == COMM_SUCCESS
    goals = {1: 1000, 2: 1500, 3: 2500, 4: 3000}
    sw = GroupSyncWrite(port, pk, ADDR["goal"], 4)
    for i, g in goals.items():
        sw.addParam(i, list(g.to_bytes(4, "little")))
    assert sw.txPacket() == COMM_SUCCESS
    ok(pk.ping(port, 1))  # a round trip: the broadcast has surely been processed
    chain.clock.advance(3.0)
    sr = GroupSyncRead(port, pk, ADDR["present"], 4)
    for i in goals:
        sr.addParam(i)
    assert sr.txRxPacket() == COMM_SUCCESS
    for i, g in goals.items():
        assert sr.isAvailable(i, ADDR["present"], 4)
        assert sr.getData(i, ADDR["present"], 4) == g
    names = [x["instruction"] for x in chain.record.instructions]
    assert "sync_write" in names and "sync_read" in names
    assert chain.record.instructions_named("sync_write")[-1]["values"] == {
        "1": 1000, "2": 1500, "3": 2500, "4": 3000}


# ---- Fast Sync Read (0x8A) ---------------------------------------------------------

def _torque_goals(chain, port, pk, goals):
    sw = GroupSyncWrite(port, pk, ADDR["torque"], 1)
    for i in goals:
        sw.addParam(i, [1])
    assert sw.txPacket() == COMM_SUCCESS
    sw = GroupSyncWrite(port, pk, ADDR["goal"], 4)
    for i, g in goals.items():
        sw.addParam(i, list(g.to_bytes(4, "little")))
    assert sw.txPacket() == COMM_SUCCESS
    ok(pk.ping(port, 1))  # a round trip: the broadcast has surely been processed
    chain.clock.advance(3.0)


def test_fast_sync_read_with_the_sdk(chain4):
    """GroupSyncRead.fastSyncRead() of dynamixel_sdk 4.1.0 reads every actuator
    from the one combined packet, and the packet is the e-manual's layout."""
    chain, port, pk = chain4
    goals = {1: 1000, 2: 1500, 3: 2500, 4: 3000}
    _torque_goals(chain, port, pk, goals)
    sr = GroupSyncRead(port, pk, ADDR["present"], 4)
    for i in goals:
        sr.addParam(i)
    assert sr.fastSyncRead() == COMM_SUCCESS
    for i, g in goals.items():
        assert sr.isAvailable(i, ADDR["present"], 4)
        assert sr.getData(i, ADDR["present"], 4) == g
    assert chain.record.instructions[-1]["instruction"] == "fast_sync_read"
    assert chain.record.instructions[-1]["ids"] == [1, 2, 3, 4]
    raw = b"".join(bytes.fromhex(r["raw"]) for r in chain.record.replies[-4:])
    assert len(raw) == 8 + 4 * (4 + 4)  # 40 bytes instead of Sync Read's 60
    assert raw[:8] == bytes.fromhex("FFFFFD00FE2100 55".replace(" ", ""))
    secs = pr.parse_fast_status(raw, 4)
    assert [(e, i, int.from_bytes(d, "little"), c) for e, i, d, c in secs] == [
        (0, i, g, True) for i, g in goals.items()]


def test_fast_sync_read_matches_the_emanual_example():
    """The e-manual's example (IDs 3, 7, 4 at Present Position) byte for byte."""
    want = bytes.fromhex("FFFFFD00FE19005500 03A6000000 8408 0007 1F080000 16CA 0004 FF030000 D19E"
                         .replace(" ", ""))
    got = pr.build_fast_status([(0, 3, (166).to_bytes(4, "little")), (0, 7, (2079).to_bytes(4, "little")),
                                (0, 4, (1023).to_bytes(4, "little"))], 4)
    assert got == want
    assert [c for *_, c in pr.parse_fast_status(want, 4)] == [True, True, True]
    req = pr.build_instruction(pr.BROADCAST_ID, pr.FAST_SYNC_READ, bytes([0x84, 0, 4, 0, 3, 7, 4]))
    assert req == bytes.fromhex("FFFFFD00FE0A008A840004000307 0420F2".replace(" ", ""))


def test_fast_sync_read_servo_error_and_alert_in_sections(chain4):
    chain, port, pk = chain4
    chain.raise_hardware_error(2, "overheating")
    sr = GroupSyncRead(port, pk, ADDR["present"], 4)
    for i in (1, 2, 3):
        sr.addParam(i)
    assert sr.fastSyncRead() == COMM_SUCCESS
    secs = pr.parse_fast_status(b"".join(bytes.fromhex(r["raw"]) for r in chain.record.replies[-3:]), 4)
    assert [(e, i) for e, i, _, _ in secs] == [(0, 1), (ALERT, 2), (0, 3)]


def test_fast_sync_read_lost_or_corrupt_section(chain4):
    """A section hit on the line or lost. A byte hit on the line is heard wrong
    by the actuators after it too, so the packet's own (last) CRC covers the
    wrong byte: the SDK, which checks only that one, takes the wrong value.
    Only the section's own CRC shows it, which is why the firmware checks
    every section (tests_native/test_dxl/test_fast.cpp)."""
    chain, port, pk = chain4
    sr = GroupSyncRead(port, pk, ADDR["present"], 4)
    for i in (1, 2, 3, 4):
        sr.addParam(i)
    truth = ok(pk.read4ByteTxRx(port, 3, ADDR["present"]))
    chain.corrupt_replies(3, 1)
    assert sr.fastSyncRead() == COMM_SUCCESS
    assert sr.getData(3, ADDR["present"], 4) != truth
    secs = pr.parse_fast_status(b"".join(bytes.fromhex(r["raw"]) for r in chain.record.replies[-4:]), 4)
    # ID 3's own CRC covers what it sent; the others cover what they heard
    assert [c for *_, c in secs] == [True, True, False, True]
    assert chain.record.replies[-2]["fate"] == "corrupted"
    chain.drop_replies(2, 1)
    with port.silence():
        assert sr.fastSyncRead() in (COMM_RX_TIMEOUT, COMM_RX_CORRUPT)
    assert chain.wait_idle()          # the sections after the lost one may still be on their way
    assert [r["fate"] for r in chain.record.replies[-4:]] == ["sent", "dropped", "sent", "sent"]
    # nothing broken is left behind: the next read is whole
    assert sr.fastSyncRead() == COMM_SUCCESS


def test_fast_sync_read_needs_firmware_45(chain4):
    """An actuator with older firmware has no Fast Sync Read: it stays silent,
    and says its firmware in the ping the firmware reads at bring-up."""
    chain, port, pk = chain4
    chain.fault("firmware:2:44")
    assert pk.ping(port, 2)[0:2] == (1010, COMM_SUCCESS)
    assert ok(pk.read1ByteTxRx(port, 2, 6)) == 44
    sr = GroupSyncRead(port, pk, ADDR["present"], 4)
    for i in (1, 2, 3):
        sr.addParam(i)
    with port.silence():
        assert sr.fastSyncRead() != COMM_SUCCESS
    assert chain.wait_idle()          # ID 3's section may still be on its way
    assert [r["id"] for r in chain.record.replies[-2:]] == [1, 3]
    assert any(e["kind"] == "unsupported" and e["id"] == 2 for e in chain.record.events[-3:])
    assert sr.txRxPacket() == COMM_SUCCESS  # plain Sync Read still works


def test_bulk_write_and_bulk_read(chain4):
    chain, port, pk = chain4
    bw = GroupBulkWrite(port, pk)
    bw.addParam(1, ADDR["led"], 1, [1])
    bw.addParam(2, ADDR["p_gain"], 2, list((700).to_bytes(2, "little")))
    bw.addParam(3, ADDR["profile_vel"], 4, list((99).to_bytes(4, "little")))
    assert bw.txPacket() == COMM_SUCCESS
    br = GroupBulkRead(port, pk)
    br.addParam(1, ADDR["led"], 1)
    br.addParam(2, ADDR["p_gain"], 2)
    br.addParam(3, ADDR["profile_vel"], 4)
    br.addParam(4, ADDR["present"], 4)
    assert br.txRxPacket() == COMM_SUCCESS
    assert br.getData(1, ADDR["led"], 1) == 1
    assert br.getData(2, ADDR["p_gain"], 2) == 700
    assert br.getData(3, ADDR["profile_vel"], 4) == 99
    assert br.getData(4, ADDR["present"], 4) == 2048


# ---- error codes ------------------------------------------------------------------

def test_eeprom_locked_while_torque_on(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 1, ADDR["torque"], 1))
    comm, err = pk.write1ByteTxRx(port, 1, ADDR["rdt"], 0)
    assert comm == COMM_SUCCESS and err == pr.ERR_ACCESS
    comm, err = pk.write4ByteTxRx(port, 1, ADDR["max_pos"], 3000)
    assert err == pr.ERR_ACCESS
    assert chain.actuator(1).read("return_delay_time") == 250
    ok(pk.write1ByteTxRx(port, 1, ADDR["torque"], 0))
    ok(pk.write1ByteTxRx(port, 1, ADDR["rdt"], 0))
    assert chain.actuator(1).read("return_delay_time") == 0


def test_read_only_entries_refuse_writes(chain4):
    chain, port, pk = chain4
    assert pk.write2ByteTxRx(port, 1, ADDR["model_number"], 5)[1] == pr.ERR_ACCESS
    assert pk.write4ByteTxRx(port, 1, ADDR["present"], 5)[1] == pr.ERR_ACCESS
    assert pk.write1ByteTxRx(port, 1, ADDR["hw_error"], 0)[1] == pr.ERR_ACCESS
    assert ok(pk.read2ByteTxRx(port, 1, 0)) == 1010
    # past the end of the table (readTxRx: the SDK's read4Byte* index the
    # missing data of an error reply and raise)
    data, comm, err = pk.readTxRx(port, 1, 200, 4)
    assert comm == COMM_SUCCESS and err == pr.ERR_ACCESS


def test_out_of_range_and_wrong_length(chain4):
    chain, port, pk = chain4
    assert pk.write1ByteTxRx(port, 1, ADDR["led"], 2)[1] == pr.ERR_DATA_RANGE
    assert pk.write1ByteTxRx(port, 1, ADDR["operating_mode"], 2)[1] == pr.ERR_DATA_RANGE
    assert pk.write1ByteTxRx(port, 1, ADDR["id"], 253)[1] == pr.ERR_DATA_RANGE
    assert pk.write1ByteTxRx(port, 1, ADDR["baud"], 8)[1] == pr.ERR_DATA_RANGE
    # goal outside the position limits: data limit error
    ok(pk.write4ByteTxRx(port, 1, ADDR["max_pos"], 3000))
    assert pk.write4ByteTxRx(port, 1, ADDR["goal"], 3001)[1] == pr.ERR_DATA_LIMIT
    assert pk.write4ByteTxRx(port, 1, ADDR["goal"], 5000)[1] == pr.ERR_DATA_LIMIT
    ok(pk.write4ByteTxRx(port, 1, ADDR["goal"], 3000))
    # half of a 4-byte entry: data length error
    assert pk.write2ByteTxRx(port, 1, ADDR["goal"], 100)[1] == pr.ERR_DATA_LENGTH
    assert chain.actuator(1).goal == 3000
    # the handle refuses the same way
    with pytest.raises(WriteRefused) as e:
        chain.actuator(1).write("led", 7)
    assert e.value.error == pr.ERR_DATA_RANGE


def test_bad_crc_gets_crc_error_status_and_broadcast_silence(chain4):
    chain, port, pk = chain4
    bad = bytearray(pr.build_instruction(2, pr.PING))
    bad[-1] ^= 0xFF
    port.clearPort()
    port.writePort(bytes(bad))
    _set_timeout(port)
    rx, comm = pk.rxPacket(port, False)
    assert comm == COMM_SUCCESS and rx[4] == 2 and rx[8] == pr.ERR_CRC
    bad = bytearray(pr.build_instruction(pr.BROADCAST_ID, pr.PING))
    bad[-2] ^= 0x01
    port.writePort(bytes(bad))
    _set_timeout(port, 30)
    rx, comm = pk.rxPacket(port, False)
    assert comm == COMM_RX_TIMEOUT
    assert chain.record.events_of("crc_error")
    # and the next good packet is answered
    assert ok(pk.ping(port, 2)) == 1010


def test_unknown_instruction_gets_instruction_error(chain4):
    chain, port, pk = chain4
    port.clearPort()
    port.writePort(pr.build_instruction(1, 0x77, b"\x01"))
    _set_timeout(port)
    rx, comm = pk.rxPacket(port, False)
    assert comm == COMM_SUCCESS and rx[8] == pr.ERR_INSTRUCTION


def test_byte_stuffing_both_directions(chain4):
    chain, port, pk = chain4
    v = -131073  # little-endian FF FF FD FF: stuffed on the wire
    ok(pk.write1ByteTxRx(port, 1, ADDR["operating_mode"], 4))  # extended position
    ok(pk.write1ByteTxRx(port, 1, ADDR["torque"], 1))
    # dynamixel_sdk 4.1.0 (Python) does not stuff what it sends (addStuffing
    # rebinds a local list), so send a correctly stuffed Write ourselves
    port.clearPort()
    port.writePort(pr.build_instruction(1, pr.WRITE, bytes([116, 0]) + (v & 0xFFFFFFFF).to_bytes(4, "little")))
    _set_timeout(port)
    rx, comm = pk.rxPacket(port, False)
    assert comm == COMM_SUCCESS and rx[8] == 0
    assert chain.actuator(1).goal == v
    raw = bytes.fromhex(chain.record.instructions[-1]["raw"])
    assert b"\xff\xff\xfd\xfd" in raw
    # the SDK's unstuffed form (FF FF FD FF, LEN not counting a stuffed byte)
    # is also taken as the real part takes it: FD not followed by FD stays
    ok(pk.write4ByteTxRx(port, 1, ADDR["goal"], (v + 1) & 0xFFFFFFFF))
    ok(pk.write4ByteTxRx(port, 1, ADDR["goal"], v & 0xFFFFFFFF))
    chain.clock.advance(60.0)
    before = len(chain.record.replies)
    assert s32(ok(pk.read4ByteTxRx(port, 1, ADDR["present"]))) == v
    # the read's reply carries FF FF FD FF in its parameters: stuffed on the wire
    # (search the replies since the read: on a loaded machine a late status of
    # an earlier write can be recorded after it)
    assert any(b"\xff\xff\xfd\xfd" in bytes.fromhex(r["raw"]) for r in chain.record.replies[before - 1:])


def test_status_return_level(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 1, ADDR["srl"], 1))
    n = len(chain.record.replies)
    pk.write1ByteTxOnly(port, 1, ADDR["led"], 1)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["led"])) == 1   # reads still answered
    assert len(chain.record.replies) == n + 1                   # the write was not
    pk.write1ByteTxOnly(port, 1, ADDR["srl"], 0)
    with port.silence():
        assert pk.read1ByteTxRx(port, 1, ADDR["led"])[1] == COMM_RX_TIMEOUT
    assert ok(pk.ping(port, 1)) == 1010                         # ping always


def test_id_change_takes_effect_after_the_reply(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 4, ADDR["id"], 9))     # reply still comes from id 4
    assert chain.record.replies[-1]["id"] == 4
    with port.silence():
        assert pk.ping(port, 4)[1] == COMM_RX_TIMEOUT
    assert ok(pk.ping(port, 9)) == 1010
    assert chain.ids == (1, 2, 3, 9)


def test_factory_reset_keeps_id_and_baud_with_option_2(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 3, ADDR["rdt"], 10))
    ok(pk.factoryReset(port, 3, 0x02))
    chain.clock.advance(0.2)  # reboot time
    assert ok(pk.read1ByteTxRx(port, 3, ADDR["rdt"])) == 250
    assert chain.actuator(3).read("baud_rate") == 3


# ---- hardware errors, reboot -------------------------------------------------------

def test_shutdown_error_sets_alert_and_only_reboot_clears_it(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 2, ADDR["torque"], 1))
    chain.raise_hardware_error(2, "overload")
    value, comm, err = pk.read1ByteTxRx(port, 2, ADDR["hw_error"])
    assert comm == COMM_SUCCESS and err & ALERT and value == 0x20
    assert pk.read1ByteTxRx(port, 2, ADDR["torque"])[0] == 0           # shut down
    comm, err = pk.write1ByteTxRx(port, 2, ADDR["torque"], 1)
    assert err & ALERT and err & 0x7F == pr.ERR_RESULT_FAIL            # cannot re-enable
    assert pk.ping(port, 1)[2] == 0                                     # others unaffected
    comm, err = pk.reboot(port, 2)
    assert comm == COMM_SUCCESS
    chain.clock.advance(0.2)
    assert ok(pk.read1ByteTxRx(port, 2, ADDR["hw_error"])) == 0        # no alert any more
    ok(pk.write1ByteTxRx(port, 2, ADDR["torque"], 1))


@pytest.mark.parametrize("kind,bit,shuts", [
    ("input_voltage", 0x01, False), ("overheating", 0x04, True), ("encoder", 0x08, False),
    ("electrical_shock", 0x10, True), ("overload", 0x20, True)])
def test_every_hardware_error_kind(chain4, kind, bit, shuts):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 3, ADDR["torque"], 1))
    chain.raise_hardware_error(3, kind)
    value, comm, err = pk.read1ByteTxRx(port, 3, ADDR["hw_error"])
    assert value == bit and err & ALERT
    assert pk.read1ByteTxRx(port, 3, ADDR["torque"])[0] == (0 if shuts else 1)


def test_shutdown_mask_is_configurable(chain4):
    chain, port, pk = chain4
    ok(pk.write1ByteTxRx(port, 1, ADDR["shutdown"], 0x01))  # input voltage only
    ok(pk.write1ByteTxRx(port, 1, ADDR["torque"], 1))
    chain.raise_hardware_error(1, "input_voltage")
    assert pk.read1ByteTxRx(port, 1, ADDR["torque"])[0] == 0


# ---- motion ------------------------------------------------------------------------

def _start_move(chain, port, pk, dxl_id, goal, pv, pa, drive_mode=0):
    ok(pk.write1ByteTxRx(port, dxl_id, ADDR["drive_mode"], drive_mode))
    ok(pk.write1ByteTxRx(port, dxl_id, ADDR["torque"], 1))
    ok(pk.write4ByteTxRx(port, dxl_id, ADDR["profile_acc"], pa))
    ok(pk.write4ByteTxRx(port, dxl_id, ADDR["profile_vel"], pv))
    ok(pk.write4ByteTxRx(port, dxl_id, ADDR["goal"], goal))
    return chain.clock.now()


def test_velocity_based_trapezoid_arrives_when_predicted(chain4):
    chain, port, pk = chain4
    pv, pa, dist = 100, 20, 1000
    # e-manual: acceleration time t1 = 64 * PV / PA ms; the move then takes
    # t1 + dist / v_max, v_max = PV * 0.229 rev/min.
    t1 = 64.0 * pv / pa / 1000.0
    vmax = pv * 0.229 * 4096 / 60.0
    t_total = t1 + dist / vmax
    t0 = _start_move(chain, port, pk, 1, 2048 + dist, pv, pa)
    tol = 0.005  # 5 ms: the e-manual constant 64 is rounded (64.03)
    chain.clock.set(t0 + t1)
    assert abs(chain.actuator(1).velocity - pv) <= 1           # at cruise speed
    assert abs(chain.actuator(1).position - (2048 + vmax * t1 / 2)) <= 3
    chain.clock.set(t0 + t_total - 0.05)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["moving"])) == 1
    assert ok(pk.read4ByteTxRx(port, 1, ADDR["present"])) < 2048 + dist
    chain.clock.set(t0 + t_total + tol)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["moving"])) == 0
    assert ok(pk.read4ByteTxRx(port, 1, ADDR["present"])) == 2048 + dist
    status = ok(pk.read1ByteTxRx(port, 1, ADDR["moving_status"]))
    assert status & 0x01 and (status >> 4) == 3                # in position, trapezoid
    # the time series saw it too, with a monotonic time base
    s = chain.record.samples_for(1)
    # one sample per instruction heard: the move's writes and the five reads
    # above at least, from before the start to after the end (else the order
    # check below holds for an empty or one-sample series)
    assert len(s) >= 6 and s[0].t <= t0 and s[-1].t >= t0 + t_total, (len(s), s[:1], s[-1:])
    assert all(b.t >= a.t for a, b in zip(s, s[1:]))
    assert s[-1].present == 2048 + dist


def test_time_based_profile_takes_profile_velocity_ms(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 2, 1048, pv=1500, pa=300, drive_mode=4)
    chain.clock.set(t0 + 0.75)
    assert abs(chain.actuator(2).position - 1548) <= 2          # symmetric: halfway at T/2
    chain.clock.set(t0 + 1.45)
    assert chain.actuator(2).moving == 1
    chain.clock.set(t0 + 1.501)
    assert chain.actuator(2).moving == 0 and chain.actuator(2).position == 1048


def test_profile_velocity_zero_is_as_fast_as_the_motor(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 3, 3048, pv=0, pa=0)
    # 50 rev/min = 3413 counts/s, full speed after 15 ms
    t_fast = 1000 / pf.MOTOR_MAX_VEL + pf.MOTOR_MAX_VEL / pf.MOTOR_MAX_ACC
    chain.clock.set(t0 + t_fast - 0.02)
    assert chain.actuator(3).position < 3048
    assert abs(chain.actuator(3).velocity - 218) <= 1           # 50 rev/min in 0.229 units
    chain.clock.set(t0 + t_fast + 0.001)
    assert chain.actuator(3).position == 3048


def test_profile_acceleration_zero_is_a_rectangle_at_profile_velocity(chain4):
    # e-manual, velocity-based profile: Profile Velocity != 0 with Profile
    # Acceleration 0 is the rectangular profile: the speed steps to Profile
    # Velocity at once (as fast as the motor can) and the move takes
    # t = 64 * dpos / PV ms. Profile Velocity must not be ignored here.
    chain, port, pk = chain4
    pv, dist = 100, 1000
    t_move = 64.0 * dist / pv / 1000.0                          # 0.640 s
    vmax = pv * pf.VEL_UNIT                                     # 1563 counts/s, not the motor's 3413
    ramp = vmax / pf.MOTOR_MAX_ACC                              # 7 ms of "at once"
    t0 = _start_move(chain, port, pk, 2, 2048 + dist, pv=pv, pa=0)
    chain.clock.set(t0 + 0.3)
    a = chain.actuator(2)
    assert a.velocity == pv                                     # cruising at Profile Velocity
    assert abs(a.position - (2048 + vmax * (0.3 - ramp / 2))) <= 3
    assert (ok(pk.read1ByteTxRx(port, 2, ADDR["moving_status"])) >> 4) == pf.PROFILE_RECTANGLE
    chain.clock.set(t0 + t_move - 0.02)
    assert ok(pk.read1ByteTxRx(port, 2, ADDR["moving"])) == 1
    assert ok(pk.read4ByteTxRx(port, 2, ADDR["present"])) < 2048 + dist
    chain.clock.set(t0 + t_move + ramp + 0.005)                 # 5 ms: the e-manual's 64 is rounded
    assert ok(pk.read1ByteTxRx(port, 2, ADDR["moving"])) == 0
    assert ok(pk.read4ByteTxRx(port, 2, ADDR["present"])) == 2048 + dist


def test_new_goal_replans_from_present_velocity(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 1, 4000, pv=100, pa=20)
    chain.clock.set(t0 + 0.5)
    v_before = chain.actuator(1).velocity
    p_before = chain.actuator(1).position
    ok(pk.write4ByteTxRx(port, 1, ADDR["goal"], 3500))
    assert chain.actuator(1).velocity == v_before                # no stop first
    chain.clock.advance(0.01)
    assert chain.actuator(1).position > p_before
    chain.clock.advance(5.0)
    assert chain.actuator(1).position == 3500


@pytest.mark.parametrize("rate", [100, 1000])
def test_goal_stream_is_tracked_closely(emulator, rate):
    clock = ManualClock()
    chain = emulator(ids=(1,), baud=1000000, clock=clock, sample_rate=0)
    a = chain.actuator(1)
    a.write("torque_enable", 1)
    speed = 1500.0  # counts/s, about 22 rev/min
    goal = 2048.0
    worst_ms = 0.0
    for k in range(rate):  # one second of stream
        goal += speed / rate
        a.write("goal_position", int(round(goal)))
        clock.advance(1.0 / rate)
        if k > rate // 10:
            lag_counts = goal - a.position
            worst_ms = max(worst_ms, 1000.0 * lag_counts / speed)
    assert worst_ms <= 1000.0 / rate + 3.0, "lag %.2f ms" % worst_ms


def test_torque_off_horn_stays_and_goal_writes_are_accepted(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 4, 3048, pv=100, pa=20)
    chain.clock.set(t0 + 0.3)
    ok(pk.write1ByteTxRx(port, 4, ADDR["torque"], 0))
    p = chain.actuator(4).position
    ok(pk.write4ByteTxRx(port, 4, ADDR["goal"], 100))
    chain.clock.advance(2.0)
    assert chain.actuator(4).position == p and chain.actuator(4).velocity == 0
    assert chain.actuator(4).goal == 100


# ---- bus watchdog --------------------------------------------------------------------

def test_bus_watchdog_stops_and_locks_goal_until_cleared(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 1, 4000, pv=100, pa=20)
    ok(pk.write1ByteTxRx(port, 1, ADDR["watchdog"], 5))        # 100 ms
    chain.clock.advance(0.08)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["watchdog"])) == 5  # an instruction: timer restarts
    chain.clock.advance(0.08)
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["watchdog"])) == 5
    chain.clock.advance(0.15)                                      # silence > 100 ms
    assert ok(pk.read1ByteTxRx(port, 1, ADDR["watchdog"])) == 0xFF  # -1
    assert chain.record.events_of("bus_watchdog")
    p = chain.actuator(1).position
    assert chain.actuator(1).goal == p                             # stopped: goal := present
    assert pk.write4ByteTxRx(port, 1, ADDR["goal"], 3000)[1] == pr.ERR_DATA_RANGE
    chain.clock.advance(1.0)
    assert chain.actuator(1).position == p
    ok(pk.write1ByteTxRx(port, 1, ADDR["watchdog"], 0))
    ok(pk.write4ByteTxRx(port, 1, ADDR["goal"], 3000))
    chain.clock.advance(3.0)
    assert chain.actuator(1).position == 3000


# ---- baud --------------------------------------------------------------------------

def test_baud_change_and_line_speed_check(emulator, sdk_port):
    chain = emulator(ids=(1, 2), baud=57600, return_delay=0)
    port, pk = sdk_port(chain, 57600)
    assert ok(pk.ping(port, 1)) == 1010
    ok(pk.write1ByteTxRx(port, 1, ADDR["baud"], 3))    # answered at the old baud
    with port.silence():
        assert pk.ping(port, 1)[1] == COMM_RX_TIMEOUT   # now deaf at 57600
    assert ok(pk.ping(port, 2)) == 1010                 # id 2 still at 57600
    assert chain.record.events_of("baud_mismatch")
    assert port.setBaudRate(1000000)
    assert ok(pk.ping(port, 1)) == 1010
    with port.silence():
        assert pk.ping(port, 2)[1] == COMM_RX_TIMEOUT


def test_4_5_mbps_line_speed_is_read_with_termios2(emulator):
    chain = emulator(ids=(1,), baud=4500000, return_delay=0)
    with serial.Serial(chain.device, baudrate=4500000, timeout=0.5) as ser:
        ser.write(pr.build_instruction(1, pr.PING))
        rx = ser.read(14)
    pkts = pr.parse_status_stream(rx)
    assert len(pkts) == 1 and pkts[0].params[0] == 0
    assert chain.status()["line_baud"] == 4500000
    assert chain.record.instructions[-1]["baud"] == 4500000


# ---- bus timing ----------------------------------------------------------------------

def test_transaction_costs_wire_time_and_return_delay(emulator):
    chain = emulator(ids=(1, 2, 3, 4), baud=57600)   # RDT 250 = 500 us
    with serial.Serial(chain.device, baudrate=57600, timeout=0.5) as ser:
        times = []
        for _ in range(5):
            t = time.monotonic()
            ser.write(pr.build_instruction(1, pr.PING))
            rx = ser.read(14)
            times.append(time.monotonic() - t)
            assert len(rx) == 14
        expected = (10 + 14) * 10 / 57600.0 + 500e-6   # 4.67 ms
        assert min(times) >= expected - 0.0002
        assert min(times) < expected + 0.010
        # sync read of 4: 14-byte request + 4 x (15 bytes + RDT)
        req = pr.build_instruction(pr.BROADCAST_ID, pr.SYNC_READ, bytes([132, 0, 4, 0, 1, 2, 3, 4]))
        t = time.monotonic()
        ser.write(req)
        rx = b""
        while len(rx) < 60 and time.monotonic() - t < 0.5:
            rx += ser.read(60 - len(rx))
        dt = time.monotonic() - t
        assert len(pr.parse_status_stream(rx)) == 4
        assert dt >= (len(req) + 60) * 10 / 57600.0 + 4 * 500e-6 - 0.0002


def test_collision_is_recorded(emulator):
    chain = emulator(ids=(1, 2), baud=57600)
    with serial.Serial(chain.device, baudrate=57600, timeout=0.2) as ser:
        # the second ping is still on the wire when id 1 starts to answer
        ser.write(pr.build_instruction(1, pr.PING) + pr.build_instruction(2, pr.PING))
        ser.read(28)
    assert chain.record.collisions


def test_no_bus_timing_answers_at_once(emulator):
    chain = emulator(ids=(1,), baud=57600, bus_timing=False)
    with serial.Serial(chain.device, baudrate=57600, timeout=0.5) as ser:
        best = 1.0
        for _ in range(5):
            t = time.monotonic()
            ser.write(pr.build_instruction(1, pr.PING))
            assert len(ser.read(14)) == 14
            best = min(best, time.monotonic() - t)
    assert best < (10 + 14) * 10 / 57600.0  # faster than the wire would allow


# ---- fault injection -----------------------------------------------------------------

def test_fault_drop_replies(chain4):
    chain, port, pk = chain4
    chain.drop_replies(2, 2)
    with port.silence():
        assert pk.ping(port, 2)[1] == COMM_RX_TIMEOUT
        assert pk.ping(port, 2)[1] == COMM_RX_TIMEOUT
    assert ok(pk.ping(port, 2)) == 1010
    assert [r["fate"] for r in chain.record.replies[-3:]] == ["dropped", "dropped", "sent"]


def test_fault_corrupt_crc(chain4):
    chain, port, pk = chain4
    chain.corrupt_replies(3, 1)
    assert pk.ping(port, 3)[1] == COMM_RX_CORRUPT
    assert ok(pk.ping(port, 3)) == 1010


def test_fault_latency(emulator, sdk_port):
    chain = emulator(ids=(1,), baud=1000000, return_delay=0)
    port, pk = sdk_port(chain, 1000000)
    chain.set_latency(1, 0.015)
    assert ok(pk.ping(port, 1)) == 1010          # the SDK waits long enough
    port.closePort()
    # timed with a plain serial port (the SDK's tcflush costs milliseconds on a pty)
    with serial.Serial(chain.device, baudrate=1000000, timeout=0.5) as ser:
        t = time.monotonic()
        ser.write(pr.build_instruction(1, pr.PING))
        assert len(ser.read(14)) == 14
        assert time.monotonic() - t >= 0.015
        chain.fault("latency:1:0")
        best = 1.0
        for _ in range(3):
            t = time.monotonic()
            ser.write(pr.build_instruction(1, pr.PING))
            assert len(ser.read(14)) == 14
            best = min(best, time.monotonic() - t)
        assert best < 0.010
    r = chain.record.replies
    assert r[-4]["t_wire"] - chain.record.instructions[-4]["t_wire"] >= 0.015


def test_fault_remove_and_restore(chain4):
    chain, port, pk = chain4
    chain.remove(4)
    with port.silence():
        assert pk.ping(port, 4)[1] == COMM_RX_TIMEOUT
    found, _ = pk.broadcastPing(port)
    assert sorted(found) == [1, 2, 3]
    chain.restore(4)
    assert ok(pk.ping(port, 4)) == 1010


def test_fault_blocked_horn_never_arrives(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 2, 3048, pv=100, pa=20)
    chain.clock.set(t0 + 0.3)
    chain.block(2, overload_after=2.0)
    p = chain.actuator(2).position
    chain.clock.advance(1.5)
    assert ok(pk.read4ByteTxRx(port, 2, ADDR["present"])) == p != 3048
    assert ok(pk.read1ByteTxRx(port, 2, ADDR["moving_status"])) & 0x08  # following error
    assert chain.actuator(2).read("present_current") > 0
    chain.clock.advance(1.0)                       # stalled for > 2 s: overload
    value, comm, err = pk.read1ByteTxRx(port, 2, ADDR["hw_error"])
    assert value == 0x20 and err & ALERT
    chain.unblock(2)


def test_fault_unblock_moves_on(chain4):
    chain, port, pk = chain4
    t0 = _start_move(chain, port, pk, 2, 3048, pv=100, pa=20)
    chain.block(2)
    chain.clock.advance(2.0)
    assert chain.actuator(2).position == 2048
    chain.unblock(2)
    chain.clock.advance(2.0)
    assert chain.actuator(2).position == 3048


def test_fault_specs_as_text(emulator):
    chain = emulator(ids=(1, 2), faults=("drop:1:2", "latency:2:5"))
    a1 = [e for e in chain.record.events if e["kind"] == "fault"]
    assert len(a1) == 2
    chain.fault("hwerror:2:overheating")
    assert chain.actuator(2).read("hardware_error_status") == 0x04
    chain.fault("block:1:1000")
    assert chain.actuator(1).position == 1000
    with pytest.raises(ValueError):
        chain.fault("explode:1")
    with pytest.raises(ValueError):
        chain.fault("hwerror:1:lightning")
