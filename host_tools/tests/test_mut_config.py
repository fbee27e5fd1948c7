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
