"""Full loop: the push maneuver run smooth and step by the real firmware on the
emulated chain, judged on the emulator's record (what the servos heard and
did) and on the device's own run log.

How the record is read (all times on the shared CLOCK_MONOTONIC, seconds):
- goal stream: every Sync Write of Goal Position to the four actuators;
- trajectory start: the first goal write that differs from waypoint 0 after
  the approach has brought the goals to waypoint 0; trajectory end: the first
  write after that equal to the last waypoint. The plan's counterpart is taken
  from the same definition applied to the firmware's normative interpolation
  (perseus.trajectory.commanded: PCHIP, rounded), on a 1 ms grid.
"""

import time
import numpy as np
import pytest

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)

PUSH = "PUSH"
TOLERANCE = 10            # counts: final pose and step arrival (step_tolerance)
REST_VELOCITY = 5         # units of 0.229 rev/min: about 80 counts/s


@pytest.fixture
def push():
    data = lu.preset("push")
    return data, lu.trj.read(data)


def _rig_with_push(loop_rig, data):  # noqa: F811
    r = loop_rig()
    link = r.link()
    rep = r.upload(link, PUSH, data)
    assert rep.text.startswith("stored PUSH"), rep.line
    return r, link


def _planned_leave_reach(traj):
    """(leave_ms, reach_ms) of the plan: when the commanded goals first differ
    from waypoint 0, and from when on they equal the last waypoint."""
    t = np.arange(0, traj.duration_ms + 1)
    g = traj.commanded(t)
    first = np.asarray(traj.counts[0])
    last = np.asarray(traj.counts[-1])
    leave = int(t[np.argmax(np.any(g != first, axis=1))])
    not_last = np.nonzero(np.any(g != last, axis=1))[0]
    reach = int(t[not_last[-1] + 1]) if len(not_last) else 0
    return leave, reach


def _measured_leave_reach(goals, traj):
    """(t_leave, t_reach) in the emulator's goal stream [(t, (g1..g4))]."""
    wp0 = tuple(lu.to_bus(traj.counts[0])[i] for i in lu.IDS)
    last = tuple(lu.to_bus(traj.counts[-1])[i] for i in lu.IDS)
    i0 = next(i for i, (_, g) in enumerate(goals) if g == wp0)
    i1 = next(i for i in range(i0, len(goals)) if goals[i][1] != wp0)
    i2 = next(i for i in range(i1, len(goals)) if goals[i][1] == last)
    return goals[i1][0], goals[i2][0]


def test_smooth_push_moves_without_rest_on_time_and_as_logged(loop_rig, push, tmp_path):  # noqa: F811
    data, traj = push
    r, link = _rig_with_push(loop_rig, data)
    res = lu.run_until_end(link, PUSH, "smooth", timeout=60)
    t_end = time.monotonic()
    assert res.outcome == "finished", res.end
    f = res.end_fields
    assert f["waypoints"] == "%d/%d" % (traj.n, traj.n), res.end
    rec = lu.record_after(r.chain, t_end)
    goals = lu.sync_goals(rec, res.t_cmd)
    t_leave, t_reach = _measured_leave_reach(goals, traj)
    leave_ms, reach_ms = _planned_leave_reach(traj)

    # duration within 5 % of the plan
    measured_ms = (t_reach - t_leave) * 1e3
    planned_ms = reach_ms - leave_ms
    print("smooth push: %.0f ms on the wire, plan %d ms; %d attempt(s); %s" % (
        measured_ms, planned_ms, res.attempts, res.end))
    assert abs(measured_ms - planned_ms) <= 0.05 * traj.duration_ms, (
        "trajectory took %.0f ms on the wire, plan %d ms (leave %d ms .. reach %d ms); run: %s"
        % (measured_ms, planned_ms, leave_ms, reach_ms, res.end))

    # no joint at rest while the plan moves it: in every 100 ms window of
    # trajectory time where the plan moves a joint by >= 3 counts and the
    # firmware kept writing goals, the emulated horn moved
    t_start = t_leave - leave_ms / 1e3   # trajectory time 0 on the emulator's clock
    writes = [t for t, _ in goals]
    for ch, dxl_id in enumerate(lu.JOINT_IDS):
        def planned_move(w, ch=ch):
            a = (w - t_start) * 1e3
            g = traj.commanded([max(a, 0), min(a + 100, traj.duration_ms)])[:, ch]
            return abs(int(g[1]) - int(g[0]))
        smp = lu.samples(rec, dxl_id, t_start, t_start + traj.duration_ms / 1e3 + 0.1)
        still, judged = lu.still_windows(smp, t_start, t_start + traj.duration_ms / 1e3, 0.1, writes,
                                         planned_move)
        assert judged >= 10, "R%d: only %d windows could be judged (host stalls?)" % (ch, judged)
        assert not still, "R%d (id %d) stood still in the windows starting at %s ms of trajectory time" % (
            ch, dxl_id, ["%.0f" % ((w - t_start) * 1e3) for w in still])

    # final pose within 10 counts of the last waypoint (the emulator's horns)
    last = lu.to_bus(traj.counts[-1])
    for dxl_id in lu.IDS:
        end = lu.samples(rec, dxl_id, res.t_cmd)[-1]
        assert abs(end.present - last[dxl_id]) <= TOLERANCE, (
            "id %d ended at %d, last waypoint %d" % (dxl_id, end.present, last[dxl_id]))

    # the device's log agrees with the emulator: the goals logged in the
    # trajectory phase (2) are the goals the emulator received, in order.
    # Compared as runs of equal goals: a cycle that repeats the same goal
    # adds nothing, and a logged goal the wire never carried (or one it
    # carried that the log lacks) breaks the sequence.
    rows, _ = lu.read_log(link, res.log_name)
    _log_exports_as_mcap(link, res.log_name, len(rows), tmp_path)
    logged = _runs([tuple(lu.to_bus(row[3:7])[i] for i in lu.IDS) for row in rows if row[2] == 2])
    assert len(logged) >= 50, "only %d distinct goals logged in the trajectory phase" % len(logged)
    heard = _runs([g for _, g in goals])
    starts = [i for i in range(len(heard)) if heard[i:i + len(logged)] == logged]
    assert starts, _first_difference(logged, heard)


