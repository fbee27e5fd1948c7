"""The short fault campaign (part of `make test`): a dozen seeded runs of
tests_hil_sim/campaign.py through one rig, one of each main fault kind, each
judged on every invariant of the full campaign (detection with the right ID
and cause, safe stop, goal limits, the store and the card, liveness). The
long campaign and the soak are for `make bench`:

    .venv/bin/python tests_hil_sim/campaign.py --runs 200 --seed 1
    .venv/bin/python tests_hil_sim/campaign.py --soak 500

PERSEUS_CAMPAIGN_SEED=N picks another master seed (the seeds of the runs are
printed, and a failing run can be replayed with campaign.py --replay SEED
--kind KIND).

Regression runs for firmware findings of the campaign are below, each with
the seed and the campaign's description.
"""

import os
import re

import pytest

import campaign

SEED = int(os.environ.get("PERSEUS_CAMPAIGN_SEED", "20240607"))

# One of each kind that must hold today (latency_large has its own test below).
SHORT_KINDS = ("clean", "drop_short", "drop_trip", "corrupt_trip", "hwerror", "remove", "block",
               "stop", "upload_cut", "upload_badcrc", "upload_invalid", "auth_wrongkey", "auth_replay")
SHORT_TRAJ_MS = (1000, 1400)
RETRIES = 5               # a motion run the host spoiled is run again up to this often


def _binary():
    b = campaign.rig.default_binary()
    if not os.path.exists(b):
        pytest.skip("%s is not built (make native)" % b)
    return b


def _explain(res):
    return "\n".join(["%s" % res.table()] + ["run %d seed=%d %s: %s" % (o.index, o.seed, o.kind, p)
                                              for o, p in res.problems])


def test_short_campaign_every_fault_detected_and_survived():
    seeds = campaign.run_seeds(len(SHORT_KINDS), SEED)
    run_list = list(zip(seeds, SHORT_KINDS))
    lines = []
    res = campaign.run_campaign(0, SEED, binary=_binary(), log=lines.append, traj_ms=SHORT_TRAJ_MS,
                                run_list=run_list, retries=RETRIES)
    print("\n".join(lines))
    assert len(res.outcomes) == len(run_list)
    assert not res.problems, _explain(res)
    # every run is judged: one the loaded host spoiled is run again (up to
    # RETRIES times), never waved through as a pass (issue 14)
    spoiled = [o for o in res.outcomes if o.inconclusive]
    assert not spoiled, "runs still inconclusive after %d retries: %s\n%s" % (
        RETRIES, ["%s seed=%d" % (o.kind, o.seed) for o in spoiled], _explain(res))
    for o in res.outcomes:
        if o.must_detect:
            assert o.detected, "%s (seed %d) not detected: %s" % (o.kind, o.seed, o.end)
    assert not res.stats["fw_deaths"], res.stats


def test_campaign_catches_a_broken_invariant():
    """The judge itself: goals beyond a limit and a damaged store are reported."""
    writes = [(0.0, {1: 1023, 2: 2048, 3: 3073, 4: 1025}, "sync_write"),
              (0.01, {4: 2050}, "write"), (0.02, {1: 1024, 2: 3072, 3: 2048, 4: 1025 + 1024}, "sync_write")]
    bad = campaign.limit_problems(writes)
    assert len(bad) == 3, bad
    assert any("id 1" in b for b in bad) and any("id 3" in b for b in bad) and any("id 4" in b for b in bad)
    # a slot file: committed, then with one content byte changed
    import struct
    import zlib
    content = b"PTRJ 1\nend\n"

    def record(magic, seq=3, length=len(content)):
        r = struct.pack("<4sIII", magic, seq, length, zlib.crc32(content))
        return r + struct.pack("<I", zlib.crc32(r))
    slot = record(b"PTH2") + content + record(b"PTC2")
    assert campaign.parse_slot(slot) == (3, content)
    assert campaign.parse_slot(b"X" + slot[1:]) is None
    assert campaign.parse_slot(slot[:-1]) is None
    assert campaign.parse_slot(record(b"PTH2") + content + record(b"PTC2", seq=4)) is None
    assert campaign.parse_slot(record(b"PTH2") + content + b"x" + record(b"PTC2")) is None
    old = content + record(b"PTS1")  # a slot from before the header
    assert campaign.parse_slot(old) == (3, content)
    assert campaign.parse_slot(old[:-1]) is None
    # the host checker's verdict the upload runs compare with
    data, _t = campaign.make_motion_traj(campaign.random.Random(1), "U0", 1200)
    assert campaign.host_accepts(data)
    assert not campaign.host_accepts(data.replace(b"end", b"edn"))
    assert not campaign.host_accepts(data.replace(b"waypoints ", b"waypoints 9"))


