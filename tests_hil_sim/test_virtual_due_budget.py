"""The control interrupt's budget on the Due image (issue 23 §3), per cycle kind, on the virtual
Due (tools/virtual_due/budget.py): what the cycle before sent and what this one sent, read from
the bus. Each test is a defect that was over the 8 400 cycles and is not any more:
  - a smooth cycle entering a short segment worked the segment out itself (10 111 cycles);
  - the read-back's one 107-byte Read took its reply and 23 compares at once (12 162, high bound);
  - at the bus's fastest rate the period assumed 15 us to the first byte: replies still arriving
    at the next tick took the byte-wise decoder (10 340);
  - console bytes taken in the control interrupt while loop() lagged behind an upload over the
    console (15 021, high bound): PendSV takes them now, below the control interrupt;
  - a corrupt reply sent through the byte-wise decoder (18 127, high bound): it is taken whole,
    its bad sections settled as CRC errors in list order;
  - a stuffed Sync Read reply (feedback spelling FF FF FD) sent through the decoder's
    whole-packet path (9 199, high bound): it is unstuffed in turn, in one pass.
About 10 s of wall time a scenario. Skipped, in one line, where the SAM core / WiFi / SD sources
are absent."""
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
import due_image

due_image.require_sources()

from virtual_due import budget  # noqa: E402

STEADY_FAST = "sync write + fast sync read -> sync write + fast sync read"


@pytest.fixture(scope="module")
def elf():
    return due_image.elf()


STEADY_SYNC = "sync write + sync read -> sync write + sync read"
_RUNS = {}   # (scenario, bound) -> budget.run_scenario's result: each is run once a session


def _result(elf, tmp_path, name, bound):
    if (name, bound) not in _RUNS:
        r = budget.run_scenario(elf, name, bound, work=str(tmp_path))
        assert budget.check(name, r) is None, (budget.check(name, r), r["console"][-800:])
        _RUNS[(name, bound)] = r
    return _RUNS[(name, bound)]


def _run(elf, tmp_path, name, bound):
    kinds = {k: longest for k, n, longest, at in _result(elf, tmp_path, name, bound)["kinds"]}
    assert STEADY_FAST in kinds or name == "syncread", sorted(kinds)   # the run's own cycles were seen
    return kinds


@pytest.mark.parametrize("name", ["push", "short20", "short1"])
def test_no_smooth_cycle_works_out_a_segment_itself(elf, tmp_path, name):
    # 20 ms and 1 ms segments at 100 Hz: two cycles a segment or less; the high bound
    kinds = _run(elf, tmp_path, name, "high")
    assert kinds[STEADY_FAST] <= budget.BUDGET_CYCLES, kinds[STEADY_FAST]


def test_the_read_back_is_spread_over_cycles(elf, tmp_path):
    kinds = _run(elf, tmp_path, "push", "high")
    reads = {k: v for k, v in kinds.items() if k.startswith("read ->")}
    assert "read -> read" in reads and "read -> sync read" in reads, sorted(kinds)
    assert max(reads.values()) <= budget.BUDGET_CYCLES, reads


def test_at_the_fastest_rate_every_reply_is_whole_at_the_next_tick(elf, tmp_path):
    kinds = _run(elf, tmp_path, "fast20", "low")
    assert kinds[STEADY_FAST] <= budget.BUDGET_CYCLES, kinds[STEADY_FAST]
    assert max(kinds.values()) <= budget.BUDGET_CYCLES, kinds


@pytest.mark.parametrize("name", ["syncread", "console"])
def test_at_the_low_bound_every_cycle_kind_fits(elf, tmp_path, name):
    kinds = _run(elf, tmp_path, name, "low")
    assert max(kinds.values()) <= budget.BUDGET_CYCLES, kinds


def test_console_bytes_are_taken_outside_the_control_interrupt(elf, tmp_path):
    # the console's line full during an upload and a run: no cycle kind carries the console's
    # work at the high bound, the idle ones (only reading) nor the steady run's
    kinds = _run(elf, tmp_path, "console", "high")
    assert "fast sync read -> fast sync read" in kinds and "nothing -> fast sync read" in kinds, sorted(kinds)
    assert max(kinds.values()) <= budget.BUDGET_CYCLES, kinds


def test_a_corrupt_reply_is_taken_whole(elf, tmp_path):
    # corrupt and lost replies, then an actuator gone: every cycle fits at the high bound
    kinds = _run(elf, tmp_path, "faults", "high")
    assert max(kinds.values()) <= budget.BUDGET_CYCLES, kinds


def test_a_stuffed_sync_read_reply_is_taken_in_turn(elf, tmp_path):
    # servos without Fast Sync Read: four status packets a cycle, some stuffed; the high bound
    kinds = _run(elf, tmp_path, "syncread", "high")
    steady = "sync write + sync read -> sync write + sync read"
    assert steady in kinds, sorted(kinds)
    assert max(kinds.values()) <= budget.BUDGET_CYCLES, kinds


@pytest.mark.parametrize("read,name,kind", [("fast", "fast20", STEADY_FAST), ("sync", "syncread", STEADY_SYNC)])
def test_the_rigs_and_the_periods_first_byte_are_the_images(elf, tmp_path, read, name, kind):
    # The simulated-clock rig charges each cycle MEASURED_PRE_US before its first byte, and the
    # firmware's period assumes PERSEUS_CYCLE_PRE_US / _PRE_SYNC_US: both are the image's steady
    # cycle as the virtual Due measures it (low bound), the rig's rounded up, the period's above it.
    import bench
    import simclock_rig
    first_us = _result(elf, tmp_path, name, "low")["first_bytes"][kind] / 84.0
    rig_us = simclock_rig.MEASURED_PRE_US[read]
    assert first_us <= rig_us < first_us + 1.5, "the rig's %d us is stale: the image takes %.1f us" % (
        rig_us, first_us)
    assumed = bench.config_define("PERSEUS_CYCLE_PRE_US" if read == "fast" else "PERSEUS_CYCLE_PRE_SYNC_US")
    assert first_us < assumed, (first_us, assumed)
