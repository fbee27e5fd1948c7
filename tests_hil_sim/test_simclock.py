"""The simulated-clock rig (simclock_rig.py): the real firmware on a clock
the wire model moves, the emulator answering in simulated time. What it
measures must be the wire model's figures exactly, whatever the host does:
every periodic read one control period after the last, every exchange as
long as its bytes, turnaround and reply latencies, goals reaching the
servos, and the same with CPU-bound processes beside it."""

import os
import subprocess
import sys

import pytest

import simclock_rig as sr
from rig import default_binary

pytestmark = pytest.mark.skipif(not os.path.exists(default_binary()), reason="perseus-native not built")

OUT = 52                  # sync write of 4 goals (34) + the read request (18)
IN = {"sync": 84, "fast": 64}   # 4 status packets of 11 + 10, or one Fast Sync Read packet of 8 + 4 x 14
LATENCY_US = 20.0
CYCLE_US = 100            # the rig's cycle CPU time in total (simclock_rig defaults)
PRE_US = sr.MEASURED_PRE_US   # the part of it before the first byte, as the virtual Due measures it
# The firmware's period from measured first bytes (perseus_config.h) gives 0.886 / 0.891 of the
# wire-time limit at 1 Mbps; make bench's rate rows judge the 0.90 target (a MISS until the
# first byte goes out before the replies are taken).
RATIO_FLOOR = 0.88
NS = 1e-9


def _exchange_us(baud, read):
    """The wire model's exchange: both packets back to back, then 4 replies
    (or sections), each after the servo's latency (RDT 0)."""
    return (OUT + IN[read]) * 10.0 * 1e6 / baud + 4 * LATENCY_US


def _check_exact(res, baud, read):
    period_s = (1000000 // res["rate_hz"]) * 1e-6     # the App's period: 1 000 000 / hz, whole us
    assert res["kinds"] == ["sync_read" if read == "sync" else "fast_sync_read"], res["kinds"]
    assert res["busy_cycles"] == 0, res
    # each periodic read exactly one period after the last (1 ns: the float record)
    bad = [g for g in res["gaps_s"] if abs(g - period_s) > 2 * NS]
    assert not bad, "gaps off the period %.1f us: %s" % (period_s * 1e6, sorted(set(round(g * 1e6, 3) for g in bad))[:8])
    # one goal write a cycle; four status packets, or four sections of one
    assert res["writes_per_cycle"] == 1.0 and res["replies_per_cycle"] == 4.0
    assert res["bytes_out"] == OUT and res["bytes_in"] == IN[read]
    want = _exchange_us(baud, read)
    spans = [s * 1e6 for s in res["exchange_s"]]
    assert spans and all(abs(s - want) < 0.01 for s in spans), (want, sorted(set(round(s, 3) for s in spans))[:8])
    assert res["collisions"] == 0


def test_sync_read_at_1mbps_every_cycle_exchanges_in_wire_model_time(tmp_path):
    """1 Mbps, Sync Read (one servo reports firmware 44), control_hz 1000:
    the firmware lowers the rate to what the exchange plus the cycle's CPU
    time fits, and every cycle exchanges (the old tenth-of-the-period margin
    gave 1 512 us for 1 541 us of work: every other cycle busy, 331 Hz).
    The simulated clock starts 0.5 s before the 32-bit micros() wraps:
    bring-up, upload and run go across it."""
    start_us = 2 ** 32 - 500000
    res = sr.measure(str(tmp_path / "run"), baud=1000000, read="sync", window_s=0.3, settle_s=0.1,
                     start_us=start_us)
    assert start_us + res["sim_s"] * 1e6 > 2 ** 32, "the session did not reach the wrap"
    _check_exact(res, 1000000, "sync")
    assert abs(res["achieved_hz"] - res["rate_hz"]) < 1.0, res["achieved_hz"]
    # every cycle's work fits its period: the CPU time before the first byte,
    # turnaround and exchange; and the cycle's whole CPU time
    period_us = 1e6 / res["rate_hz"]
    assert period_us >= max(PRE_US["sync"] + 1 + _exchange_us(1000000, "sync"), CYCLE_US)
    # send first, compute after (charging the whole 100 us before the first byte gave 0.875)
    assert res["achieved_hz"] >= RATIO_FLOOR * res["limit_hz"], (res["achieved_hz"], res["limit_hz"])


def test_fast_sync_read_goals_reach_the_servos(tmp_path):
    """1 Mbps, Fast Sync Read: one combined reply, the exchange as the wire
    model has it, and the trajectory's goals arrive at the emulated servos."""
    res = sr.measure(str(tmp_path / "run"), baud=1000000, read="fast", window_s=0.3, settle_s=0.1)
    _check_exact(res, 1000000, "fast")
    # the period fitted to the Fast Sync Read bring-up chose, not to Sync Read
    # (the Sync Read period gave 643 Hz, 0.746)
    assert res["achieved_hz"] >= RATIO_FLOOR * res["limit_hz"], (res["achieved_hz"], res["limit_hz"])
    assert res["rate_hz"] > 651, "faster than the Sync Read period (651 Hz)"
    assert 1e6 / res["rate_hz"] >= PRE_US["fast"] + 1 + _exchange_us(1000000, "fast")
    writes = res["goal_writes"]
    assert len(writes) >= 0.3 * res["rate_hz"] - 1
    assert all(sorted(w["heard_by"]) == [1, 2, 3, 4] for w in writes)
    r0 = [int(w["values"]["1"]) for w in writes]
    # the swing takes R0 from 2048 towards 2748 (1 - cos over 2 s): rising
    # through the window, never outside the trajectory's range
    assert min(r0) >= 2048 and max(r0) <= 2748, (min(r0), max(r0))
    assert r0 == sorted(r0) and r0[-1] - r0[0] > 50, (r0[0], r0[-1])


def test_rate_does_not_depend_on_host_load(tmp_path):
    """3 Mbps, Sync Read, with two CPU-bound processes beside the rig: the
    host is slower, simulated time is not. 1 kHz (the bus allows 2.2 kHz),
    every gap 1 000 us, every exchange its wire-model time."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        res = sr.measure(str(tmp_path / "run"), baud=3000000, read="sync", window_s=0.3, settle_s=0.1)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert res["rate_hz"] == 1000
    _check_exact(res, 3000000, "sync")
    assert res["limit_hz"] > 2000
