"""`perseus status` shows the arm's state readably: joints in degrees, a
goal not sent yet as such, a latched servo error called out (issue 24 §4)."""
from perseus.cli.arm import readable_status

REPLY = ["board=native chain=online baud=1000000 torque=on job=PUSH version=c1330b1 bus_read=fast_sync",
         "phase=smooth rate_hz=100 cycles=67 exchanges=5 busy_cycles=2 max_cycle_us=194",
         "R0 id=1 present=2560 goal=2572 reply=ok misses=0 error=0",
         "R1 id=2 present=2048 goal=none reply=ok misses=0 error=0",
         "R2 id=3 present=1536 goal=1536 reply=bad misses=3 error=overload",
         "GRIP id=4 present=1025 goal=1025 reply=ok misses=0 error=0",
         "store=2 logs=1 config_errors=0 network=listening on port 7777 tcp_control=enabled"]


def test_status_reads_in_degrees():
    lines = readable_status(REPLY)
    text = "\n".join(lines)
    assert "chain online at 1000000 baud, torque on, running: PUSH" in text
    assert "phase smooth, 100 Hz, worst cycle 194 us" in text
    r0 = next(l for l in lines if l.strip().startswith("R0"))
    assert "+45.0 deg" in r0 and "+46.1 deg" in r0
    assert "none" in next(l for l in lines if l.strip().startswith("R1"))
    r2 = next(l for l in lines if l.strip().startswith("R2"))
    assert "-45.0 deg" in r2 and "ERROR overload" in r2 and "misses 3" in r2
    assert "+90.0 deg" in next(l for l in lines if l.strip().startswith("gripper"))
    assert lines[-1] == REPLY[-1]
