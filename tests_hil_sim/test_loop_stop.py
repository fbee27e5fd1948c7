"""Full loop: `stop` in the middle of a run, over TCP and from the USB console.

Measured on the emulator's record: after the test has the `ok stopped` reply
(t_reply, CLOCK_MONOTONIC like the record), the goals stop changing (the
last goal write, the hold at the present positions) no later than one
control period after t_reply plus a scheduling allowance (on this loaded
2-core host a cycle now and then runs 10-40 ms late), and, the strict
part, in the first or second control cycle after the reply (cycles counted
by their Sync Reads). At most two goal
writes follow the reply: the hold, and one the cycle before had sent (the
emulator's times are taken when it reads the bytes from the pty: never
before the firmware wrote them, on a loaded host a few ms after; seen: a
trajectory goal 3.7 ms after the reply, the hold at 10.2 ms). A write within 2 ms of the reply counts as sent with it
(the reply's arrival here jitters that much). After
the hold the goals never change again, torque stays on and the horns stand
still where they stopped. Goal writes are timed by the emulator's modelled
end of the packet on the wire (t_wire).
"""

import time

import pytest

import loop_util as lu
from xh430emu import profile as pf
from loop_util import loop_rig  # noqa: F401  (fixture)

SCHED_ALLOWANCE_S = 0.100   # the hold's cycle itself may run late on a loaded host
CONCURRENT_S = 0.002        # a write this close to the reply was sent with it (test-side read jitter)
MOVE_ON_COUNTS = 3          # counts past the coasting bound below: the position loop's settling
HOLD_READS = 2              # the hold is the last good feedback: the newest read, or the one before if that was in flight


def _mid_run(loop_rig):  # noqa: F811
    r = loop_rig(positions=lu.push_start_positions())
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    t_cmd, seen = lu.run_to_waypoint(link, "PUSH", 8)
    return r, link, t_cmd, seen


def _check_stopped(r, t_cmd, t_reply, waited_until):
    period = r.fw.period_us / 1e6
    rec = r.chain.record
    # goal writes by their modelled time on the wire (the emulator notes them
    # a little later under load)
    goals = [(i["t_wire"], tuple(int(i["values"][str(k)]) for k in lu.IDS)) for i in rec.instructions
             if i["instruction"] == "sync_write" and i["address"] == lu.GOAL_POSITION and i["crc_ok"]
             and i["t"] >= t_cmd]
    t_hold, hold = goals[-1]
    t_hold_heard = [i["t"] for i in rec.instructions if i["t_wire"] == t_hold][-1]
    after = [(t, g) for t, g in goals if t > t_reply + CONCURRENT_S]
    print("stop: writes after the reply at %s ms; the hold %.1f ms after it (period %.0f ms)" % (
        ["%.1f" % ((t - t_reply) * 1e3) for t, _ in after], (t_hold - t_reply) * 1e3, period * 1e3))
    assert t_hold - t_reply <= period + SCHED_ALLOWANCE_S, (
        "goals kept changing until %.1f ms after the stop reply (period %.1f ms)" % (
            (t_hold - t_reply) * 1e3, period * 1e3))
    assert len(after) <= 2, "%d goal writes after the stop reply: %s" % (len(after), after[:4])
    # counted in control cycles (one Sync Read or Fast Sync Read each): the hold
    # is in the first cycle after the reply, or the second if one was already on the wire
    cycles = [i for i in rec.instructions if i["instruction"] in ("sync_read", "fast_sync_read")
              and t_reply + CONCURRENT_S < i["t_wire"] < t_hold]
    assert len(cycles) <= 1, "%d control cycles between the stop reply and the hold" % len(cycles)
    last_wp = lu.to_bus(lu.trj.read(lu.preset("push")).counts[-1])
    assert hold != tuple(last_wp[i] for i in lu.IDS), "the run was not in the middle when it stopped"
    # The hold is where the arm is, not the last goal sent again (issue 14): it
    # equals the Present Position each actuator answered to one of the last two
    # Sync Reads before it (the newest, or the one before when the newest was
    # still on the wire in the stop's cycle), and from the hold on the horns
    # move no further than the speed they had carries them while braking. A
    # resent goal lies a tracking lag ahead of every position read, and the
    # arm would walk on to it.
    reads = lu.periodic_reads(rec, t1=t_hold_heard)
    assert len(reads) >= HOLD_READS, "no periodic read of Present Position before the hold"
    for k, dxl_id in enumerate(lu.IDS):
        # what the actuator answered to each of the last Sync Reads before the hold
        answers = []
        for a, b in zip(reads[-HOLD_READS:], reads[-HOLD_READS + 1:] + [{"t": t_hold_heard}]):
            got = [lu.present_in_reply(a, p) for p in rec.replies if p["id"] == dxl_id and p["fate"] == "sent"
                   and a["t"] <= p["t"] <= b["t"]]
            got = [v for v in got if v is not None]
            if got:
                answers.append(got[-1])
        print("stop: id %d holds %d; answered %s to the last %d reads" % (dxl_id, hold[k], answers, HOLD_READS))
        assert hold[k] in answers, "id %d: the hold goal %d is none of its last present positions %s" % (
            dxl_id, hold[k], answers)
        # how far it may coast: at the speed it had, from the read to the
        # hold, then braking at the motor's acceleration; nothing beyond
        t_read = reads[-HOLD_READS + answers.index(hold[k])]["t"]
        near = lu.samples(rec, dxl_id, t_read - 0.02, t_hold_heard + 0.005)
        v = max([abs(x.velocity) for x in near] + [0]) * pf.VEL_UNIT
        allowed = v * (t_hold_heard - t_read) + v * v / (2 * pf.MOTOR_MAX_ACC) + MOVE_ON_COUNTS
        after = [x.present for x in lu.samples(rec, dxl_id, t_hold_heard, waited_until)]
        assert after, "no samples of id %d after the hold" % dxl_id
        drift = max(abs(p - hold[k]) for p in after)
        print("stop: id %d moves at most %d counts past its hold (allowed %.0f at %.0f counts/s)" % (
            dxl_id, drift, allowed, v))
        assert drift <= allowed, "id %d moved on %d counts from its hold %d (coasting allows %.0f)" % (
            dxl_id, drift, hold[k], allowed)
    # the arm holds: torque on, positions steady from shortly after the hold
    for dxl_id in lu.IDS:
        assert r.chain.actuator(dxl_id).torque == 1, "torque of id %d went off on stop" % dxl_id
        smp = lu.samples(rec, dxl_id, t_hold + 0.1, waited_until)
        assert len(smp) >= 20, "too few samples of id %d after the hold" % dxl_id
        pos = [s.present for s in smp]
        assert max(pos) - min(pos) <= 1, "id %d kept moving after the stop: %d..%d" % (dxl_id, min(pos), max(pos))
        i = lu.IDS.index(dxl_id)
        assert abs(pos[-1] - hold[i]) <= 10, "id %d rests at %d, the hold goal is %d" % (dxl_id, pos[-1], hold[i])


