"""The workbench against a simulated arm (perseus.simarm: the emulator and the
native firmware): `perseus watch --foxglove` serves a run live over the
Foxglove WebSocket protocol, tested with a real WebSocket client that
subscribes and decodes what comes (JSON and protobuf) while the arm moves;
`perseus push` says what it replaces; `perseus logs` / `get-log` fetch the
run's log into the file every tool reads (issue 24 §1, §4)."""
import base64
import json
import os
import re
import struct
import threading
import time

import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect as ws_connect

import push_traj
from perseus import runlog
from perseus.cli import main as perseus
from perseus.cli import watch
from perseus.link import Link
from perseus.simarm import SimArm


@pytest.fixture
def arm(tmp_path, monkeypatch):
    a = SimArm(str(tmp_path / "arm"))
    a.start()
    monkeypatch.setenv("PERSEUS_HOST", a.address)
    monkeypatch.setenv("PERSEUS_KEY_FILE", a.key_file)
    yield a
    a.stop()


def traj(tmp_path, run_gen, name="swing", **kw):
    out = tmp_path / ("%s.ptj" % name)
    rc, _, err = run_gen("--preset", "swing", "--duration", "1.5", "-o", out, *kw.get("extra", ()))
    assert rc == 0, err
    return str(out)


@pytest.fixture
def run_gen(capsys):
    import gen_traj

    def run(*args):
        rc = gen_traj.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err
    return run


