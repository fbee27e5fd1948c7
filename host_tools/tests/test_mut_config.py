"""PERSEUS.CFG values as perseus.config reads them, on an edge `make mutants`
found untested (docs/testing.md), as the device's config_check sees it too: a quoted value whose last character is a
backslash is unclosed, not an escape past the end of the line."""
from perseus import config


def test_a_quoted_value_ending_in_a_backslash_is_unclosed():
    rep = config.parse('wifi_ssid = "lab\\\nwifi_password = "password\\\\"\n')
    errs = [(p.line, p.key, p.message) for p in rep.problems if p.severity == "error"]
    assert errs == [(1, "wifi_ssid", "missing closing '\"' (entry ignored)")]
    assert "wifi_ssid" not in rep.values and rep.values["wifi_password"] == "password\\"


def test_the_bus_watchdog_takes_multiples_of_20_ms_only():
    errs = lambda text: [p.message for p in config.parse(text).problems if p.severity == "error"]
    assert errs("bus_watchdog_ms = 40\n") == []
    assert errs("bus_watchdog_ms = 30\n") == ["30 is not a multiple of 20 (expected 0 = off, or 20..2540 in steps of 20)"]


def _errors(text):
    return [p.message for p in config.parse(text).problems if p.severity == "error"]


def test_return_delay_is_the_servos_register_range_in_us():
    # the XH430's Return Delay Time register: 0..254 steps of 2 us, so 0..508 us, never negative
    assert _errors("return_delay_us = 0\n") == []
    assert _errors("return_delay_us = 508\n") == []
    assert _errors("return_delay_us = 510\n") == ["510 is out of range (expected 0..508)"]
    assert _errors("return_delay_us = -2\n") == ["'-2' is not a whole number (expected 0..508)"]


def test_link_lengths_are_refused_past_one_metre():
    for key in ("link0_mm", "link1_mm", "link2_mm"):
        assert _errors("%s = 1000\n" % key) == []
        assert _errors("%s = 1001\n" % key) == ["1001 is out of range (expected 10..1000)"]


def test_the_legacy_interval_keeps_1024_waypoints_within_the_hour():
    # 1023 intervals between 1024 waypoints within the 3 600 000 ms longest trajectory
    longest = 3600000 // 1023
    assert 1023 * longest <= 3600000 < 1023 * (longest + 1)
    assert _errors("legacy_interval_ms = %d\n" % longest) == []
    assert _errors("legacy_interval_ms = %d\n" % (longest + 1)) == [
        "%d is out of range (expected 1..%d)" % (longest + 1, longest)]


def test_the_bus_takes_the_xh430_rates_the_due_can_drive():
    # the XH430's Baud Rate register: 9600 .. 4.5 M; the Due's USART stops at 3 M
    for b in (9600, 57600, 115200, 1000000, 2000000, 3000000):
        assert _errors("bus_baud = %d\n" % b) == []
    assert _errors("bus_baud = 3000001\n") == [
        "'3000001' is not a Dynamixel rate (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)"]
    assert _errors("bus_baud = 4500000\n") == [
        "'4500000' is beyond the Due's USART (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)"]


def test_the_root_offset_is_0_to_500_mm_and_never_negative():
    assert _errors("root_offset_mm = 0\n") == []
    assert _errors("root_offset_mm = 500\n") == []
    assert _errors("root_offset_mm = 501\n") == ["501 is out of range (expected 0..500)"]
    assert _errors("root_offset_mm = -1\n") == ["'-1' is not a whole number (expected 0..500)"]
    assert "root_offset_mm" not in config.parse("root_offset_mm = -1\n").values