# --- regression runs for the campaign's findings ------------------------------

# campaign --runs 200 --seed 1 and --seed 3: e.g. seed 1247370366 (id 2, 44 ms) and
# 1300515102 (id 3, 42 ms) were reported as channel=R0 id=1 cause="no reply".
LATE_REPLY_RUNS = [(1247370366, "latency_large"), (1300515102, "latency_large")]


@pytest.fixture(scope="module")
def late_replies():
    return campaign.run_campaign(0, SEED, binary=_binary(), log=lambda *a: None, traj_ms=SHORT_TRAJ_MS,
                                 run_list=LATE_REPLY_RUNS)


def test_regression_late_replies_stop_the_arm_safely(late_replies):
    """Whatever the firmware names, a servo answering too late ends the run, the
    arm holds, nothing is lost."""
    res = late_replies
    assert not [p for o in res.outcomes for p in o.problems], _explain(res)
    for o in res.outcomes:
        assert o.end and o.end.startswith("run failed") and ("no reply" in o.end or "corrupt" in o.end
                                                             or "stale" in o.end), o.end


# Whether the late actuator is named must not depend on host timing: the same
# two faults on the simulated-clock rig (simclock_rig.py), where the firmware's
# clock and the emulator's replies move with the wire model only, injected at
# the 50th goal write of the run, with Sync Read and with Fast Sync Read. Both
# seeds' faults (id 2 44 ms, id 3 42 ms)
# used to be non-strict xfails on the real-time rig (finding F1: the late
# packet taken as the next transaction's reply, R0 blamed), passing whatever
# happened.
# With Sync Read (one status packet each, in turn) the late packet meets a later
# transaction: the F1 mechanism itself; with Fast Sync Read it delays the combined packet.
LATE_REPLY_FAULTS = [(2, 44, "sync"), (3, 42, "sync"), (2, 44, "fast"), (3, 42, "fast")]


@pytest.mark.parametrize("dxl_id,ms,read", LATE_REPLY_FAULTS,
                         ids=["id2-44ms-sync", "id3-42ms-sync", "id2-44ms-fast", "id3-42ms-fast"])
def test_regression_late_replies_name_the_slow_actuator(tmp_path, dxl_id, ms, read):
    import time
    import simclock_rig as sr
    from perseus import trajectory as trj
    r = sr.SimRig(str(tmp_path / "sim"), control_hz=100, read=read, binary=_binary())
    try:
        r.start()
        link = r.link()
        from loop_util import fixture_torque_lines
        late = sr.swing(3000, name="LATE")
        link.upload("LATE", trj.write_ptrj(late, comments=fixture_torque_lines(late)).encode(), timeout=60)
        n0 = len(r.chain.record.instructions)

        def goal_writes(chain, _t):
            return sum(1 for i in chain.record.instructions[n0:] if i["instruction"] == "sync_write"
                       and i["address"] == sr.GOAL_POSITION) >= 50
        r.chain.when(goal_writes, lambda chain: chain.set_latency(dxl_id, ms / 1000.0))
        assert link.command("run LATE smooth", timeout=20).ok
        end, deadline = None, time.monotonic() + 120
        while end is None and time.monotonic() < deadline:
            ev = link.read_event(timeout=1.0)
            if ev is not None and ev.kind == "*" and re.match(r"run (finished|stopped|failed)", ev.text):
                end = ev.text
        link.close()
    finally:
        r.stop()
    injected = [e for e in r.chain.record.events if e["kind"] == "fault" and e["id"] == dxl_id]
    assert injected, "the latency was never injected (fewer than 50 goal writes?)"
    assert end is not None and end.startswith("run failed"), end
    f = campaign.fields(end)
    assert f.get("id") == str(dxl_id) and f.get("channel") == "R%d" % (dxl_id - 1), (
        "replies of id %d %d ms late reported as: %s" % (dxl_id, ms, end))
