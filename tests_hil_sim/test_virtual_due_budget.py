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


def _run(elf, tmp_path, name, bound):
    r = budget.run_scenario(elf, name, bound, work=str(tmp_path))
    assert budget.check(name, r) is None, (budget.check(name, r), r["console"][-800:])
    kinds = {k: longest for k, n, longest, at in r["kinds"]}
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
