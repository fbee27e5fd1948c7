"""`perseus config check` (perseus.cli.config_cmd) on what `make mutants`
found untested (docs/testing.md): the device's verdict lines as printed, and
an unreadable file as bad input (exit code 2)."""
import argparse
import os

import pytest

from perseus import config
from perseus.cli import config_cmd


def _check(path):
    return config_cmd.check(argparse.Namespace(file=str(path), build=None))


def test_an_unreadable_file_is_bad_input(tmp_path, capsys):
    assert _check(tmp_path / "NONE.CFG") == 2
    assert "perseus config check: cannot read %s: No such file or directory" % (tmp_path / "NONE.CFG") in \
        capsys.readouterr().err


@pytest.mark.skipif(not os.path.exists(config.tool_path()), reason="build/native not built (make native)")
def test_the_devices_verdict_is_printed_line_by_line(tmp_path, capsys):
    cfg = tmp_path / "PERSEUS.CFG"
    cfg.write_text("control_hz = 7\n")
    assert _check(cfg) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "the device's verdict (firmware/lib/settings):"
    dev = config.device_verdict([str(cfg)])[str(cfg)]
    assert len(dev["reports"]) >= 2
    assert out[1:1 + len(dev["reports"])] == ["  " + r["text"] for r in dev["reports"]]
    assert out[-1] == "%s: REFUSED: 1 entry the device refuses (each keeps its default)" % cfg


def test_without_the_device_tool_the_hosts_problems_are_printed(tmp_path, capsys):
    cfg = tmp_path / "PERSEUS.CFG"
    cfg.write_text("control_hz = 7\n")
    rc = config_cmd.check(argparse.Namespace(file=str(cfg), build=str(tmp_path / "no-build")))
    out = capsys.readouterr().out.splitlines()
    assert rc == 1
    assert out[0].startswith("note: ") and "is not built" in out[0]
    assert out[1] == "%s: %s" % (cfg, config.parse("control_hz = 7\n").errors[0])
    assert "control_hz" in out[1] and out[-1].startswith("%s: REFUSED: 1 entry" % cfg)


def test_new_writes_the_key_file_readable_by_the_user_only(tmp_path, capsys):
    out = tmp_path / "PERSEUS.CFG"
    a = argparse.Namespace(output=str(out), key_file=None, force=False, ssid="lab", password="12345678")
    assert config_cmd.new(a) == 0
    key_file = tmp_path / "PERSEUS.key"
    assert os.stat(str(key_file)).st_mode & 0o777 == 0o600
    assert os.stat(str(out)).st_mode & 0o777 == 0o600
    assert len(key_file.read_text().strip()) == 64


def test_a_weak_key_is_a_warning_line_and_the_file_is_still_ok(tmp_path, capsys):
    cfg = tmp_path / "PERSEUS.CFG"
    cfg.write_text("link_key = %s\n" % ("12" * 32))              # the device takes it; only two digits
    rc = config_cmd.check(argparse.Namespace(file=str(cfg), build=str(tmp_path / "no-build")))
    out = capsys.readouterr().out.splitlines()
    assert rc == 0
    warning = config.parse(cfg.read_text()).warnings[0]
    assert out[-2:] == ["warning: %s: %s" % (cfg, warning), "%s: ok (with warnings)" % cfg]
