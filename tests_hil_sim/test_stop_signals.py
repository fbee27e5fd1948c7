"""Host tools that start the firmware and the servo emulator stop them when they are stopped:
Ctrl-C, `kill` and a closed terminal alike, also when a background shell started the tool with
SIGINT ignored (perseus.stopsignals): make bench, make sim, the fault campaign and the simulated-clock rig.
Before, a killed `make bench` left perseus-native and the emulator running, eating the CPU of
every test after it. `perseus sim --serve` has its own test
(test_workbench_live.py)."""
import os
import signal
import subprocess
import sys
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BUILD = os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native"))
DEVPATH = os.pathsep.join(os.path.join(ROOT, d) for d in ("host_tools", "tools", "tests_hil_sim", "scripts"))


def _stat(pid):
    """(state, parent pid, command line) of a live process, None if gone."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/%d/cmdline" % pid, "rb") as f:
            cmd = f.read().replace(b"\0", b" ").decode("latin-1")
    except OSError:
        return None
    return fields[0], int(fields[1]), cmd


def _descendants(pid):
    """{pid: command line} of every live process below pid."""
    parents = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            st = _stat(int(d))
            if st and st[0] != "Z":
                parents[int(d)] = st
    out, todo = {}, [pid]
    while todo:
        p = todo.pop()
        for k, (state, ppid, cmd) in parents.items():
            if ppid == p and k not in out:
                out[k] = cmd
                todo.append(k)
    return out


def _tool(name, tmp_path):
    """The command line, and the processes it starts that must not outlive it."""
    both = ("perseus-native", "xh430emu")
    if name == "bench":
        return [sys.executable, os.path.join(ROOT, "tools", "bench.py"), "--build", BUILD, "--only", "rate",
                "--bauds", "57600", "--repeat", "1", "--no-fuzz", "--campaign-runs", "0",
                "--out", str(tmp_path / "bench")], both
    if name == "campaign":
        return [sys.executable, os.path.join(HERE, "campaign.py"), "--runs", "3", "--seed", "1",
                "--build", BUILD], both
    if name == "simclock":   # its servo chain runs inside it, on the simulated clock
        return [sys.executable, os.path.join(HERE, "simclock_rig.py"), "--baud", "57600", "--window", "120"], \
            ("perseus-native",)
    return [sys.executable, os.path.join(ROOT, "host_tools", "sim_run.py"), "--build", BUILD,
            "--out", str(tmp_path / "sim")], both


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("name", ["bench", "sim", "campaign", "simclock"])
def test_a_stopped_tool_leaves_no_firmware_or_emulator_running(tmp_path, name, signame):
    if not os.path.exists(os.path.join(BUILD, "perseus-native")):
        pytest.fail("%s/perseus-native is not built: run `make native`" % BUILD)
    env = dict(os.environ, PYTHONPATH=DEVPATH + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd, started = _tool(name, tmp_path)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env, cwd=ROOT, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    kids = {}
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _descendants(proc.pid)
            if all(any(w in c for c in kids.values()) for w in started):
                break
            time.sleep(0.2)
        assert all(any(w in c for c in kids.values()) for w in started), "not all of %s started: %s" % (started, kids)
        time.sleep(1.0)   # well into its run
        kids = _descendants(proc.pid)
        proc.send_signal(getattr(signal, signame))
        rc = proc.wait(60)
        assert rc != 0, "a stopped %s said it succeeded" % name
        left = {k: c for k, c in kids.items() if _stat(k) and _stat(k)[0] != "Z"}
        assert not left, "left running after %s: %s" % (signame, left)
    finally:
        for k in [proc.pid] + list(kids):
            try:
                os.kill(k, signal.SIGKILL)
            except OSError:
                pass
        proc.wait()
