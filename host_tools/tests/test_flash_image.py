"""flash.py: what counts as a Due firmware image, and how bossac is called and read."""
import os
import shutil
import struct
import subprocess
import sys

import pytest

from flash_helpers import flash, write_image, due_image  # noqa: E402


def test_plausible_image_is_accepted_and_described(tmp_path):
    path = write_image(tmp_path, sp=0x20088000, reset=0x000801A5, size=10000)
    info = flash.check_image(path)
    assert (info.size, info.stack_pointer, info.reset_vector) == (10000, 0x20088000, 0x000801A5)
    assert "10000 bytes" in info.describe() and "0x20088000" in info.describe()


def test_stack_in_the_low_sram_bank_is_accepted(tmp_path):
    assert flash.check_image(write_image(tmp_path, sp=0x20010000)).stack_pointer == 0x20010000


def test_exactly_512_kb_is_accepted_one_byte_more_is_not(tmp_path):
    assert flash.check_image(write_image(tmp_path, size=512 * 1024)).size == 512 * 1024
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, "big.bin", size=512 * 1024 + 1))
    assert e.value.code == flash.EXIT_IMAGE
    assert "524289 bytes" in str(e.value) and "flash" in str(e.value)


@pytest.mark.parametrize("name, hint", [("firmware.elf", "objcopy -O binary"),
                                        ("FIRMWARE.ELF", "objcopy -O binary"),
                                        ("firmware.hex", "-I ihex"),
                                        ("firmware.ihex", "-I ihex")])
def test_elf_and_hex_names_are_refused_with_a_hint(tmp_path, name, hint):
    path = write_image(tmp_path, name)  # valid contents: the name alone decides
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(path)
    assert e.value.code == flash.EXIT_IMAGE
    assert hint in str(e.value) and name in str(e.value)


def test_elf_contents_under_a_bin_name_are_refused(tmp_path):
    path = write_image(tmp_path, data=b"\x7fELF\x01\x01\x01" + b"\0" * 100)
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(path)
    assert "ELF" in str(e.value) and e.value.code == flash.EXIT_IMAGE


def test_intel_hex_text_under_a_bin_name_is_refused(tmp_path):
    path = write_image(tmp_path, data=b":1000000000800820A5010800A9010800AB01080046\n" * 4)
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(path)
    assert "Intel HEX" in str(e.value)


def test_empty_file_is_refused(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, data=b""))
    assert "empty" in str(e.value) and e.value.code == flash.EXIT_IMAGE


def test_file_too_short_for_a_vector_table_is_refused(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, data=b"\x00\x80\x08\x20"))
    assert "too short" in str(e.value)


def test_missing_file_and_directory_are_refused(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(str(tmp_path / "nope.bin"))
    assert "cannot read" in str(e.value) and "nope.bin" in str(e.value)
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(str(tmp_path))
    assert "directory" in str(e.value)


@pytest.mark.parametrize("sp", [0x00000000, 0x1FFFFFFC, 0x20000000, 0x20088004,
                                0x20100000, 0xFFFFFFFF, 0x20087FFE])
def test_stack_pointer_outside_sram_or_misaligned_is_refused(tmp_path, sp):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, sp=sp))
    assert "stack pointer" in str(e.value) and ("0x%08X" % sp) in str(e.value)


def test_even_reset_vector_is_refused(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, reset=0x00080100))
    assert "Thumb" in str(e.value) and "0x00080100" in str(e.value)


@pytest.mark.parametrize("reset", [0x00000101, 0x0007FFFF, 0x00100001, 0x20070001])
def test_reset_vector_outside_flash_is_refused(tmp_path, reset):
    # 0x101: an image linked at address 0 (another chip, or a bootloader offset)
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, reset=reset))
    assert "outside" in str(e.value) and ("0x%08X" % reset) in str(e.value)


