"""loop_util's judgement of a run's end: which ends say only that the host ran the firmware or
the emulator late (a full-loop test starts such a run again), and which are the firmware's
answer to the test (never started again). A loaded CI host once refused a fault test's run
with "torque on failed" and the helper took it for a failure of the firmware."""

import pytest

import loop_util as lu


@pytest.mark.parametrize("end", [
    'run refused name=PUSH reason="torque on failed"',
    'run failed name=PUSH channel=R0 id=1 cause="control cycle too late"',
    'run failed name=PUSH cause="stale feedback" detail=3',
])
def test_a_late_host_is_taken_for_one(end):
    assert lu.RunResult(0.0, None, [], end).host_timing_failure()
    assert lu.host_timing_end(end)


@pytest.mark.parametrize("end", [
    'run refused name=PUSH reason="a run is in progress"',
    'run refused name=PUSH reason="the chain is busy with a job"',
    'run failed name=PUSH channel=R1 id=2 cause="no reply"',
    'run failed name=PUSH channel=R1 id=2 cause="corrupt reply"',
    'run stopped name=PUSH',
    'run finished name=PUSH',
    'run waypoint name=PUSH index=3',
    "",
    None,
])
def test_the_firmwares_own_answers_are_not(end):
    assert not lu.RunResult(0.0, None, [], end).host_timing_failure()
    assert not lu.host_timing_end(end)
