"""Faults on the Due image in the virtual Due, as test_loop_faults.py has them on native: a servo
removed, a burst of CRC errors, an overload, mid-run, are reported with the servo's id and the
run ends; the firmware keeps answering over the virtual WiFi. The virtual Due runs in a thread, paced to wall time; the test talks to it with
host_tools' Link over the shield's localhost bridge, authenticated.
Skipped, in one line, where the SAM core / WiFi / SD sources are absent."""
import os
import re
import secrets
import threading
import time

import pytest

import due_image

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

due_image.require_sources()

import loop_util as lu  # noqa: E402
from xh430emu.simtime import SimChain  # noqa: E402
from perseus.link import Link  # noqa: E402
from virtual_due import sdcard, wifi  # noqa: E402
from virtual_due.machine import VirtualDue  # noqa: E402


class Running(object):
    """The virtual Due in a thread, its simulated clock no faster than the wall clock."""

    def __init__(self, tmp_path):
        elf = due_image.elf()
        self.key = secrets.token_bytes(32)
        card = str(tmp_path / "card.img")
        sdcard.make_image(card, {"PERSEUS.CFG": "control_hz = 100\nbus_baud = 1000000\nwifi_ssid = LabNet\n"
                                                "wifi_password = virtual-due-net\nlink_key = %s\n" % self.key.hex()})
        self.chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=1000000, positions=lu.push_start_positions())
        self.shield = wifi.WifiShield(0)
        self.due = VirtualDue(elf, chain=self.chain, card=card, wifi=self.shield)
        self.stop = False
        self.error = None
        self.thread = threading.Thread(target=self._run, name="virtual-due", daemon=True)
        self.thread.start()

    def _run(self):
        wall0 = time.monotonic()

        def poll(d):
            ahead = d.sim_s() - (time.monotonic() - wall0)
            if ahead > 0.002:
                time.sleep(min(ahead, 0.02))
        try:
            self.due.run(until=lambda d: self.stop, max_s=600, max_wall_s=600, poll=poll)
        except Exception as e:  # reported by the test, not lost in the thread
            self.error = e

    def wait_ready(self, timeout=120):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end and self.error is None:
            if self.shield.bridge_port and b"bring-up: done" in self.due.console_out:
                return self.shield.bridge_port
            time.sleep(0.05)
        raise AssertionError("the virtual Due did not come up: %s\n%s" % (
            self.error, bytes(self.due.console_out).decode("latin-1")[-2000:]))

    def close(self):
        self.stop = True
        self.thread.join(timeout=60)
        self.shield.close()


def _inject(chain, kind):
    """Apply the fault; (actuator id, kind of the emulator's record event that marks it)."""
    if kind == "removed":
        chain.remove(2)
        return 2, "fault"
    if kind == "crc-burst":
        chain.corrupt_replies(2, 20)
        return 2, "fault"
    chain.raise_hardware_error(3, "overload")
    return 3, "hardware_error"


def _run_mid_way(vd):
    port = vd.wait_ready()
    link = Link.tcp("127.0.0.1", port, timeout=20)
    link.authenticate(vd.key)
    reply = link.upload("PUSH", lu.preset("push"), timeout=60)
    assert reply.text.startswith("stored"), reply.line
    t_cmd, seen = lu.run_to_waypoint(link, "PUSH", 5)
    return port, link, seen


@pytest.mark.parametrize("kind", ["removed", "crc-burst", "overload"])
def test_a_fault_mid_run_is_reported_with_the_servo_id_and_the_run_ends(tmp_path, kind):
    vd = Running(tmp_path)
    try:
        port, link, seen = _run_mid_way(vd)
        dxl_id, event_kind = _inject(vd.chain, kind)
        end = lu.wait_event(link, r"^run (finished|stopped|failed)", 30, seen)
        f = lu.fields(end)
        assert end.startswith("run failed name=PUSH"), end
        assert f.get("id") == str(dxl_id) and f.get("channel") == "R%d" % (dxl_id - 1), end
        st = link.command("status", timeout=20)
        assert any(line.startswith("last_run=PUSH result=failed") for line in st.data), st.data
        if kind == "removed":
            r1 = [line for line in st.data if line.startswith("R1 id=2")]
            assert r1 and "reply=bad" in r1[0], st.data
        assert link.command("list", timeout=20).ok
        link.close()
        assert vd.error is None and vd.due.failure is None
        # the fault was seen by the bus within the firmware's miss budget: the run's last goal write
        # follows the removal within a few control cycles (100 Hz)
        rec = vd.chain.record
        t_inj = [e["t"] for e in rec.events if e["kind"] == event_kind and e["id"] == dxl_id][0]
        goals = [i["t_wire"] for i in rec.instructions
                 if i["instruction"] == "sync_write" and i["address"] == lu.GOAL_POSITION]
        assert 0 < goals[-1] - t_inj < 0.1
    finally:
        vd.close()


