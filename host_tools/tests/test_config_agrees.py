"""Host and device agree on configuration files: perseus.config.parse() refuses
exactly the entries the firmware's own parser (build/native/tools/config_check,
firmware/lib/settings) refuses, on a corpus of good and bad files; and the
issue's four mistakes are each caught by `perseus check --config`."""
import os

import pytest

from perseus import config

GOOD_KEY = "3f9c2a71d84e06b5c1f7e93a20d6b48e5a17c9f30e2d84b6a1c5f7093e2b4d68"
CORPUS = {
    "good": "link_key = %s\nbus_baud = 1000000\ncontrol_hz = 100\nids = 1, 2, 3, 4\n" % GOOD_KEY,
    "defaults": "# nothing set\n",
    "four_mistakes": "contrl_hz = 100\nbus_baud = 100000\njoint_limit_deg = 95\nlink_key = 1234\n",
    "quoted": 'wifi_ssid = "lab net"\nwifi_password = "12345678"  # comment\nlink_key = "%s"\n' % GOOD_KEY,
    "bad_quote": 'wifi_ssid = "lab\n',
    "no_equals": "control_hz 100\n",
    "dup": "control_hz = 100\ncontrol_hz = 200\n",
    "ranges": "tcp_port = 0\nreturn_delay_us = 3\nbus_watchdog_ms = 30\nlog_keep = 101\nstep_timeout_ms = 99\n",
    "numbers": "control_hz = 1e2\ntracking_limit = -5\nlink0_mm = 100mm\n",
    "ids": "ids = 1,2,3\n",
    "ids_dup": "ids = 1,2,2,4\n",
    "ids_big": "ids = 1,2,3,300\n",
    "ids_trailing": "ids = 1,2,3,\n",
    "zero_key": "link_key = " + "0" * 64 + "\n",
    "hex_key": "link_key = " + "g" * 64 + "\n",
    "due_baud": "bus_baud = 4500000\n",
    "body": "body_xmin_mm = 200\nbody_xmax_mm = 100\nbody_ymin_mm = -3000\n",
    "password": "wifi_password = short\n",
    "case": "CONTROL_HZ = 200\nBus_Baud = 57600\n",
    "crlf": "control_hz = 200\r\nbus_baud = 7\r\n",
    "words": "torque_check = warn\non_controller_lost = continue\n",
    "words_bad": "torque_check = maybe\non_controller_lost = Hold\n",
    "words_quoted": 'torque_check = "require"  # the default\non_controller_lost = hold # comment\n',
    "torque_twice": "torque_check = warn\nTORQUE_CHECK = require\n",
}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("cfg")
    paths = {}
    for name, text in CORPUS.items():
        p = d / (name + ".cfg")
        p.write_bytes(text.encode("ascii"))
        paths[name] = str(p)
    return paths


def test_host_and_device_refuse_the_same_entries(corpus):
    dev = config.device_verdict(list(corpus.values()))
    if dev is None:
        pytest.fail("%s is not built: run `make native`" % config.tool_path())
    for name, path in corpus.items():
        host = config.read(path)
        host_lines = sorted(p.line for p in host.errors)
        dev_lines = sorted(r["line"] for r in dev[path]["reports"] if r["severity"] == "error")
        assert host_lines == dev_lines, "%s: host refuses lines %s, device %s (%s)" % (
            name, host_lines, dev_lines, [r["text"] for r in dev[path]["reports"]])
        assert len(host.errors) == dev[path]["refused"], name


def test_the_four_mistakes_are_each_named(corpus):
    rep = config.read(corpus["four_mistakes"])
    by_key = {p.key: p.message for p in rep.errors}
    assert set(by_key) == {"contrl_hz", "bus_baud", "joint_limit_deg", "link_key"}
    assert "did you mean control_hz" in by_key["contrl_hz"]
    assert "100000" in by_key["bus_baud"] and "95" in by_key["joint_limit_deg"]


def test_a_weak_key_is_a_warning_the_device_takes():
    rep = config.parse("link_key = " + "ab" * 32 + "\n")
    assert not rep.errors
    assert [p.key for p in rep.warnings] == ["link_key"]
    assert not config.parse("link_key = %s\n" % GOOD_KEY).warnings


def test_check_with_a_bad_config_is_not_safe(tmp_path, run_gen):
    cfg = tmp_path / "bad.cfg"
    cfg.write_text(CORPUS["four_mistakes"])
    traj = tmp_path / "push.ptj"
    rc, _, _ = run_gen("--preset", "push", "-o", traj)
    assert rc == 0
    rc, out, err = run_gen("check", traj, "--config", cfg)
    assert rc != 0 and "SAFE" not in out.split("\n")[0], out
    for key in ("contrl_hz", "bus_baud", "joint_limit_deg", "link_key"):
        assert key in err + out


def test_config_new_writes_a_file_the_device_takes_and_its_key(tmp_path, capsys):
    from perseus.cli import main
    cfg = tmp_path / "PERSEUS.CFG"
    assert main(["config", "new", "-o", str(cfg)]) == 0
    key = (tmp_path / "PERSEUS.key").read_text().strip()
    assert len(key) == 64 and ("link_key = %s" % key) in cfg.read_text()
    assert os.stat(tmp_path / "PERSEUS.key").st_mode & 0o777 == 0o600
    assert main(["config", "check", str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "device's verdict" in out and ": ok" in out
    assert main(["config", "new", "-o", str(cfg)]) == 2        # never over an existing file
    assert (tmp_path / "PERSEUS.key").read_text().strip() == key


def test_config_check_gives_the_devices_refusals(tmp_path, capsys):
    from perseus.cli import main
    cfg = tmp_path / "bad.cfg"
    cfg.write_text(CORPUS["four_mistakes"])
    assert main(["config", "check", str(cfg)]) == 1
    out = capsys.readouterr().out
    assert "REFUSED: 4 entries" in out and "contrl_hz" in out
