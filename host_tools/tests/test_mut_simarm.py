"""The simulated arm's processes (perseus.simarm) on what `make mutants` found
untested (docs/testing.md): stop() ends both the firmware and the emulator."""
import signal
import subprocess

from perseus.simarm import SimArm


def test_stop_ends_the_firmware_and_the_emulator(tmp_path):
    arm = SimArm(str(tmp_path), binary="/bin/true")
    arm.fw = subprocess.Popen(["sleep", "60"])
    arm.emu = subprocess.Popen(["sleep", "60"])
    try:
        assert arm.stop() == -signal.SIGTERM
        assert arm.fw.poll() == -signal.SIGTERM and arm.emu.poll() == -signal.SIGTERM
    finally:
        for p in (arm.fw, arm.emu):
            if p.poll() is None:
                p.kill()
                p.wait()


def test_an_emulator_that_does_not_start_is_an_error_with_its_words(tmp_path, monkeypatch):
    import pytest
    from perseus import simarm
    said = "echo no serial port; echo busy >&2; exit 1"
    monkeypatch.setattr(simarm.emulator, "command", lambda: ["sh", "-c", said, "x"])
    arm = SimArm(str(tmp_path), binary="/bin/true")
    with pytest.raises(simarm.SimError) as e:
        arm.start()
    arm.emu.wait()
    assert str(e.value) == "the emulator did not start: no serial port busy\n"


def test_start_returns_once_the_chain_is_up_not_at_the_banner(tmp_path, monkeypatch):
    import os
    from perseus import simarm
    serving = "echo xh430-emulator: serving; exec sleep 30"
    monkeypatch.setattr(simarm.emulator, "command", lambda: ["sh", "-c", serving, "x"])
    fw = tmp_path / "fake-native"
    fw.write_text("#!/bin/sh\necho 'perseus-native: bus x tcp 127.0.0.1:4567, control 1000 us'\n"
                  "sleep 0.5\necho '* chain ok bring-up 4 actuators'\nexec sleep 30\n")
    os.chmod(str(fw), 0o755)
    arm = SimArm(str(tmp_path / "w"), binary=str(fw))
    os.makedirs(arm.workdir)
    try:
        arm.start(timeout=20.0)
        assert arm.port == 4567
        assert any(l.startswith("* chain ok bring-up") for l in arm.fw_lines)
    finally:
        arm.stop()
