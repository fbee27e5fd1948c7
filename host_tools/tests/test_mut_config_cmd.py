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
