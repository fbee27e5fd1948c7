"""Full loop: faults of one actuator in the middle of a run are reported with
its ID within 100 ms of emulated time, the run ends, nothing hangs and the
firmware keeps answering.

How the reaction is measured: from the emulator's record of the injection
(its `fault` event for remove / corrupt, its `hardware_error` event for the
overload) to the firmware's reaction on the wire: the hold write (a Sync
Write of Goal Position) that the failing cycle sends, i.e. the last goal
write of the run. It is judged in control cycles, the Sync Reads the
emulator heard in between: a fault is declared at the (max_missed + 1)th
bad reply in a row, so the hold must follow within max_missed + 3 reads
(the one in flight at the injection, the misses, the cycle that acts). At
the default 100 Hz that is 60 ms; the time (CLOCK_MONOTONIC, shared by the
emulator, the firmware and this test) is printed, with a generous bound,
because a loaded host stretches cycles (CI's machine is shared; the 100 ms
figure is `make bench`'s). The arrival of the `* run failed` event here is
printed too (it adds the slow loop and TCP).
"""

import os
import signal
import time

import pytest

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)

MAX_MISSED = 3              # PERSEUS_MAX_MISSED_REPLIES, the rig's default
REACTION_READS = MAX_MISSED + 3
REACTION_S = 1.0            # sanity bound in host time, however loaded the host


def _mid_run(loop_rig):  # noqa: F811
    r = loop_rig(positions=lu.push_start_positions())
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    t_cmd, seen = lu.run_to_waypoint(link, "PUSH", 5)
    return r, link, t_cmd, seen


def _inject(chain, kind):
    """Apply the fault; (actuator id, kind of the record event that marks it)."""
    if kind == "removed":
        chain.remove(2)
        return 2, "fault"
    if kind == "crc-burst":
        chain.corrupt_replies(2, 20)
        return 2, "fault"
    chain.raise_hardware_error(3, "overload")
    return 3, "hardware_error"


@pytest.mark.parametrize("kind", ["removed", "crc-burst", "overload"])
def test_fault_mid_run_is_reported_with_the_actuator_id(loop_rig, kind):  # noqa: F811
    r, link, t_cmd, seen = _mid_run(loop_rig)
    dxl_id, event_kind = _inject(r.chain, kind)
    end = lu.wait_event(link, r"^run (finished|stopped|failed)", 20, seen)
    t_event = time.monotonic()
    f = lu.fields(end)
    assert end.startswith("run failed name=PUSH"), end
    assert f.get("id") == str(dxl_id), "the failure does not name id %d: %s" % (dxl_id, end)
    assert f.get("channel") == "R%d" % (dxl_id - 1), end

    rec = lu.wait_record(r.chain, lambda rec: rec.instructions and rec.instructions[-1]["t"] > t_event + 0.2,
                         10, "bus traffic after the failure")
    marks = [e for e in rec.events if e["kind"] == event_kind and e["id"] == dxl_id and e["t"] >= t_cmd]
    assert marks, "the emulator recorded no %s event for id %d" % (event_kind, dxl_id)
    t_inj = marks[0]["t"]
    goals = [i["t_wire"] for i in rec.instructions
             if i["instruction"] == "sync_write" and i["address"] == lu.GOAL_POSITION and i["t"] >= t_cmd]
    t_react = goals[-1]
    reads = [i for i in lu.periodic_reads(rec, t0=t_inj) if i["t"] < t_react]
    # the count below is only a check if the reads are there to count (issue 25:
    # periodic_reads returning nothing passed it): the run's reads before the
    # injection at a quarter of the control rate at least, however loaded the host
    before = [i for i in lu.periodic_reads(rec, t0=t_cmd) if i["t"] < t_inj]
    expected = (t_inj - t_cmd) * r.control_hz
    assert len(before) >= max(10, 0.25 * expected), "%d periodic reads in the %.2f s of the run before the " \
        "injection (%.0f at %d Hz)" % (len(before), t_inj - t_cmd, expected, r.control_hz)
    if kind != "overload":
        # a lost or corrupt reply is a miss: the fault needs MAX_MISSED + 1 bad
        # replies in a row, of which only the read in flight at the injection came before it
        assert len(reads) >= MAX_MISSED, "the hold came %d reads after the injection of %s: before %d misses" % (
            len(reads), kind, MAX_MISSED + 1)
    print("%s: hold write %.1f ms and %d control cycles after the injection, event here after %.1f ms" % (
        kind, (t_react - t_inj) * 1e3, len(reads), (t_event - t_inj) * 1e3))
    assert t_react > t_inj, "the run's goals stopped before the fault was injected"
    assert len(reads) <= REACTION_READS, "reaction %d control cycles (%.1f ms) after the injection of %s" % (
        len(reads), (t_react - t_inj) * 1e3, kind)
    assert t_react - t_inj <= REACTION_S, "reaction %.1f ms after the injection of %s" % (
        (t_react - t_inj) * 1e3, kind)

    # the run is over: no goal changes after the hold, the firmware answers
    st = link.command("status", timeout=10)
    assert any(line.startswith("last_run=PUSH result=failed") for line in st.data), st.data
    phase = [line.split()[0] for line in st.data if line.startswith("phase=")]
    assert phase and phase[0] not in ("phase=approach", "phase=smooth", "phase=step"), st.data
    assert link.command("list", timeout=10).ok
    if kind == "removed":
        r1 = [line for line in st.data if line.startswith("R1 id=2")]
        assert r1 and "reply=bad" in r1[0], st.data


