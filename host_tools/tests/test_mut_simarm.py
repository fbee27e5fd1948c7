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