def test_the_card_removed_mid_run_is_told_and_the_run_goes_on(tmp_path):
    # the run log cannot be written: the operator is told once, the arm finishes the maneuver
    # (stopping it half-way would be the surprise), nothing hangs: the firmware still answers
    vd = Running(tmp_path)
    try:
        port, link, seen = _run_mid_way(vd)
        vd.due.card.remove()
        told = lu.wait_event(link, r"^log R\d+ write failed: .*\(the run goes on\)", 30, seen)
        end = lu.wait_event(link, r"^run (finished|stopped|failed)", 30, seen)
        assert end.startswith("run finished name=PUSH") and "waypoints=23/23" in end, (told, end)
        st = link.command("status", timeout=20)
        assert any(line.startswith("last_run=PUSH result=finished") for line in st.data), st.data
        link.close()
        assert vd.error is None and vd.due.failure is None
    finally:
        vd.close()


def test_the_controller_gone_mid_run_holds_the_arm(tmp_path):
    # the laptop that started the run drops off the WiFi (its connection closes without giving
    # control up): on_controller_lost's default holds the arm where it is
    vd = Running(tmp_path)
    try:
        port, link, seen = _run_mid_way(vd)
        link.close()
        t_gone = vd.chain.now()
        time.sleep(1.5)
        other = Link.tcp("127.0.0.1", port, timeout=20)
        other.authenticate(vd.key)
        st = other.command("status", timeout=20)
        assert any(line.startswith("last_run=PUSH result=stopped") for line in st.data), st.data
        other.close()
        assert b"on_controller_lost=hold" in vd.due.console_out
        # the goals stop moving soon after the close (the run had 1.5 s to go): the hold's goal
        # write, if any, is the last, within 0.3 s
        rec = vd.chain.record
        goals = [(i["t_wire"], tuple(sorted((i["values"] or {}).items())))
                 for i in rec.instructions if i["instruction"] == "sync_write" and i["address"] == lu.GOAL_POSITION]
        assert goals and goals[0][0] < t_gone, "no goal was written during the run"
        assert goals[-1][0] < t_gone + 0.3, (goals[-1][0] - t_gone)
        assert len(set(g for t, g in goals if t > t_gone + 0.1)) <= 1
        assert vd.error is None and vd.due.failure is None
    finally:
        vd.close()


def _console_status(vd, timeout=20):
    """`status` typed on the console (the USB link): its reply's lines."""
    n0 = len(vd.due.console_out)
    vd.due.type("status\n")
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        out = bytes(vd.due.console_out[n0:]).decode("latin-1")
        if "ok status" in out:
            return [line[2:] for line in out.splitlines() if line.startswith("| ")]
        time.sleep(0.05)
    where = sorted(vd.due.loop_max_where.items(), key=lambda x: -x[1])[:6]
    raise AssertionError("no status on the console: %r (longest loop() call %d cycles, in %s)" % (
        bytes(vd.due.console_out[n0:])[-500:], vd.due.loop_max, where))


def _network(lines):
    return [line.split("network=", 1)[1] for line in lines if "network=" in line][0]


def test_the_wifi_shield_dying_mid_run_is_told_and_the_network_comes_back(tmp_path):
    # the shield loses power mid-run: its SPI answers nothing, the laptop's connection drops.
    # Nothing resets (the watchdog does not fire), the run ends (held for its lost controller,
    # or finished if it ended first), the console says what happened; when the shield is back
    # the firmware joins again and serves a new connection.
    vd = Running(tmp_path)
    try:
        port, link, seen = _run_mid_way(vd)
        n0 = len(vd.due.console_out)
        vd.shield.power_loss()
        t_end = time.monotonic() + 30
        while time.monotonic() < t_end and not re.search(rb"\* run (finished|stopped) name=PUSH .*\n",
                                                         bytes(vd.due.console_out[n0:])):
            time.sleep(0.05)
        told = bytes(vd.due.console_out[n0:]).decode("latin-1")
        assert re.search(r"\* run (finished|stopped) name=PUSH", told), told[-1500:]
        # while it stays dead, through the rejoins it is tried with: said as such, never as a
        # refusal of the network settings (what the library makes of no answer)
        seen_nets = []
        t_end = time.monotonic() + 8
        while time.monotonic() < t_end:
            seen_nets.append(_network(_console_status(vd)))
            time.sleep(0.5)
        assert any("the WiFi shield does not answer" in n for n in seen_nets), seen_nets
        assert not any("refused" in n or n.startswith("listening") for n in seen_nets[2:]), seen_nets
        net = seen_nets[-1]
        vd.shield.power_back()
        t_end = time.monotonic() + 60
        while not net.startswith("listening on ") and time.monotonic() < t_end:
            time.sleep(0.5)
            net = _network(_console_status(vd))
        assert net.startswith("listening on "), net
        other = Link.tcp("127.0.0.1", port, timeout=20)
        other.authenticate(vd.key)
        st = other.command("status", timeout=20)
        assert any(re.match(r"last_run=PUSH result=(finished|stopped)", line) for line in st.data), st.data
        other.close()
        assert vd.error is None and vd.due.failure is None
    finally:
        vd.close()
