"""Full loop: bring-up writes every control-table entry the firmware relies on.

Servos left by another program with a lower PWM Limit (450: a blocked joint
would then draw 246 units, under the stall threshold), a low Position P Gain
(150), a Secondary ID and other gains are rewritten by bring-up and read
back; a servo changed between runs is refused by the next run's torque-on
read-back, which names the entry, its address and both values, and `reboot`
writes it again. The emulator's own power-on values differ from what the
firmware writes (P gain 800, Velocity Limit 330, Current Limit 689), so a
value the firmware did not write would show.
"""

import loop_util as lu
import rig as rig_mod
from loop_util import loop_rig  # noqa: F401  (fixture)

# What bring-up writes (chain.cpp kSettings with the default configuration;
# XH430-W210 e-manual factory values), by emulator register name.
DRIVE = {"pwm_limit": 885, "goal_pwm": 885, "current_limit": 648, "velocity_limit": 360,
         "position_p_gain": 900, "position_i_gain": 0, "position_d_gain": 0,
         "feedforward_1st_gain": 0, "feedforward_2nd_gain": 0, "secondary_id": 255,
         "shutdown": 52, "temperature_limit": 80, "drive_mode": 0, "operating_mode": 3,
         "profile_acceleration": 0, "profile_velocity": 0}

# What "another program" left behind, per actuator ID.
FOREIGN = {1: {"pwm_limit": 450, "goal_pwm": 450},
           2: {"position_p_gain": 150, "position_d_gain": 40},
           3: {"secondary_id": 7, "velocity_limit": 40, "feedforward_1st_gain": 10},
           4: {"current_limit": 100, "shutdown": 0}}


def _preset_chain(monkeypatch, values):
    """Make the rig's emulator start with these register values (before the
    firmware is started, so before its bring-up)."""
    real = rig_mod.RemoteChain

    def make(*a, **kw):
        c = real(*a, **kw)
        for dxl_id, regs in values.items():
            act = c.actuator(dxl_id)
            for name, v in regs.items():
                act.write(name, v, force=True)
        return c
    monkeypatch.setattr(rig_mod, "RemoteChain", make)


def _assert_drive(chain):
    for i in lu.IDS:
        a = chain.actuator(i)
        got = {n: a.read(n) for n in DRIVE}
        assert got == DRIVE, "ID %d: %s" % (i, {n: (got[n], DRIVE[n]) for n in DRIVE if got[n] != DRIVE[n]})


def test_servos_left_by_another_program_are_rewritten_at_bring_up(loop_rig, monkeypatch):  # noqa: F811
    _preset_chain(monkeypatch, FOREIGN)
    r = loop_rig(positions=lu.push_start_positions())
    _assert_drive(r.chain)
    # every actuator's addresses 9..115 were read back after the writes (four block Reads each)
    blocks = {}
    for i in r.chain.record.instructions:
        if i["instruction"] == "read":
            blocks.setdefault(i["id"], set()).add((i["address"], i["length"]))
    reads = {i for i, b in blocks.items() if b >= {(9, 23), (36, 28), (64, 36), (100, 16)}}
    assert reads == set(lu.IDS), "configuration read back from %s only" % sorted(reads)
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
    assert res.outcome == "finished", res.end


def test_servo_changed_between_runs_is_refused_by_name_then_rewritten(loop_rig):  # noqa: F811
    r = loop_rig(positions=lu.push_start_positions())
    link = r.link()
    assert r.upload(link, "PUSH", lu.preset("push")).text.startswith("stored")
    r.chain.actuator(1).write("pwm_limit", 450)  # torque is off: the EEPROM takes it
    for _ in range(3):  # a torque on that lost a reply on a loaded host is tried again
        res = lu.run_until_end(link, "PUSH", "smooth", timeout=60, retries=0)
        said = " ".join(res.events + [res.reply.line])
        if "no reply" not in said:
            break
    assert res.outcome in ("refused", "failed"), res.end
    assert "ID 1 (R0): PWM Limit (address 36) reads 450, expected 885" in said, res.events
    assert all(r.chain.actuator(i).read("torque_enable") == 0 for i in lu.IDS), "refused, yet torque went on"
    rb = None
    for _ in range(3):  # a starved emulator's late reply fails a reboot now and then (loaded host)
        try:
            rb = link.command("reboot", timeout=60)
            break
        except lu.LinkError as e:
            if "no reply" not in (e.line or ""):
                raise
    assert rb is not None and rb.ok, rb
    _assert_drive(r.chain)
    res = lu.run_until_end(link, "PUSH", "smooth", timeout=60)
    assert res.outcome == "finished", res.end
