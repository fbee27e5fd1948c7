"""flash.py end to end: a pseudo-terminal as the Due's port and a fake bossac on the PATH."""
import os
import shutil
import subprocess
import sys
import termios
import time
import tty

import pytest

from flash_helpers import (flash, HOST_TOOLS, write_image, programming, native,  # noqa: E402
                           set_ports, install_fake_bossac, read_log)

FLASH_PY = os.path.join(HOST_TOOLS, "flash.py")


@pytest.fixture
def board(monkeypatch, tmp_path):
    """A pty listed as a Due programming port, a fake bossac on PATH and a firmware image."""
    master, slave = os.openpty()
    tty.setraw(slave)
    attrs = termios.tcgetattr(slave)
    attrs[4] = attrs[5] = termios.B115200
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    path = os.ttyname(slave)
    bindir = tmp_path / "bin"
    bindir.mkdir()
    install_fake_bossac(bindir)
    log = tmp_path / "bossac.log"
    monkeypatch.setenv("PATH", "%s%s%s" % (bindir, os.pathsep, os.environ.get("PATH", "")))
    monkeypatch.setenv("FAKE_BOSSAC_LOG", str(log))
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "ok")
    monkeypatch.setattr(flash, "SETTLE_S", 0.01)
    set_ports(monkeypatch, [native("/dev/ttyACM7"), programming(path)])

    class Board(object):
        pass
    b = Board()
    b.port, b.slave, b.log, b.bindir = path, slave, log, bindir
    b.image = write_image(tmp_path, size=60000)
    yield b
    os.close(slave)
    os.close(master)


def flash_runs(log):
    """The fake bossac's flashing runs (not the --help version queries)."""
    return [r for r in read_log(log) if "--help" not in r["args"]]


def test_flashes_through_the_found_port_after_the_touch(board, capsys):
    assert flash.main([board.image]) == flash.EXIT_OK
    out, err = capsys.readouterr()
    result = [l for l in out.splitlines() if "OK:" in l]
    assert len(result) == 1 and "60000 bytes" in result[0] and board.port in result[0]
    assert err == ""
    runs = flash_runs(board.log)
    assert len(runs) == 1
    args = runs[0]["args"]
    assert args == ["--port=" + board.port[len("/dev/"):], "--usb-port=0",
                    "-e", "-w", "-v", "-b", board.image, "-R"]
    # bossac found the port already at 1200 baud: the touch came first
    assert runs[0]["port_baud"] == termios.B1200


def test_bossac_progress_is_shown_as_it_comes(board, capsys):
    assert flash.main([board.image]) == flash.EXIT_OK
    out = capsys.readouterr().out
    assert "Write 60000 bytes to flash" in out and "Verify successful" in out
    assert out.index("Verify successful") < out.index("flash.py: OK:")


def test_quiet_prints_only_the_result_line(board, capsys):
    assert flash.main([board.image, "--port", board.port, "-q"]) == flash.EXIT_OK
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].startswith("flash.py: OK: flashed and verified")


def test_old_bossac_gets_dash_u_false(board, monkeypatch):
    monkeypatch.setenv("FAKE_BOSSAC_VERSION", "1.6.1-arduino")
    assert flash.main([board.image, "-q"]) == flash.EXIT_OK
    assert flash_runs(board.log)[0]["args"][1:3] == ["-U", "false"]


def test_verify_failure_is_a_clear_error(board, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "verify_fail")
    assert flash.main([board.image]) == flash.EXIT_VERIFY
    out, err = capsys.readouterr()
    assert "OK:" not in out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "verify FAILED" in lines[0] and "3 pages, 17 bytes" in lines[0]


def test_bossac_seeing_no_bootloader(board, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "nodevice")
    assert flash.main([board.image]) == flash.EXIT_BOSSAC
    assert "no SAM-BA bootloader" in capsys.readouterr().err


def test_bossac_failing_otherwise(board, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "fail")
    assert flash.main([board.image]) == flash.EXIT_BOSSAC
    assert "Flash command failed" in capsys.readouterr().err


def test_bossac_exiting_0_without_verify_is_not_success(board, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "silent")
    assert flash.main([board.image]) == flash.EXIT_VERIFY


