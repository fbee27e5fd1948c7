"""scripts/due_build.py (`make due`): finding the SAM core, WiFi and SD sources, the exit
status when they are absent, and the build itself with its 48 KB static RAM budget.
The build tests need the sources (ARDUINO_SAM_DIR etc., PlatformIO or Arduino15)."""
import os
import subprocess
import sys

import pytest

import due_build  # scripts/ is on pytest.ini's pythonpath

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def fake_tree(tmp_path, name, files):
    d = tmp_path / name
    for rel, text in files.items():
        p = d / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return str(d)


def fake_sources(tmp_path, sam="1.6.12", wifi="1.2.7", sd="1.3.0"):
    return {
        "ARDUINO_SAM_DIR": fake_tree(tmp_path, "sam", {"platform.txt": "name=x\nversion=%s\n" % sam,
                                                       "cores/arduino/Arduino.h": ""}),
        "ARDUINO_WIFI_DIR": fake_tree(tmp_path, "wifi", {"library.properties": "version=%s\n" % wifi,
                                                         "src/WiFi.h": ""}),
        "ARDUINO_SD_DIR": fake_tree(tmp_path, "sd", {"library.properties": "version=%s\n" % sd,
                                                     "src/SD.h": ""}),
    }


def test_the_env_variables_name_the_sources(tmp_path):
    env = fake_sources(tmp_path)
    found = due_build.locate(env)
    assert found == {"sam": env["ARDUINO_SAM_DIR"], "wifi": env["ARDUINO_WIFI_DIR"], "sd": env["ARDUINO_SD_DIR"]}


def test_another_version_is_refused_by_name(tmp_path):
    env = fake_sources(tmp_path, wifi="1.2.6")
    with pytest.raises(due_build.SourcesMissing) as e:
        due_build.locate(env)
    assert "WiFi library 1.2.7 not found" in str(e.value)
    assert "version 1.2.6, not 1.2.7" in str(e.value)
    assert "SAM core" not in str(e.value)


def test_platformio_numbers_the_core_by_its_own_scheme(tmp_path):
    d = fake_tree(tmp_path, "framework-arduino-sam", {"package.json": '{"name": "x", "version": "1.10612.1"}'})
    assert due_build.sam_version(d) == "1.6.12"


def test_without_sources_it_says_what_to_install_and_exits_3(tmp_path):
    env = {"HOME": str(tmp_path), "PATH": os.environ["PATH"]}
    p = subprocess.run([sys.executable, os.path.join(ROOT, "scripts/due_build.py"), "--out", str(tmp_path / "b")],
                       env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == due_build.EXIT_NO_SOURCES == 3
    for what in ("Arduino SAM core 1.6.12 not found", "WiFi library 1.2.7 not found", "SD library 1.3.0 not found",
                 "ARDUINO_SAM_DIR", "arduino-cli core install arduino:sam@1.6.12", "pio pkg install -e due"):
        assert what in p.stderr
    assert not (tmp_path / "b").exists()


def test_a_bad_argument_exits_2(capsys):
    assert due_build.main(["--jobs", "0"]) == due_build.EXIT_USAGE
    assert "--jobs must be at least 1" in capsys.readouterr().err


def _have_sources():
    try:
        due_build.locate()
        return True
    except due_build.SourcesMissing:
        return False


needs_sources = pytest.mark.skipif(not _have_sources(), reason="Arduino SAM core 1.6.12 / WiFi 1.2.7 / SD 1.3.0 "
                                   "sources absent (ARDUINO_SAM_DIR etc.): the Due image is not built")


@needs_sources
def test_the_image_builds_within_the_budget_with_the_flags_of_platformio_ini(monkeypatch, capsys):
    out = os.path.join(ROOT, "build/due")
    assert due_build.main(["--out", out]) == 0
    elf = os.path.join(out, "perseus-due.elf")
    flash, ram = due_build.sizes(elf)
    assert 100000 < flash < due_build.FLASH_MAX
    assert 30000 < ram <= due_build.STATIC_RAM_MAX
    assert "static RAM %d B" % ram in capsys.readouterr().out
    with open(os.path.join(out, "build.ninja")) as f:
        ninja = f.read()
    for flag in ("-O2", "-flto", "-ffat-lto-objects", "-std=gnu++11", "-fno-rtti", "-fno-exceptions",
                 "-D__SAM3X8E__", "-DF_CPU=84000000L", "--specs=nano.specs"):
        assert flag in ninja
    # the BIN starts with the vector table: initial stack in RAM, reset handler in flash (Thumb)
    with open(os.path.join(out, "perseus-due.bin"), "rb") as f:
        head = f.read(8)
    sp, reset = int.from_bytes(head[:4], "little"), int.from_bytes(head[4:], "little")
    assert 0x20070000 <= sp <= 0x20088000
    assert 0x80000 <= reset < 0x100000 and reset & 1
    # over the budget (here made small) it fails with its own status
    monkeypatch.setattr(due_build, "STATIC_RAM_MAX", ram - 1)
    assert due_build.main(["--out", out]) == due_build.EXIT_OVER_BUDGET
    assert "above the 48 KB budget" in capsys.readouterr().err
