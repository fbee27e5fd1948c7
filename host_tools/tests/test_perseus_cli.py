"""The one `perseus` command (issue 24 §2): every sub-command listed with a
purpose, each --help with examples and exit codes, a typo answered with the
nearest command, a bare command that needs arguments printing its usage; the
console script installed; no tool, test or developer tool patching sys.path;
`perseus sim` using nothing of the tests."""
import os
import re
import subprocess
import sys

import pytest

from perseus.cli import COMMANDS, main

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WANTED = ("gen check plot push run stop status logs get-log watch export predict analyse sim flash "
          "config").split()


def test_help_lists_every_subcommand_with_its_purpose(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in WANTED:
        assert re.search(r"^  %s\s+\S.*$" % re.escape(name), out, re.M), name
    assert set(COMMANDS) == set(WANTED)


@pytest.mark.parametrize("name", WANTED)
def test_each_help_has_examples_and_exit_codes(name, capsys):
    assert main([name, "--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "perseus %s" % name in out.split("examples:")[1]
    assert "exit codes" in out
    assert "usage:" in out


def test_a_typo_suggests_the_nearest_command(capsys):
    assert main(["chek"]) == 2
    assert "did you mean `check`?" in capsys.readouterr().err
    assert main(["get-lgo"]) == 2
    assert "get-log" in capsys.readouterr().err


def test_a_bare_command_prints_its_usage(capsys):
    assert main(["gen"]) == 2
    out = capsys.readouterr().out
    assert out.count("\n") > 10 and "--preset" in out and "examples:" in out


def test_the_console_script_is_installed():
    exe = os.path.join(os.path.dirname(sys.executable), "perseus")
    assert os.path.exists(exe), "make installs the package: pip install -e ."
    p = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "get-log" in p.stdout


# run by PlatformIO's SCons, which gives an extra script no import path of its own
SYS_PATH_KEPT = {"scripts/pio_fw_version.py"}


def test_no_tool_patches_sys_path():
    """Neither the host tools nor the tests, the developer tools and scripts change
    sys.path: the installed package, pytest.ini's pythonpath and the Makefile's DEVPATH do."""
    tracked = subprocess.run(["git", "-C", ROOT, "ls-files", "host_tools", "tests_hil_sim", "tools", "scripts"],
                             capture_output=True, text=True).stdout.split()
    assert any(f.startswith("tests_hil_sim/") for f in tracked) and any(f.startswith("tools/") for f in tracked)
    patch = re.compile(r"sys\.path\.(insert|append|extend)\b|sys\.path\s*(\+=|=[^=])")
    offenders = [f for f in tracked if f.endswith(".py") and f not in SYS_PATH_KEPT and
                 os.path.exists(os.path.join(ROOT, f)) and patch.search(open(os.path.join(ROOT, f)).read())]
    assert not offenders, offenders


def test_sim_does_not_import_from_the_tests(tmp_path, monkeypatch):
    """`perseus sim` loads no module of tests_hil_sim/ and starts the emulator from the
    installed xh430emu package, not from a file of the tests."""
    src = open(os.path.join(ROOT, "host_tools", "sim_run.py")).read()
    assert "tests_hil_sim" not in src and "import rig" not in src
    code = ("import sys, sim_run, perseus.cli, perseus.simarm; "
            "print('\\n'.join(m.__file__ for m in list(sys.modules.values()) if getattr(m, '__file__', None)))")
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "host_tools"))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    tests = os.path.join(ROOT, "tests_hil_sim") + os.sep
    assert not [f for f in p.stdout.split() if os.path.abspath(f).startswith(tests)]
    # the command SimArm runs for the chain: the package's module, in this tree
    from perseus import simarm
    started = []

    def popen(cmd, **kw):
        started.append((cmd, kw.get("env") or {}))
        raise OSError("not started (test)")
    monkeypatch.setattr(simarm.subprocess, "Popen", popen)
    with pytest.raises(OSError):
        simarm.SimArm(str(tmp_path), binary=sys.executable).start()
    (cmd, env), = started
    assert cmd[:3] == [sys.executable, "-m", "xh430emu"] and "--link" in cmd
    assert not [a for a in cmd if "tests_hil_sim" in a]
    import xh430emu
    home = os.path.dirname(os.path.dirname(os.path.abspath(xh430emu.__file__)))
    assert home == os.path.join(ROOT, "host_tools")
    assert env["PYTHONPATH"].split(os.pathsep)[0] == home


def test_the_readme_quick_start_uses_perseus_commands():
    readme = open(os.path.join(ROOT, "README.md")).read()
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    used = re.findall(r"(?:^|; )perseus ([a-z-]+)", quick, re.M)
    assert len(used) >= 15
    assert not [c for c in used if c not in COMMANDS]
