"""The emulator's command line (python -m xh430emu) as a subprocess: --link, SDK ping, SIGINT, record files;
the control socket; bad flags."""

import csv
import os
import signal
import subprocess

import pytest
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler, PortHandler

from xh430emu.control import ControlClient
from xh430emu.remote import child_env, command


def _start(args):
    p = subprocess.Popen(command() + args, env=child_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, universal_newlines=True)
    line = p.stdout.readline()
    return p, line


def test_command_line_run_ping_sigint_record(tmp_path):
    link = str(tmp_path / "dxl")
    rec = str(tmp_path / "run.csv")
    p, line = _start(["--link", link, "--ids", "1,2,3,4", "--baud", "1000000", "--record", rec])
    try:
        assert line.startswith("xh430-emulator: serving ids 1,2,3,4 on /dev/pts/"), line
        assert "(link %s)" % link in line
        assert os.path.islink(link) and os.readlink(link) == line.split(" on ")[1].split()[0]
        port = PortHandler(link)
        assert port.openPort() and port.setBaudRate(1000000)
        pk = PacketHandler(2.0)
        for i in (1, 2, 3, 4):
            model, comm, err = pk.ping(port, i)
            assert (model, comm, err) == (1010, COMM_SUCCESS, 0)
        assert pk.write1ByteTxRx(port, 3, 65, 1) == (COMM_SUCCESS, 0)
        port.closePort()
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    assert "Traceback" not in err
    assert not os.path.exists(link)  # link removed on exit
    with open(rec) as f:
        samples = list(csv.DictReader(f))
    assert samples and {r["id"] for r in samples} == {"1", "2", "3", "4"}
    with open(str(tmp_path / "run.instructions.csv")) as f:
        ins = list(csv.DictReader(f))
    assert [r["instruction"] for r in ins[:4]] == ["ping"] * 4
    assert ins[4]["instruction"] == "write" and ins[4]["address"] == "65"
    assert ins[0]["raw"] == "fffffd0001030001194e"
    with open(str(tmp_path / "run.replies.csv")) as f:
        reps = list(csv.DictReader(f))
    assert len(reps) == 5 and all(r["fate"] == "sent" for r in reps)
    assert os.path.exists(str(tmp_path / "run.events.csv"))


def test_control_socket_injects_faults_mid_run(tmp_path):
    link = str(tmp_path / "dxl")
    ctl = str(tmp_path / "ctl")
    p, line = _start(["--link", link, "--ids", "1,2", "--baud", "1000000", "--control", ctl])
    try:
        assert "control" in line
        c = ControlClient(ctl)
        port = PortHandler(link)
        assert port.openPort() and port.setBaudRate(1000000)
        pk = PacketHandler(2.0)
        assert pk.ping(port, 2)[1] == COMM_SUCCESS
        c.call("fault", spec="drop:2:1")
        assert pk.ping(port, 2)[1] == COMM_RX_TIMEOUT
        assert pk.ping(port, 2)[1] == COMM_SUCCESS
        c.call("raise_hardware_error", id=1, kind="overload")
        assert pk.ping(port, 1)[2] & 0x80
        st = c.call("status")
        assert st["ids"] == [1, 2] and st["actuators"][0]["hardware_error_status"] == 0x20
        assert c.call("read", id=2, name="model_number") == 1010
        rec = c.call("record")
        fates = [r["fate"] for r in rec["replies"] if r["id"] == 2]
        assert fates == ["sent", "dropped", "sent"]
        # text form too
        c.sock.sendall(b"read 1 hardware_error_status\n")
        assert c.f.readline().strip().endswith(b'"result": 32}')
        c.sock.sendall(b"bogus\n")
        assert b"unknown command" in c.f.readline()
        port.closePort()
        c.call("stop")
        out, err = p.communicate(timeout=10)
        assert p.returncode == 0, err
    finally:
        if p.poll() is None:
            p.kill()


def test_emulator_process_handle_api(emulator_process, sdk_port):
    chain = emulator_process(ids=(1, 2, 3), baud=1000000)
    port, pk = sdk_port(chain, 1000000)
    assert pk.ping(port, 3)[0] == 1010
    a = chain.actuator(3)
    a.write("led", 1)
    assert a.read("led") == 1 and a["led"] == 1
    chain.remove(3)
    with port.silence():
        assert pk.ping(port, 3)[1] == COMM_RX_TIMEOUT
    chain.restore(3)
    assert pk.ping(port, 3)[1] == COMM_SUCCESS
    with pytest.raises(Exception) as e:
        a.write("model_number", 3)
    assert getattr(e.value, "error", None) == 7
    assert chain.record.instructions_named("ping")
    assert chain.stop() == 0


@pytest.mark.parametrize("args,needle", [
    (["--link", "L", "--baud", "12345"], "not an XH430 rate"),
    (["--link", "L", "--ids", "1,1"], "distinct"),
    (["--link", "L", "--ids", "300"], "outside 0..252"),
    (["--link", "L", "--fault", "zap:1"], "kind must be one of"),
    (["--link", "L", "--fault", "drop:9"], "not in --ids"),
    (["--link", "L", "--rdt", "999"], "outside 0..254"),
    (["--link", "/nonexistent/dir/L"], "does not exist"),
    ([], "--link"),
])
def test_bad_flags_exit_2_with_a_clear_message(tmp_path, args, needle):
    args = [a if a != "L" else str(tmp_path / "L") for a in args]
    p = subprocess.run(command() + args, env=child_env(), capture_output=True, text=True, timeout=10)
    assert p.returncode == 2
    assert needle in p.stderr
    assert "Traceback" not in p.stderr
