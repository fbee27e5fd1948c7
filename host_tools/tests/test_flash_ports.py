"""flash.py: finding the Due's programming port, the 1200-baud touch, waiting for the port."""
import os
import sys
import termios
import tty

import pytest

from flash_helpers import (flash, port_info, programming, native, set_ports,  # noqa: E402
                           install_fake_bossac, FakeClock)


@pytest.fixture
def pty_port():
    """A pseudo-terminal standing in for the Due's port: (slave path, slave fd)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    attrs = termios.tcgetattr(slave)
    attrs[4] = attrs[5] = termios.B9600
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    yield os.ttyname(slave), slave
    os.close(slave)
    os.close(master)


def speeds(fd):
    """(input, output) speed of a terminal, as termios constants."""
    attrs = termios.tcgetattr(fd)
    return attrs[4], attrs[5]


# ---------------------------------------------------------------- discovery

def test_the_single_programming_port_is_found_among_other_ports(monkeypatch):
    set_ports(monkeypatch, [port_info("/dev/ttyS0"),
                            port_info("/dev/ttyUSB0", 0x0403, 0x6014, "FT1", "U2D2"),
                            programming("/dev/ttyACM3"),
                            port_info("/dev/ttyACM0", 0x2341, 0x0043, "UNO", "Arduino Uno")])
    assert flash.find_programming_port() == "/dev/ttyACM3"


def test_arduino_org_vendor_id_is_a_due_too(monkeypatch):
    set_ports(monkeypatch, [port_info("/dev/ttyACM0", 0x2A03, 0x003D, "X", "Due")])
    assert flash.find_programming_port() == "/dev/ttyACM0"


def test_programming_and_native_port_of_one_board_picks_programming(monkeypatch):
    set_ports(monkeypatch, [native("/dev/ttyACM0"), programming("/dev/ttyACM1")])
    assert flash.find_programming_port() == "/dev/ttyACM1"


def test_several_boards_are_listed_and_port_is_asked_for(monkeypatch):
    set_ports(monkeypatch, [programming("/dev/ttyACM2", "SN-B"), programming("/dev/ttyACM0", "SN-A")])
    with pytest.raises(flash.FlashError) as e:
        flash.find_programming_port()
    msg = str(e.value)
    assert e.value.code == flash.EXIT_PORT
    assert "several" in msg and "--port" in msg
    assert "/dev/ttyACM0" in msg and "/dev/ttyACM2" in msg and "SN-A" in msg and "SN-B" in msg
    assert msg.index("ttyACM0") < msg.index("ttyACM2")  # listed in order


def test_only_the_native_port_is_explained(monkeypatch):
    set_ports(monkeypatch, [native("/dev/ttyACM0")])
    with pytest.raises(flash.FlashError) as e:
        flash.find_programming_port()
    msg = str(e.value)
    assert e.value.code == flash.EXIT_PORT
    assert "native" in msg and "not the programming port" in msg and "DC jack" in msg
    assert "/dev/ttyACM0" in msg


def test_no_board_at_all(monkeypatch):
    set_ports(monkeypatch, [port_info("/dev/ttyS0"), port_info("/dev/ttyUSB0", 0x0403, 0x6014)])
    with pytest.raises(flash.FlashError) as e:
        flash.find_programming_port()
    assert e.value.code == flash.EXIT_PORT and "no Arduino Due found" in str(e.value)


def test_explicit_port_is_used_without_a_usb_id(monkeypatch, pty_port):
    set_ports(monkeypatch, [])
    assert flash.find_programming_port(pty_port[0]) == pty_port[0]


def test_explicit_port_that_is_the_native_port_is_refused(monkeypatch, pty_port):
    set_ports(monkeypatch, [native(pty_port[0])])
    with pytest.raises(flash.FlashError) as e:
        flash.find_programming_port(pty_port[0])
    assert "native USB port" in str(e.value)


def test_explicit_port_that_does_not_exist_is_refused(monkeypatch, tmp_path):
    set_ports(monkeypatch, [])
    with pytest.raises(flash.FlashError) as e:
        flash.find_programming_port(str(tmp_path / "ttyACM9"))
    assert "does not exist" in str(e.value) and e.value.code == flash.EXIT_PORT


# ---------------------------------------------------------------- the touch

def test_touch_sets_1200_baud_on_the_port(pty_port):
    path, slave = pty_port
    assert speeds(slave) == (termios.B9600, termios.B9600)
    flash.touch_1200(path)
    assert speeds(slave) == (termios.B1200, termios.B1200)


def test_touch_on_a_port_that_cannot_be_opened(tmp_path):
    with pytest.raises(flash.FlashError) as e:
        flash.touch_1200(str(tmp_path / "ttyACM0"))
    assert e.value.code == flash.EXIT_PORT and "1200 baud" in str(e.value)


def test_touch_hints_at_dialout_on_permission_denied():
    def opener(port, baud):
        raise flash.serial.SerialException("[Errno 13] could not open port %s: Permission denied" % port)
    with pytest.raises(flash.FlashError) as e:
        flash.touch_1200("/dev/ttyACM0", opener=opener)
    assert "dialout" in str(e.value)


# ---------------------------------------------------------------- waiting for the port

def test_port_that_stays_is_used_after_the_settle_time(monkeypatch):
    set_ports(monkeypatch, [programming("/dev/ttyACM0")])
    c = FakeClock()
    assert flash.wait_for_port("/dev/ttyACM0", timeout=5, settle=0.5,
                               clock=c.clock, sleep=c.sleep) == "/dev/ttyACM0"
    assert c.sleeps == [0.5]


def test_port_that_re_enumerates_under_another_name_is_found_by_usb_id(monkeypatch):
    c = FakeClock()
    start = c.now
    # gone for 1.2 s after the reset, then back as ttyACM1
    set_ports(monkeypatch, lambda *a, **k: [programming("/dev/ttyACM1")]
              if c.now - start >= 1.7 else [native("/dev/ttyACM5")])
    got = flash.wait_for_port("/dev/ttyACM0", timeout=5, settle=0.5, poll=0.1,
                              clock=c.clock, sleep=c.sleep)
    assert got == "/dev/ttyACM1"
    assert 1.7 <= c.now - start < 1.9


def test_port_that_never_comes_back_times_out(monkeypatch):
    set_ports(monkeypatch, [])
    c = FakeClock()
    start = c.now
    with pytest.raises(flash.FlashError) as e:
        flash.wait_for_port("/dev/ttyACM0", timeout=3, settle=0.5, poll=0.25,
                            clock=c.clock, sleep=c.sleep)
    assert e.value.code == flash.EXIT_TIMEOUT
    assert "3.0 s" in str(e.value) and "/dev/ttyACM0" in str(e.value)
    assert 3.5 <= c.now - start <= 4.0  # settle + time-out, not forever


def test_port_coming_back_as_two_programming_ports_is_ambiguous(monkeypatch):
    set_ports(monkeypatch, [programming("/dev/ttyACM1"), programming("/dev/ttyACM2")])
    c = FakeClock()
    with pytest.raises(flash.FlashError) as e:
        flash.wait_for_port("/dev/ttyACM0", timeout=3, clock=c.clock, sleep=c.sleep)
    assert "several" in str(e.value) and "--port" in str(e.value)


def test_unlisted_port_such_as_a_pty_counts_as_back_when_it_exists(monkeypatch, pty_port):
    set_ports(monkeypatch, [])
    c = FakeClock()
    assert flash.wait_for_port(pty_port[0], timeout=3, settle=0.1,
                               clock=c.clock, sleep=c.sleep) == pty_port[0]


# ---------------------------------------------------------------- finding bossac

def test_bossac_on_the_path_is_found(monkeypatch, tmp_path):
    fake = install_fake_bossac(tmp_path)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert flash.find_bossac(home=str(tmp_path / "home")) == fake


def test_platformio_tool_bossac_is_the_fallback(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    pkg = tmp_path / "home" / ".platformio" / "packages" / "tool-bossac"
    pkg.mkdir(parents=True)
    fake = install_fake_bossac(pkg)
    assert flash.find_bossac(home=str(tmp_path / "home")) == fake


def test_missing_bossac_says_how_to_install_it(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(flash.FlashError) as e:
        flash.find_bossac(home=str(tmp_path / "home"))
    assert e.value.code == flash.EXIT_NO_BOSSAC
    assert "sudo apt-get install bossa-cli" in str(e.value) and "PlatformIO" in str(e.value)


def test_bossac_override_must_be_an_executable(tmp_path):
    plain = tmp_path / "bossac"
    plain.write_text("not a program")
    with pytest.raises(flash.FlashError) as e:
        flash.find_bossac(str(plain))
    assert e.value.code == flash.EXIT_NO_BOSSAC and str(plain) in str(e.value)
    assert flash.find_bossac(install_fake_bossac(tmp_path, "mybossac")).endswith("mybossac")


def test_bossac_version_is_read_from_its_help(monkeypatch, tmp_path):
    fake = install_fake_bossac(tmp_path)
    monkeypatch.setenv("FAKE_BOSSAC_VERSION", "1.6.1-arduino")
    assert flash.bossac_version(fake) == "1.6.1-arduino"