def decoder(channel):
    """A protobuf message class from an advertised channel's FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def test_watch_foxglove_serves_the_run_live(arm, tmp_path, run_gen):
    server, scene = watch.start_foxglove("127.0.0.1", 0)
    state = watch.WatchState()
    link = Link.tcp("127.0.0.1", arm.port)
    link.command("watch on")
    follower = threading.Thread(target=watch.follow, args=(link, state, None, scene, True, 60.0), daemon=True)
    follower.start()
    got = {}
    try:
        with ws_connect("ws://127.0.0.1:%d" % server.port, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                        open_timeout=10) as ws:
            channels = {}
            deadline = time.monotonic() + 10
            while len(channels) < 4 and time.monotonic() < deadline:
                msg = json.loads(ws.recv(timeout=5))
                if msg.get("op") == "advertise":
                    for c in msg["channels"]:
                        channels[c["topic"]] = c
            want = ["/arm/joint_present", "/perseus/live", "/robot_description", "/tf"]
            assert set(want) <= set(channels), sorted(channels)
            subs = [{"id": i, "channelId": channels[t]["id"]} for i, t in enumerate(want)]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            rc = []
            pusher = threading.Thread(target=lambda: rc.append(push_traj.main(
                [traj(tmp_path, run_gen), "--run", "--quiet"])), daemon=True)
            pusher.start()
            joint_cls = decoder(channels["/arm/joint_present"])
            end = time.monotonic() + 40
            while time.monotonic() < end and not (state.ended and len(got.get("/perseus/live", [])) > 20):
                try:
                    frame = ws.recv(timeout=1)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    continue
                assert frame[0] == 0x01          # message data
                sub, _log_time = struct.unpack_from("<IQ", frame, 1)
                topic, payload = want[sub], frame[13:]
                if topic == "/arm/joint_present":
                    m = joint_cls.FromString(payload)
                    got.setdefault(topic, []).append({j.name: j.position for j in m.joints})
                elif topic in ("/perseus/live", "/robot_description"):
                    got.setdefault(topic, []).append(json.loads(payload))
                else:
                    got.setdefault(topic, []).append(payload)
            pusher.join(30)
    finally:
        follower.join(5)
        server.stop()
        link.close()
    assert rc == [0] and state.ended == "finished"
    assert "<robot" in got["/robot_description"][0]["data"]
    live = got["/perseus/live"]
    moving = {s["phase"] for s in live}
    assert "smooth" in moving, moving
    r0 = [s["R0"] for s in got["/arm/joint_present"]]
    assert max(r0) - min(r0) > 0.2, "the joint states did not show the arm moving"
    assert set(got["/arm/joint_present"][0]) == {"R0", "R1", "R2", "GRIP"}
    assert got["/tf"]


def test_push_replace_logs_and_get_log(arm, tmp_path, run_gen, capsys):
    one = traj(tmp_path, run_gen)
    assert perseus(["push", one, "--quiet", "--run", "--log-out", str(tmp_path / "run.csv")]) == 0
    assert perseus(["push", one, "--quiet"]) == 0                       # the same content: fine
    assert "holds this same SWING" in capsys.readouterr().out
    other = tmp_path / "b" / "swing.ptj"
    other.parent.mkdir()
    rc, _, _ = run_gen("--preset", "swing", "--duration", "2", "-o", other)
    assert perseus(["push", str(other), "--quiet"]) == 1               # different: not without --replace
    assert "pass --replace" in capsys.readouterr().err
    assert perseus(["logs"]) == 0
    listing = capsys.readouterr().out
    assert "R00001" in listing
    out = tmp_path / "R00001.csv"
    assert perseus(["get-log", "R00001", "-o", str(out)]) == 0
    log = runlog.read(str(out))
    assert log.log_name == "R00001" and log.trajectory == "SWING" and log.end is not None
    assert perseus(["get-log", "R00001", "-o", str(out)]) == 2         # never over a file
    # make sim's MCAP: the FSS motion predicted from the logged joints, as a time series
    import sim_run
    pose = sim_run.fss_pose_file(str(out), str(tmp_path / "fss_pose.json"), coast_s=2.0)
    assert pose, "the FSS prediction failed"
    assert perseus(["export", str(out), "-o", str(tmp_path / "run.mcap"), "--fss-pose", pose]) == 0
    assert re.search(r"/fss/pose (\d{3,})", capsys.readouterr().out), "no FSS pose time series in the MCAP"
    assert perseus(["status"]) == 0
    assert "deg" in capsys.readouterr().out


def test_sim_serve_keeps_an_arm_to_practise_on(tmp_path):
    """`perseus sim --serve` prints the address and key file of a running simulated
    arm; the other commands work against it; Ctrl-C stops it (issue 24 §4)."""
    import os
    import signal
    import subprocess
    import sys
    exe = os.path.join(os.path.dirname(sys.executable), "perseus")
    proc = subprocess.Popen([exe, "sim", "--serve", "--out", str(tmp_path / "serve")], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        host = key = None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and host is None:
            line = proc.stdout.readline()
            m = re.search(r"--host (\S+) --key-file (\S+)", line)
            if m:
                host, key = m.groups()
        assert host, "no address printed"
        env = dict(os.environ, PERSEUS_HOST=host, PERSEUS_KEY_FILE=key)
        st = subprocess.run([exe, "status"], capture_output=True, text=True, env=env, timeout=30)
        assert st.returncode == 0 and "chain online" in st.stdout, st.stdout + st.stderr
        sp = subprocess.run([exe, "stop"], capture_output=True, text=True, env=env, timeout=30)
        assert sp.returncode == 0 and "stopped" in sp.stdout and "(udp)" in sp.stdout, sp.stdout + sp.stderr
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rc = proc.wait(30)
        except subprocess.TimeoutExpired:
            for k in [proc.pid] + _children(proc.pid):   # no arm left behind to eat the CPU
                os.kill(k, signal.SIGKILL)
            raise
    assert rc == 0


def _children(pid):
    """The pids whose parent is pid (Linux /proc)."""
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open("/proc/%s/stat" % d) as f:
                    stat = f.read()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d))
    return kids


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_sim_serve_stops_its_arm_on_every_stop_signal(tmp_path, signame):
    """Started as a background shell starts it (SIGINT ignored, where Python raises no
    KeyboardInterrupt: Ctrl-C did nothing, and the test above hung), then stopped by Ctrl-C, kill
    or a closed terminal: it exits 0 and leaves neither the firmware nor the emulator running
    (SIGTERM once orphaned both)."""
    import signal
    import subprocess
    import sys
    exe = os.path.join(os.path.dirname(sys.executable), "perseus")
    proc = subprocess.Popen([exe, "sim", "--serve", "--out", str(tmp_path / "serve")], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    kids = []
    try:
        deadline = time.monotonic() + 30
        line = ""
        while time.monotonic() < deadline and "--host" not in line:
            line = proc.stdout.readline()
        assert "--host" in line, "no address printed"
        kids = _children(proc.pid)
        assert len(kids) == 2, kids   # perseus-native and the emulator
        proc.send_signal(getattr(signal, signame))
        rc = proc.wait(30)
        assert rc == 0, rc
        left = [k for k in kids if os.path.exists("/proc/%d" % k) and
                open("/proc/%d/stat" % k).read().rsplit(")", 1)[1].split()[0] != "Z"]
        assert not left, "left running: %s" % left
    finally:
        for p in [proc.pid] + kids:
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
        proc.wait()
