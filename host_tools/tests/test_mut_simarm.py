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