def _running(pid):
    """True if pid is a live (not zombie) process."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (IOError, OSError):
        return False


def test_hanging_bossac_is_stopped_after_the_time_out(board, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_BOSSAC_MODE", "hang")
    t0 = time.monotonic()
    assert flash.main([board.image, "--timeout", "1.5"]) == flash.EXIT_TIMEOUT
    elapsed = time.monotonic() - t0
    assert 1.4 <= elapsed < 10
    err = capsys.readouterr().err
    assert "did not finish within 1.5 s" in err and "Erase flash" in err
    # its child went too (the whole process group is stopped)
    child = flash_runs(board.log)[0]["child_pid"]
    deadline = time.monotonic() + 5
    while _running(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _running(child)
    if alive:
        os.kill(child, 9)  # leave no orphan behind, then fail
    assert not alive


def test_dry_run_touches_nothing(board, capsys):
    assert flash.main([board.image, "--dry-run"]) == flash.EXIT_OK
    out = capsys.readouterr().out
    assert "would run: " in out and "--port=" + board.port[len("/dev/"):] in out
    assert "1200 baud" in out and "dry run: nothing written" in out
    assert flash_runs(board.log) == []  # only the version query ran
    assert termios.tcgetattr(board.slave)[5] == termios.B115200  # no touch


def test_dry_run_without_a_board_shows_the_plan_and_the_problem(board, monkeypatch, capsys):
    set_ports(monkeypatch, [native("/dev/ttyACM7")])
    assert flash.main([board.image, "--dry-run"]) == flash.EXIT_PORT
    out, err = capsys.readouterr()
    assert "would run: " in out and "--port=PORT" in out
    assert "native USB port" in err
    assert flash_runs(board.log) == []


def test_bad_image_stops_before_the_port_is_touched(board, tmp_path, capsys):
    elf = write_image(tmp_path, "firmware.elf")
    assert flash.main([elf]) == flash.EXIT_IMAGE
    assert "objcopy" in capsys.readouterr().err
    assert read_log(board.log) == []
    assert termios.tcgetattr(board.slave)[5] == termios.B115200


def test_several_boards_stop_with_a_list(board, monkeypatch, capsys):
    set_ports(monkeypatch, [programming(board.port, "A1"), programming("/dev/ttyACM9", "B2")])
    assert flash.main([board.image]) == flash.EXIT_PORT
    err = capsys.readouterr().err
    assert "A1" in err and "B2" in err and "--port" in err
    assert flash_runs(board.log) == []


def test_missing_bossac_is_an_error_with_install_advice(board, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert flash.main([board.image]) == flash.EXIT_NO_BOSSAC
    assert "apt-get install bossa-cli" in capsys.readouterr().err
    assert termios.tcgetattr(board.slave)[5] == termios.B115200


def test_bossac_option_overrides_the_path(board, monkeypatch, tmp_path):
    other = tmp_path / "elsewhere"
    other.mkdir()
    mine = install_fake_bossac(other, "bossac-1.7")
    os.remove(os.path.join(str(board.bindir), "bossac"))
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    assert flash.main([board.image, "--bossac", mine, "-q"]) == flash.EXIT_OK
    assert len(flash_runs(board.log)) == 1


def test_bad_command_line_is_a_usage_error(board, capsys):
    with pytest.raises(SystemExit) as e:
        flash.main([board.image, "--timeout", "0"])
    assert e.value.code == flash.EXIT_USAGE


# ---------------------------------------------------------------- as a program

def _run_script(args, env):
    return subprocess.run([sys.executable, FLASH_PY] + args, env=env, capture_output=True,
                          text=True, timeout=60)


def test_script_end_to_end_with_explicit_port(board):
    env = dict(os.environ)
    r = _run_script([board.image, "--port", board.port], env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith("flash.py: OK: flashed and verified")
    runs = flash_runs(board.log)
    assert len(runs) == 1 and runs[0]["port_baud"] == termios.B1200


@pytest.mark.parametrize("name, data, code", [
    ("fw.elf", b"\x7fELF" + b"\0" * 60, flash.EXIT_IMAGE),
    ("fw.bin", b"", flash.EXIT_IMAGE),
    ("fw.bin", b"\xff" * 64, flash.EXIT_IMAGE),
])
def test_script_errors_are_one_line_without_traceback(tmp_path, name, data, code):
    path = write_image(tmp_path, name, data=data)
    r = _run_script([path, "--port", "/dev/null"], dict(os.environ))
    assert r.returncode == code
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("flash.py: FAILED:")


def test_script_reports_a_missing_board(tmp_path):
    # a pyserial port listing on this machine finds no Due (CI has none);
    # the run must end in a clear error, never a traceback
    path = write_image(tmp_path)
    bindir = tmp_path / "bin"
    bindir.mkdir()
    install_fake_bossac(bindir)
    env = dict(os.environ, PATH="%s%s%s" % (bindir, os.pathsep, os.environ["PATH"]))
    # Exit 0 ("flashed") with no board is the very bug this test is for: it
    # must fail, never skip (issue 14). A machine with a real Due attached is
    # makes this fail: unplug it for the test run.
    r = _run_script([path], env)
    assert r.returncode != 0, "flash.py reported success with no board to flash:\n" + r.stdout
    assert r.returncode == flash.EXIT_PORT and "Traceback" not in r.stderr
    assert r.stdout.count("OK:") == 0


def test_real_bossac_accepts_the_command_line(board, monkeypatch, capsys):
    # The installed bossac parses our arguments (no "extra arguments found")
    # and, finding no SAM-BA on the pty, says so: mapped to a clear error.
    # It runs in make test, never skips: bossa-cli is in scripts/ensure_deps.sh.
    monkeypatch.setenv("PATH", os.environ["PATH"].split(os.pathsep, 1)[1])
    real = shutil.which("bossac")
    if real is None:
        pytest.fail("bossac is not installed: run scripts/ensure_deps.sh (Debian package bossa-cli)")
    assert flash.main([board.image, "--bossac", real, "--timeout", "30"]) == flash.EXIT_BOSSAC
    err = capsys.readouterr().err
    assert "no SAM-BA bootloader on " + board.port in err