def test_reset_vector_past_the_end_of_the_file_is_refused(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(write_image(tmp_path, reset=0x00081001, size=4096))
    assert "past the end" in str(e.value)
    # the last byte of the file is still inside
    assert flash.check_image(write_image(tmp_path, "ok.bin", reset=0x00080FFF, size=4096))


def test_image_check_reads_the_words_little_endian(tmp_path):
    # the same words big-endian would be garbage: the check must fail on it
    data = struct.pack(">II", 0x20088000, 0x00080101) + b"\0" * 100
    with pytest.raises(flash.FlashError):
        flash.check_image(write_image(tmp_path, data=data))
    assert flash.check_image(write_image(tmp_path, "le.bin", data=due_image(size=512)))


# ---------------------------------------------------------------- bossac command

def test_port_argument_drops_dev_for_old_bossac_versions():
    assert flash.port_argument("/dev/ttyACM0") == "ttyACM0"
    assert flash.port_argument("/dev/pts/7") == "pts/7"
    assert flash.port_argument("ttyACM1") == "ttyACM1"
    assert flash.port_argument("COM5") == "COM5"


def test_command_for_upstream_bossac_uses_the_attached_usb_port_form():
    cmd = flash.bossac_command("/usr/bin/bossac", "/dev/ttyACM0", "fw.bin", "1.9.1")
    assert cmd == ["/usr/bin/bossac", "--port=ttyACM0", "--usb-port=0",
                   "-e", "-w", "-v", "-b", "fw.bin", "-R"]
    # the image is the only positional argument, right before -R
    assert [a for a in cmd[1:] if not a.startswith("-")] == ["fw.bin"]


@pytest.mark.parametrize("version", ["1.6.1-arduino", "1.3", None, "weird"])
def test_command_for_the_arduino_fork_or_unknown_version_uses_dash_u_false(version):
    cmd = flash.bossac_command("bossac", "/dev/ttyACM0", "fw.bin", version)
    assert cmd[1:4] == ["--port=ttyACM0", "-U", "false"]
    assert cmd[-3:] == ["-b", "fw.bin", "-R"]


def test_bossac_success_needs_exit_0_and_a_confirmed_verify():
    assert flash.interpret_bossac(0, "Write 10 bytes\nVerify successful\nDone", "p") is None
    err = flash.interpret_bossac(0, "Write 10 bytes\nDone", "p")
    assert err.code == flash.EXIT_VERIFY and "Verify successful" in str(err)


def test_bossac_verify_failure_is_reported_with_its_counts():
    err = flash.interpret_bossac(2, "Verify failed\nPage errors: 3\nByte errors: 17\n", "p")
    assert err.code == flash.EXIT_VERIFY
    assert "3 pages, 17 bytes" in str(err)
    # exit code 2 alone (newer bossac) also means verify failed
    assert flash.interpret_bossac(2, "", "p").code == flash.EXIT_VERIFY


def test_bossac_no_device_and_other_failures():
    err = flash.interpret_bossac(1, "No device found on ttyACM0\n", "/dev/ttyACM0")
    assert err.code == flash.EXIT_BOSSAC and "ERASE" in str(err) and "/dev/ttyACM0" in str(err)
    err = flash.interpret_bossac(1, "Erase flash\n\nFlash command failed\n", "p")
    assert err.code == flash.EXIT_BOSSAC and "exit code 1" in str(err)
    assert "Flash command failed" in str(err)


# ---------------------------------------------------------------- a real linker's output

FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "flash_fixtures")


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None
                    or shutil.which("arm-none-eabi-objcopy") is None,
                    reason="arm-none-eabi toolchain not installed")
def test_a_real_cortex_m3_build_passes_and_its_elf_does_not(tmp_path):
    elf = str(tmp_path / "tiny.elf")
    subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m3", "-mthumb", "-Os", "-nostdlib",
                    "-T", os.path.join(FIXTURES, "tiny_due.ld"),
                    os.path.join(FIXTURES, "tiny_due.c"), "-o", elf], check=True)
    binary = str(tmp_path / "tiny.bin")
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", elf, binary], check=True)
    info = flash.check_image(binary)
    assert info.stack_pointer == 0x20088000          # top of the 96 KB at 0x20070000
    assert info.reset_vector & 1 and 0x00080000 <= info.reset_vector < 0x00080000 + info.size
    renamed = str(tmp_path / "tiny-elf.bin")
    shutil.copy(elf, renamed)
    with pytest.raises(flash.FlashError) as e:
        flash.check_image(renamed)
    assert "ELF" in str(e.value)
