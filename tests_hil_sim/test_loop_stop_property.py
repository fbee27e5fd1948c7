"""Full loop, issue 21 §1, as a property: whatever up to 16 keyless clients do
at the same time (hold sessions, send keep-alives, garbage, half lines,
reconnect in a loop, read nothing, guess the key, flood UDP), an operator
who authenticates, uploads and runs gets every action through, and a UDP
`stop` sent at a random moment of the run is acknowledged within 1 s, the
arm holding within 2 control cycles of the acknowledgement.

`make test` runs PERSEUS_STOP_ROUNDS rounds (default 2); the bench more."""

import os
import random
import time

import hostile
import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)
from perseus.link import Link, udp_stop

ROUNDS = int(os.environ.get("PERSEUS_STOP_ROUNDS", "2"))
SEED = int(os.environ.get("PERSEUS_STOP_SEED", "21"))
HOSTILE = 16
# a newcomer waits its turn behind the strangers in the listener's queue:
# about HOSTILE x LINK_PREEMPT_MIN_AGE_MS / 3 sessions, with room for a loaded host
SESSION_BOUND_S = 25.0
# how late the emulator's record may stamp a goal write on a loaded host
RECORD_LAG_S = 0.3


def _operator_session(r):
    t0 = time.monotonic()
    link = Link.tcp("127.0.0.1", r.fw.port, timeout=SESSION_BOUND_S)
    link.authenticate(r.key)
    return link, time.monotonic() - t0


def test_stop_and_the_operator_get_through_any_crowd(loop_rig):  # noqa: F811
    r = loop_rig()
    period_s = r.fw.period_us / 1e6
    rng = random.Random(SEED)
    push = lu.preset("push")
    failures = []
    with hostile.Crowd(r.fw.port, HOSTILE, SEED) as crowd:
        assert len(set(crowd.kinds())) == len(hostile.BEHAVIOURS), crowd.kinds()
        time.sleep(1.0)  # let the crowd take every slot
        rnd, retried = 0, []
        while rnd < ROUNDS:
            assert len(retried) <= ROUNDS, "too many rounds spoilt by host timing: %s" % retried
            link, took = _operator_session(r)
            assert took < SESSION_BOUND_S, "round %d: a session took %.1f s" % (rnd, took)
            if rnd == 0:
                assert link.upload("PUSH", push, timeout=30, replace=True).text.startswith("stored")
            t_cmd, reply = lu.start_run(link, "PUSH")
            assert reply.ok, reply.line
            seen = []
            try:
                lu.wait_event(link, r"run approached", 20, seen)
            except AssertionError:
                raise AssertionError("round %d: no 'run approached' within 20 s; events: %s; status: %s" % (
                    rnd, seen, link.command("status", timeout=10).data))
            time.sleep(rng.uniform(0.1, 1.2))   # a random moment of the 2 s push
            t_send = time.monotonic()
            answer = udp_stop("127.0.0.1", r.fw.port, timeout=1.0)
            t_ack = time.monotonic()
            assert answer.startswith("ok stopped"), answer
            if t_ack - t_send > 1.0:
                failures.append("round %d: the stop took %.3f s" % (rnd, t_ack - t_send))
            _, end = lu.wait_end(link, 20)
            # the emulator, a host process behind 16 busy clients, may answer too late for the
            # firmware's miss budget: that run failed before the stop and tested nothing, so the
            # round is run again (the healthy chain never misses a reply on its own)
            if end.startswith("run failed") and 'cause="no reply"' in end or \
                    lu.RunResult(t_cmd, reply, [], end).host_timing_failure():
                retried.append("round %d: %s" % (rnd, end))
                link.close()
                continue
            assert end.startswith("run stopped"), "round %d: %s" % (rnd, end)
            # the hold: every goal written from 2 control cycles after the
            # acknowledgement on is the one in force then (the hold writes
            # once). The emulator stamps what it heard on host time, late by
            # however long a loaded host kept it from the pty, so the bound
            # has RECORD_LAG_S beside the 2 cycles; that the hold goes out in
            # the very cycle that sees the stop is proven by
            # AppTest.StopDuringARunWritesHoldGoalsAtTheNextCycle.
            rec = lu.record_after(r.chain, time.monotonic() + 0.2)
            t_held = t_ack + 2 * period_s + RECORD_LAG_S
            writes = lu.sync_goals(rec, t_cmd)
            before = [g for t, g in writes if t <= t_held]
            assert before, "round %d: no goal written during the run" % rnd
            moving = [(round(t - t_ack, 4), g) for t, g in writes if t > t_held and g != before[-1]]
            if moving:
                failures.append("round %d: goals still changing after the stop: %s" % (rnd, moving[:3]))
            assert link.command("status", timeout=10).ok
            link.close()
            rnd += 1
    assert not failures, failures
    connects = sum(c.connects for c in crowd.clients)
    assert connects > HOSTILE, "the crowd barely connected (%d): the rig tested nothing" % connects