def _wait_quiet(r, t_from, seconds):
    """Wait (bounded) until the emulator has seen `seconds` of cycles after t_from."""
    rec = lu.wait_record(r.chain, lambda rec: rec.instructions and rec.instructions[-1]["t"] > t_from + seconds,
                         10 + seconds, "%.1f s of bus traffic after the stop" % seconds)
    return rec.instructions[-1]["t"]


def test_stop_over_tcp_ends_motion_within_a_cycle(loop_rig):  # noqa: F811
    r, link, t_cmd, seen = _mid_run(loop_rig)
    rep = link.command("stop", timeout=10)
    t_reply = time.monotonic()
    assert rep.ok and rep.text.startswith("stopped"), rep.line
    assert "holds" in rep.text, rep.line
    ev = lu.wait_event(link, r"^run (stopped|finished|failed)", 20, seen)
    assert ev.startswith("run stopped name=PUSH"), ev
    until = _wait_quiet(r, t_reply, 0.5)
    _check_stopped(r, t_cmd, t_reply, until)


def test_stop_from_the_console_ends_motion_within_a_cycle(loop_rig):  # noqa: F811
    r, link, t_cmd, seen = _mid_run(loop_rig)
    line = r.console("stop", r"^ok stopped", timeout=10)
    t_reply = time.monotonic()
    assert "holds" in line, line
    ev = lu.wait_event(link, r"^run (stopped|finished|failed)", 20, seen)
    assert ev.startswith("run stopped name=PUSH"), ev
    until = _wait_quiet(r, t_reply, 0.5)
    _check_stopped(r, t_cmd, t_reply, until)


def test_stop_over_tcp_works_for_a_session_without_control(loop_rig):  # noqa: F811
    r, link, t_cmd, seen = _mid_run(loop_rig)
    bystander = r.link(authenticate=False)
    rep = bystander.command("stop", timeout=10)
    t_reply = time.monotonic()
    assert rep.ok, rep.line
    ev = lu.wait_event(link, r"^run (stopped|finished|failed)", 20, seen)
    assert ev.startswith("run stopped name=PUSH"), ev
    until = _wait_quiet(r, t_reply, 0.5)
    _check_stopped(r, t_cmd, t_reply, until)
