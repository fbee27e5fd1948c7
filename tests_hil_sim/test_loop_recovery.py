"""Full loop: recovery after a failed bring-up, and the stall check.

A servo missing at power-on fails the bring-up; once it is back (here
factory-new: Homing Offset 0, limits 0..4095, as the emulator starts every
actuator) nothing may move it until the whole configuration is written and
read back: `scan` configures nothing, `torque on` and `run` are refused while
the chain is offline, and `reboot` (reboot + full bring-up + read-back) is
the way back. Then a run lands where the trajectory says, and the gripper's
registers in the emulator hold what bring-up writes.

A joint pushing against an obstacle (the emulator's `block` fault, with the
Present Current its position controller would draw) is stopped by the stall
check, named, long before the tracking limit would have caught it.
"""

import os
import time

import pytest

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)

GRIP = lu.GRIP_ID
STALL_CURRENT = 290          # perseus_config.h PERSEUS_STALL_CURRENT (2.69 mA units)


def _start_without_servo(tmp_path, dxl_id):
    """A rig whose emulator starts with dxl_id unplugged; the bring-up fails."""
    work = lu.scratch_dir(tmp_path)
    r = lu.LoopRig(os.path.join(work, "rig"), positions=lu.push_start_positions(),
                   emulator_args=["--fault", "remove:%d" % dxl_id])
    r.links = []
    r.work = work
    with lu.raised_priority():
        r.start(wait_online=False, timeout=30.0)
    line = r.fw.wait_for(r"^\* chain failed bring-up", 30)
    assert "ID %d" % dxl_id in line, line
    return r


def _refusal(link, cmd):
    """The error line a refused command gets (AssertionError if it is accepted)."""
    try:
        rep = link.command(cmd, timeout=20)
    except lu.LinkError as e:
        return e.line or str(e)
    raise AssertionError("%s was accepted: %s" % (cmd, rep.line))


def _reboot(link, attempts=3):
    """`reboot` (the recovery); tried again only when a reply came too late for
    the firmware's deadline, which a starved emulator on a loaded host causes
    (as start_rig tries a bring-up again); the last reply."""
    for _ in range(attempts):
        try:
            return link.command("reboot", timeout=60)
        except lu.LinkError as e:
            if "no reply" not in (e.line or ""):
                raise
            last = e
    raise last


def _chain_state(link):
    st = link.command("status", timeout=10)
    first = st.data[0] if st.data else ""
    return lu.fields(first).get("chain"), st


def test_missing_servo_added_factory_new_is_configured_before_anything_moves(tmp_path):
    r = _start_without_servo(tmp_path, GRIP)
    try:
        link = r.link()
        assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
        state, st = _chain_state(link)
        assert state == "offline", st.data

        # the servo comes back as it left the box (the emulator never configured it)
        r.chain.restore(GRIP)
        g = r.chain.actuator(GRIP)
        assert g.read("homing_offset") == 0 and g.read("max_position_limit") == 4095

        scan = link.command("scan", timeout=60)
        assert scan.text == "scan found 4 actuators", scan.line
        state, st = _chain_state(link)
        assert state == "offline", "a scan configured nothing, yet: %s" % st.data

        t_refused = time.monotonic()
        for cmd in ("torque on", "run PUSH"):
            line = _refusal(link, cmd)
            assert "not online" in line and "reboot" in line, (cmd, line)
        rec = lu.record_after(r.chain, time.monotonic())  # whatever the refusals might have sent is in
        moved = [i for i in rec.instructions if i["t"] >= t_refused and i["address"] in (lu.TORQUE_ENABLE,
                 lu.GOAL_POSITION) and i["instruction"] in ("write", "sync_write")]
        assert not moved, "refused, yet sent %s" % moved[:3]
        assert all(r.chain.actuator(i).read("torque_enable") == 0 for i in lu.IDS)

        # the recovery the messages name
        rb = _reboot(link)
        assert rb.ok and rb.text.startswith("reboot: done"), rb.line
        assert g.read("homing_offset") == lu.GRIPPER_OFFSET
        assert g.read("min_position_limit") == 1 + lu.GRIPPER_OFFSET
        assert g.read("max_position_limit") == 1025 + lu.GRIPPER_OFFSET
        assert g.read("return_delay_time") == 0
        assert g.read("bus_watchdog") == 10
        for i in lu.JOINT_IDS:
            a = r.chain.actuator(i)
            assert (a.read("homing_offset"), a.read("min_position_limit"), a.read("max_position_limit")) == (
                0, 1024, 3072), i
        # every actuator's configuration was read back (four block Reads each, 9..115)
        blocks = {}
        for i in r.chain.record.instructions:
            if i["instruction"] == "read":
                blocks.setdefault(i["id"], set()).add((i["address"], i["length"]))
        reads = {i for i, b in blocks.items() if b >= {(9, 23), (36, 28), (64, 36), (100, 16)}}
        assert reads == set(lu.IDS), "configuration read back from %s only" % sorted(reads)
        state, st = _chain_state(link)
        assert state == "online", st.data

        res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
        assert res.outcome == "finished", res.end
        last = lu.to_bus([2048, 2048, 2048, 1])
        time.sleep(0.3)
        for i in lu.IDS:
            pos = r.chain.actuator(i).position
            assert abs(pos - last[i]) <= 12, "id %d ends at %d, the trajectory says %d" % (i, pos, last[i])
    finally:
        lu.stop_rig(r)


