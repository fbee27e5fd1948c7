"""The virtual Due's control interrupt per cycle kind (tools/virtual_due/cycle_kinds.py): what
a cycle put on the bus is read from the bytes (Protocol 2.0 packets, checked here against
packets built by the emulator's own encoder), and each entry-to-exit time is filed under what
the cycle before sent and what it sent. Pure Python: runs everywhere."""
from virtual_due.cycle_kinds import CycleKinds, packet_names
from xh430emu import protocol


def pkt(id_, inst, params):
    return protocol.build_instruction(id_, inst, bytes(params))


def test_the_instructions_of_a_burst_are_read_from_its_packets():
    sync_write = pkt(0xFE, 0x83, [116, 0, 4, 0] + [1, 0, 8, 0, 0] * 4)
    fast = pkt(0xFE, 0x8A, [126, 0, 10, 0, 1, 2, 3, 4])
    assert packet_names(sync_write + fast) == ["sync write", "fast sync read"]
    assert packet_names(pkt(3, 0x02, [9, 0, 23, 0])) == ["read"]
    assert packet_names(pkt(3, 0x03, [64, 0, 1])) == ["torque write"]
    assert packet_names(pkt(3, 0x03, [116, 0, 0, 8, 0, 0])) == ["write"]
    assert packet_names(pkt(1, 0x01, [])) == ["ping"]
    assert packet_names(b"\x00\x01garbage") == []


def test_a_byte_stuffed_parameter_does_not_end_the_packet_early():
    # FF FF FD in the parameters is sent as FF FF FD FD: the length counts the stuffed bytes
    stuffed = pkt(0xFE, 0x83, [116, 0, 4, 0, 1, 0xFF, 0xFF, 0xFD, 0x00, 2, 0, 8, 0, 0])
    assert b"\xff\xff\xfd\xfd" in stuffed
    assert packet_names(stuffed + pkt(2, 0x01, [])) == ["sync write", "ping"]


def test_each_entry_is_filed_under_what_came_before_and_what_it_sent():
    k = CycleKinds()
    sent = [pkt(1, 0x02, [9, 0, 23, 0]), pkt(2, 0x02, [9, 0, 23, 0]), None,
            pkt(0xFE, 0x8A, [126, 0, 10, 0, 1, 2, 3, 4])]
    lengths = [5000, 7000, 1000, 3000]
    t = 0
    for data, d in zip(sent, lengths):
        k.enter(t)
        seq = k.open_seq
        k.exit(t + d)
        if data is not None:
            k.burst(seq, data)   # the transmission ends after the interrupt
        t += 84000
    rows = {kind: (n, longest) for kind, n, longest, _ in k.table()}
    assert rows == {"start -> read": (1, 5000), "read -> read": (1, 7000), "read -> nothing": (1, 1000),
                    "nothing -> fast sync read": (1, 3000)}
    # the longest of a kind is kept, with when it began
    k2 = CycleKinds()
    for d in (100, 900, 300):
        k2.enter(0)
        k2.exit(d)
    (kind, n, longest, at), = [r for r in k2.table() if r[0] == "nothing -> nothing"]
    assert (n, longest) == (2, 900)


def test_a_burst_begun_outside_the_interrupt_counts_for_no_cycle():
    k = CycleKinds()
    k.enter(0)
    k.exit(10)
    k.burst(None, pkt(1, 0x01, []))
    assert [r[0] for r in k.table()] == ["start -> nothing"]
