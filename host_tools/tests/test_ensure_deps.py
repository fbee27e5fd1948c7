"""scripts/ensure_deps.sh: one list for make test, make sim and make bench;
what dpkg does not report installed is named with the command to install it."""
import os
import shutil
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "ensure_deps.sh")


def listed():
    p = subprocess.run(["bash", SCRIPT, "--list"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return p.stdout.split()


def shadow_path(tmp_path, missing, python=None):
    """A PATH with every command of the real one but `missing` (package names, hidden as
    commands too), an `id` that is not root (so the script names what is missing instead
    of installing it) and a dpkg-query that reports every package but `missing` installed;
    python: a python3 that can (True) or cannot (False) make a venv, None: the real one."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(parents=True)
    for d in os.environ.get("PATH", "").split(os.pathsep):
        if not os.path.isdir(d):
            continue
        for name in os.listdir(d):
            src = os.path.join(d, name)
            dst = bin_dir / name
            if name in missing or dst.exists() or not os.access(src, os.X_OK) or os.path.isdir(src):
                continue
            dst.symlink_to(src)
    fakes = [("id", "#!/bin/sh\necho 1000\n"),
             ("dpkg-query", "#!/bin/sh\nfor a; do last=$a; done\n"
                            "case \" %s \" in *\" $last \"*) exit 1 ;; esac\n"
                            "printf 'install ok installed'\n" % " ".join(missing))]
    if python is not None:
        fakes.append(("python3", "#!/bin/sh\nexit %d\n" % (0 if python else 1)))
    for name, text in fakes:
        f = bin_dir / name
        if f.exists() or f.is_symlink():
            f.unlink()
        f.write_text(text)
        f.chmod(0o755)
    return str(bin_dir)


def run(tmp_path, missing, *args, python=None):
    bash = shutil.which("bash")
    env = dict(os.environ, PATH=shadow_path(tmp_path, missing, python))
    return subprocess.run([bash, SCRIPT] + list(args), capture_output=True, text=True, env=env, timeout=120)


def named(stderr):
    line = next(l for l in stderr.splitlines() if l.startswith("ensure_deps: missing system packages:"))
    return set(line.split(":", 2)[2].split())


def test_a_missing_package_is_named_with_the_install_command(tmp_path):
    p = run(tmp_path, ("libgtest-dev", "clang"))
    assert p.returncode == 1, p.stdout + p.stderr
    assert named(p.stderr) == {"libgtest-dev", "clang"}, p.stderr
    assert "apt-get install -y libgtest-dev clang" in p.stderr, p.stderr


def test_nothing_missing_says_nothing(tmp_path):
    p = run(tmp_path, ())
    assert p.returncode == 0 and p.stdout == "" and p.stderr == "", p.stdout + p.stderr


def test_every_listed_package_is_checked(tmp_path):
    pkgs = listed()
    p = run(tmp_path, pkgs, python=False)
    assert p.returncode == 1, p.stdout + p.stderr
    assert named(p.stderr) == set(pkgs), p.stderr


def test_a_python3_that_can_make_a_venv_lets_off_its_packages(tmp_path):
    # one of another origin (pyenv, a venv); the rest is still asked for
    p = run(tmp_path, ("python3", "python3-venv", "cmake"), python=True)
    assert p.returncode == 1, p.stdout + p.stderr
    assert named(p.stderr) == {"cmake"}, p.stderr
    p = run(tmp_path / "no", ("python3", "python3-venv"), python=False)
    assert named(p.stderr) == {"python3", "python3-venv"}, p.stderr


def test_make_bench_checks_the_system_packages_first():
    if not shutil.which("make"):
        pytest.skip("no make")
    p = subprocess.run(["make", "-n", "-C", ROOT, "bench"], capture_output=True, text=True, timeout=60)
    lines = p.stdout.splitlines()
    step = [i for i, l in enumerate(lines) if "ensure_deps.sh" in l]
    run_bench = [i for i, l in enumerate(lines) if "bench.py" in l]
    assert step and run_bench and step[0] < run_bench[0], p.stdout


def test_make_mutants_builds_the_native_tools_first():
    # the Python mutants' tests run build/native's tools (traj_check, the firmware): a fresh
    # clone's `make mutants` stopped at "fail before any mutant" when only the venv was made
    if not shutil.which("make"):
        pytest.skip("no make")
    p = subprocess.run(["make", "-n", "-C", ROOT, "mutants"], capture_output=True, text=True, timeout=60)
    lines = p.stdout.splitlines()
    build = [i for i, l in enumerate(lines) if "cmake --build" in l]
    run = [i for i, l in enumerate(lines) if "mutants.py" in l]
    assert build and run and build[0] < run[0], p.stdout


def test_list_names_the_arm_tools_the_builds_and_the_bench_run():
    pkgs = listed()
    # the Due image's C++ library; arm-none-eabi-objdump for the bench's ARM emulator count
    assert "libstdc++-arm-none-eabi-newlib" in pkgs and "binutils-arm-none-eabi" in pkgs, pkgs
    assert len(pkgs) == len(set(pkgs)), pkgs


def test_a_wrong_argument_is_named():
    for args in (["benhc"], ["--list", "benhc"]):
        p = subprocess.run(["bash", SCRIPT] + args, capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and "'benhc'" in p.stderr, p.stderr
