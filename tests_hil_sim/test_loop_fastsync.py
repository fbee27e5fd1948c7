"""Full loop: the firmware reads the chain with Fast Sync Read (0x8A) when every
actuator's firmware has it (45 on, read at bring-up from the ping), falls back
to Sync Read otherwise, and says which in `status`. The emulator answers the
combined packet as the e-manual describes (host_tools/xh430emu/fast_sync.py)."""

import time

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)


FEEDBACK_FIRST, FEEDBACK_LEN = 126, 10   # Present Current, Velocity, Position: the chain's periodic block


def _periodic_reads(rec, since):
    return [i for i in rec.instructions if i["t"] >= since and i["instruction"] in ("sync_read", "fast_sync_read")
            and i["address"] == FEEDBACK_FIRST]


def _status_line0(link):
    st = link.command("status", timeout=10)
    assert st.ok, st.text
    return st.data[0]


def test_fast_sync_read_when_every_firmware_has_it(loop_rig):  # noqa: F811
    r = loop_rig()
    link = r.link()
    assert "bus_read=fast_sync" in _status_line0(link)
    t0 = time.monotonic()
    rec = lu.wait_record(r.chain, lambda rec: len(_periodic_reads(rec, t0)) >= 20, 20, "20 periodic reads")
    reads = _periodic_reads(rec, t0)
    assert all(i["instruction"] == "fast_sync_read" for i in reads), set(i["instruction"] for i in reads)
    assert all(i["ids"] == [1, 2, 3, 4] and i["length"] == FEEDBACK_LEN for i in reads)
    # one combined packet per read: sections of ERR ID DATA CRC(2), the first
    # carrying the 8-byte header: 8 + 4 x 14 = 64 bytes from the four of them
    section = 4 + FEEDBACK_LEN
    sizes = [len(bytes.fromhex(x["raw"])) for x in rec.replies if x["t"] >= t0]
    assert sizes and set(sizes) <= {8 + section, section}, set(sizes)
    # the positions arrive: every channel's last reply is ok. The Python
    # emulator answers on host time, so on a loaded machine one reply may come
    # after its deadline (reply=bad, misses=1 for that exchange): the
    # exchanges go on, and within a few seconds a status shows all four ok.
    deadline = time.monotonic() + 15
    while True:
        st = link.command("status", timeout=10)
        lines = {ch: [x for x in st.data if x.startswith(ch + " id=")] for ch in ("R0", "R1", "R2", "GRIP")}
        if all(v and "reply=ok" in v[0] for v in lines.values()):
            break
        assert time.monotonic() < deadline, st.data
        time.sleep(0.05)  # the next exchanges, before asking again


def test_sync_read_when_one_firmware_is_older(loop_rig):  # noqa: F811
    r = loop_rig(emulator_args=["--fault", "firmware:3:44"])
    link = r.link()
    line = _status_line0(link)
    assert "bus_read=sync (R2 firmware 44 < 45)" in line, line
    t0 = time.monotonic()
    rec = lu.wait_record(r.chain, lambda rec: len(_periodic_reads(rec, t0)) >= 20, 20, "20 periodic reads")
    assert all(i["instruction"] == "sync_read" for i in _periodic_reads(rec, t0))
    assert not [e for e in rec.events if e["kind"] == "unsupported" and e["t"] >= t0]

# A corrupt or lost section blamed on its own actuator in the full loop:
# test_loop_faults.py (crc-burst, removed) runs with Fast Sync Read, the
# emulator's default firmware being 46.
