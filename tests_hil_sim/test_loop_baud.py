"""Full loop: the chain starts at 57600 baud with a 20 Hz control cycle;
`baud 1000000` moves every actuator and the port, a run works at the new
rate, `baud 57600` moves it back. Judged on the line rate the emulator saw
for each instruction and on the actuators' Baud Rate registers."""

import time

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)

BAUD_CODE = {57600: 1, 1000000: 3}


def _settled_traffic(r, t_from, what):
    """Instructions the emulator heard from t_from on, once 0.5 s of them exist."""
    rec = lu.wait_record(r.chain, lambda rec: rec.instructions and rec.instructions[-1]["t"] > t_from + 0.5,
                         20, what)
    return [i for i in rec.instructions if i["t"] >= t_from]


def _assert_chain_at(r, link, baud, t_from):
    heard = _settled_traffic(r, t_from, "bus traffic at %d baud" % baud)
    wrong = [(i["instruction"], i["baud"]) for i in heard if i["baud"] != baud]
    assert not wrong, "instructions at another rate than %d: %s" % (baud, wrong[:5])
    deaf = [i["instruction"] for i in heard if i["id"] == 254 and set(i["heard_by"]) != set(lu.IDS)]
    assert not deaf, "broadcasts not heard by every actuator at %d baud: %s" % (baud, deaf[:5])
    for dxl_id in lu.IDS:
        assert r.chain.actuator(dxl_id).read("baud_rate") == BAUD_CODE[baud], dxl_id
    st = link.command("status", timeout=10)
    assert "chain=online baud=%d" % baud in st.data[0], st.data[0]


def _move(link, baud):
    rep = link.command("baud %d" % baud, timeout=30)
    t = time.monotonic()
    assert rep.ok and "now %d baud" % baud in rep.text, rep.line
    return t


def test_baud_change_moves_the_chain_and_back(loop_rig):  # noqa: F811
    r = loop_rig(baud=57600, control_hz=20, positions=lu.push_start_positions())
    assert r.fw.period_us == 50000, r.fw.period_us
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    _assert_chain_at(r, link, 57600, r.chain.record.instructions[0]["t"])

    t_fast = _move(link, 1000000)
    _assert_chain_at(r, link, 1000000, t_fast)

    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
    assert res.outcome == "finished", res.end
    # the end line comes over the link, the goals over the bus: read the
    # record once it holds the traffic from after the end line arrived
    goals = lu.sync_goals(lu.record_after(r.chain, time.monotonic()), res.t_cmd)
    last = lu.to_bus(lu.trj.read(lu.preset("push")).counts[-1])
    assert goals and goals[-1][1] == tuple(last[i] for i in lu.IDS), goals[-1:]
    fast = [i for i in r.chain.record.instructions if i["t"] >= res.t_cmd and i["instruction"] == "sync_write"]
    assert fast and all(i["baud"] == 1000000 for i in fast)
    # 20 Hz: about 40 goal writes for the 2 s trajectory, not 100 Hz's 200
    assert 30 <= len(goals) <= 120, len(goals)

    t_slow = _move(link, 57600)
    _assert_chain_at(r, link, 57600, t_slow)