def _log_exports_as_mcap(link, log_name, n_rows, tmp_path):
    """The device's own log names the firmware's version and exports to MCAP
    (host_tools/export_run.py) with one message a row on every arm channel."""
    import os
    import subprocess
    import sys
    from mcap.reader import make_reader
    # the version the binary was built with (scripts/fw_version.py wrote it at build time)
    header = os.path.join(os.environ.get("PERSEUS_BUILD", os.path.join(lu.ROOT, "build", "native")),
                          "generated", "perseus_build_version.h")
    with open(header) as f:
        version = f.read().split('PERSEUS_FW_VERSION "', 1)[1].split('"', 1)[0]
    assert version and version != "unknown"
    reply = link.command("log " + log_name, timeout=30)
    assert reply.data[1] == "# firmware " + version, reply.data[:3]
    log = tmp_path / "run.csv"
    log.write_text("".join(line + "\n" for line in reply.data))
    out = tmp_path / "run.mcap"
    p = subprocess.run([sys.executable, os.path.join(lu.ROOT, "host_tools", "export_run.py"), str(log),
                        "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    with open(out, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        counts = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
        meta = {m.name: m.metadata for m in r.iter_metadata()}
    # goals go out from the first row with sent=1: before it there is no goal to show
    rows = [l.split(",") for l in reply.data if l[:1].isdigit()]
    unsent = next(i for i, r in enumerate(rows) if r[-1] == "1")
    assert counts == dict({t: n_rows for t in ("/perseus/sample", "/arm/joint_present", "/tf")},
                          **{"/arm/model": 1, "/robot_description": 1, "/arm/joint_goal": n_rows - unsent})
    assert meta["perseus-run"]["log_name"] == log_name
    assert meta["perseus-run"]["firmware_version"] == version


def _runs(seq):
    """seq without consecutive repeats."""
    out = []
    for x in seq:
        if not out or out[-1] != x:
            out.append(x)
    return out


def _first_difference(logged, heard):
    """Where the logged goal sequence parts from the heard one (best alignment)."""
    best = (0, 0)
    for s in range(len(heard)):
        n = 0
        while n < len(logged) and s + n < len(heard) and heard[s + n] == logged[n]:
            n += 1
        best = max(best, (n, s))
    n, s = best
    return ("the log's %d distinct smooth-phase goals match the emulator's writes only for the first %d; "
            "log: %s, emulator: %s" % (len(logged), n, logged[max(n - 2, 0):n + 3],
                                       heard[max(s + n - 2, 0):s + n + 3]))


def test_step_push_stops_at_every_waypoint(loop_rig, push):  # noqa: F811
    data, traj = push
    r, link = _rig_with_push(loop_rig, data)
    res = lu.run_until_end(link, PUSH, "step", timeout=90)
    t_end = time.monotonic()
    assert res.outcome == "finished", res.end
    assert res.end_fields["waypoints"] == "%d/%d" % (traj.n, traj.n), res.end
    rec = lu.record_after(r.chain, t_end)
    goals = lu.sync_goals(rec, res.t_cmd)
    bus_wp = [tuple(lu.to_bus(c)[i] for i in lu.IDS) for c in traj.counts]

    # step mode sends each waypoint as it is (no interpolated goal in between):
    # after the approach reaches waypoint 0, every goal written is a waypoint
    i0 = next(i for i, (_, g) in enumerate(goals) if g == bus_wp[0])
    after = [g for _, g in goals[i0:]]
    strangers = [g for g in after if g not in bus_wp]
    assert not strangers, "goals that are no waypoint in step mode: %s" % strangers[:5]

    # the waypoints' goals in the order they were commanded
    order = [after[0]]
    spans = [[goals[i0][0], goals[i0][0]]]
    for (t, g) in goals[i0 + 1:]:
        if g != order[-1]:
            order.append(g)
            spans.append([t, t])
        else:
            spans[-1][1] = t
    distinct = [bus_wp[0]] + [w for k, w in enumerate(bus_wp[1:], 1) if w != bus_wp[k - 1]]
    assert order == distinct, "waypoints out of order or skipped: %d commanded, %d expected" % (
        len(order), len(distinct))

    # at each waypoint: did the arm arrive (every actuator within the
    # tolerance, before the next waypoint's goal went out), and did it rest
    # there (in such a sample every |present velocity| <= REST_VELOCITY)?
    # Step mode advances on arrival within 10 counts (docs/trajectory-format.md),
    # which does not wait for the horns to stand: an actuator may still be
    # gliding the last counts when the next goal goes out, so a rest is
    # required at nearly every waypoint, arrival at every one.
    by_id = {i: lu.samples(rec, i, goals[i0][0]) for i in lu.IDS}
    slowest = []
    for k, g in enumerate(order):
        t_a = spans[k][0]
        t_b = spans[k + 1][0] if k + 1 < len(order) else t_a + 1.0
        best = None
        times = sorted({s.t for s in by_id[1] if t_a <= s.t <= t_b})
        for t in times:
            at = [next((s for s in by_id[i] if s.t == t), None) for i in lu.IDS]
            if any(s is None or abs(s.present - g[j]) > TOLERANCE for j, s in enumerate(at)):
                continue
            v = max(abs(s.velocity) for s in at)
            best = v if best is None else min(best, v)
        slowest.append(best)
    not_arrived = [k for k, v in enumerate(slowest) if v is None]
    assert not not_arrived, "the next goal went out before the arm was within %d counts of waypoints %s" % (
        TOLERANCE, not_arrived)
    rests = sum(1 for v in slowest if v <= REST_VELOCITY)
    assert rests >= len(order) - max(2, len(order) // 10), (
        "the arm rested at only %d of %d waypoints (slowest |velocity| at each: %s)" % (
            rests, len(order), slowest))


def test_still_window_check_sees_a_rest():
    """The smooth test's rest criterion on a made-up record: a horn that
    stands for 150 ms while goals keep coming is caught; moving, it is not."""
    from xh430emu.record import Sample

    def horn(stand_from, stand_to):
        out, pos = [], 2048
        for k in range(100):              # 0.5 s at 200 Hz
            t = k * 0.005
            if not stand_from <= t < stand_to:
                pos += 1
            out.append(Sample((t, 1, pos, pos, 0, 0, 1, "tick")))
        return out
    writes = [k * 0.01 for k in range(50)]
    still, judged = lu.still_windows(horn(0.2, 0.35), 0.0, 0.5, 0.1, writes)
    assert judged == 9 and still and all(0.2 <= w and w + 0.1 <= 0.35 for w in still), still
    assert lu.still_windows(horn(9, 9), 0.0, 0.5, 0.1, writes) == ([], 9)
    # no goal writes in the window (a host stall): not judged
    assert lu.still_windows(horn(0.2, 0.35), 0.0, 0.5, 0.1, []) == ([], 0)