def test_run_after_bus_watchdog_trip(loop_rig):  # noqa: F811
    """A host stall longer than the servos' bus watchdog (200 ms) while torque
    is on trips it: the servos stop and refuse goal writes until Bus Watchdog
    is written 0. The next run must either re-arm it and move, or be refused
    naming the watchdog; sending goals the servos ignore is the bug."""
    r = loop_rig(positions=lu.push_start_positions())
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    assert link.command("torque on", timeout=20).ok
    # the firmware process stops (a stall of the host), the servos' watchdog trips
    os.kill(r.fw.proc.pid, signal.SIGSTOP)
    try:
        lu.wait_record(r.chain, lambda rec: len(rec.events_of("bus_watchdog")) >= 4, 10,
                       "bus watchdog of all four actuators")
    finally:
        os.kill(r.fw.proc.pid, signal.SIGCONT)
    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60, retries=0)
    refused = [e for e in r.chain.record.events if e["kind"] == "write_refused" and e["t"] >= res.t_cmd]
    if res.outcome == "finished":
        assert not refused, "finished, but the servos refused %d goal writes" % len(refused)
        return
    assert "watchdog" in res.end, (
        "after a bus watchdog trip the run %s without naming it (%d goal writes refused by the servos "
        "since the run started): %s" % (res.outcome, len(refused), res.end))


def test_reboot_clears_an_overload_and_the_next_run_finishes(loop_rig):  # noqa: F811
    """After an overload only a Reboot clears the latched error (the alert bit
    is in every reply and torque stays off): `reboot` over the link does it,
    without a power cycle, and the arm can run again."""
    r, link, t_cmd, seen = _mid_run(loop_rig)
    r.chain.raise_hardware_error(3, "overload")
    end = lu.wait_event(link, r"^run (finished|stopped|failed)", 20, seen)
    assert end.startswith("run failed") and "id=3" in end, end
    rb = link.command("reboot", timeout=30)
    assert rb.text.startswith("reboot: done"), rb.line
    assert r.chain.actuator(3).read("hardware_error_status") == 0
    st = link.command("status", timeout=10)
    r2 = [line for line in st.data if line.startswith("R2 id=3")]
    assert r2 and "error=0" in r2[0], st.data
    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
    assert res.outcome == "finished", res.end