def test_servo_gone_while_idle_takes_the_chain_offline_until_reboot(loop_rig):  # noqa: F811
    r = loop_rig(positions=lu.push_start_positions())
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    r.chain.remove(3)
    deadline = time.monotonic() + 10
    while _chain_state(link)[0] != "offline":
        assert time.monotonic() < deadline, "status still says online with ID 3 gone"
        time.sleep(0.05)
    r.chain.restore(3)
    line = _refusal(link, "run PUSH")
    assert "not online" in line, line
    assert _reboot(link).ok
    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
    assert res.outcome == "finished", res.end


def test_blocked_joint_is_stopped_by_the_stall_check(loop_rig):  # noqa: F811
    """R0 blocked before the run: its approach goal creeps away at <= 200
    counts/s, so the tracking limit (200 counts) would take over a second;
    the stall check holds the arm within a few hundred ms of the current
    reaching its threshold."""
    r = loop_rig()   # the default pose: an approach to the push's first waypoint
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    for attempt in range(3):
        r.chain.block(1)
        blocked_at = r.chain.actuator(1).position
        res = lu.run_until_end(link, "PUSH", "smooth", timeout=60, retries=0)
        # a starved emulator answering later than the firmware waits (the
        # run's torque-on job, or the cycle) says nothing about the stall
        late = res.outcome == "refused" and any("no reply" in e for e in res.events)
        if not (res.host_timing_failure() or late):
            break
        r.chain.unblock(1)
        link.command("torque off", timeout=20)
    f = res.end_fields
    assert res.outcome == "failed", res.end
    assert f.get("id") == "1" and f.get("channel") == "R0", res.end
    assert "stall" in f.get("cause", ""), res.end
    report = [e for e in res.events if e.startswith("run report")]
    assert report and int(lu.fields(report[0])["detail"]) >= STALL_CURRENT * 269 // 100, report

    rec = lu.record_after(r.chain, time.monotonic())
    goals = lu.sync_goals(rec, res.t_cmd)
    assert goals, "no goal written"
    t_first, t_hold = goals[0][0], goals[-1][0]
    hold = goals[-1][1]
    # when R0's controller drives 60 % of its stall current: the goal that far
    # from the blocked horn (P gain / 128 counts of PWM a count, 885 full)
    a = r.chain.actuator(1)
    err60 = STALL_CURRENT / 483.0 * 885 / (a.read("position_p_gain") / 128.0)
    crossed = [t for t, g in goals if abs(g[0] - blocked_at) >= err60]
    assert crossed, "R0's goal never went %.0f counts away" % err60
    print("stall: hold %.0f ms after the run's first goal, %.0f ms after R0's current reached the threshold" % (
        (t_hold - t_first) * 1e3, (t_hold - crossed[0]) * 1e3))
    assert t_hold - crossed[0] < 0.5, "held %.0f ms after the current was high" % ((t_hold - crossed[0]) * 1e3)
    # the hold: R0's goal is where it stands, so it stops pushing
    assert abs(hold[0] - blocked_at) <= 3, (hold, blocked_at)
    assert abs(a.read("present_current")) < STALL_CURRENT / 4
    r.chain.unblock(1)


def test_emulator_blocked_horn_draws_the_current_of_its_position_controller():
    """The blocked-joint fault: Present Current follows the position error
    through the P gain to the stall current (1.3 A at 12 V = 483 units),
    Present PWM to its limit."""
    from xh430emu import actuator as ea
    a = ea.Actuator(1, 3, 0.0, lambda *args: None)
    a.pos_reset(2048.0, 0.0)
    a.set_value("torque_enable", 1, 0.0)
    a.block(0.0)
    kpp = a._get("position_p_gain") / 128.0
    assert a.stall_drive(2048 + 20, 2048) == (int(round(kpp * 20)), int(round(483.3 * kpp * 20 / 885)))
    pwm, cur = a.stall_drive(2048 + 1000, 2048)
    assert pwm == 885 and 480 <= cur <= 486
    pwm, cur = a.stall_drive(2048 - 1000, 2048)
    assert pwm == -885 and -486 <= cur <= -480
    a.set_value("goal_position", 2548, 0.0)
    assert a.value("present_current", 1.0) >= 480
    assert a.value("present_position", 1.0) == 2048
    a.unblock(1.0)
    assert a.value("present_current", 1.0) == 0
