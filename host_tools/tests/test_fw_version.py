"""scripts/fw_version.py and the PlatformIO hook: the firmware's version string."""
import os
import runpy
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import fw_version  # noqa: E402


def git_describe():
    p = subprocess.run(["git", "-C", ROOT, "describe", "--tags", "--always", "--dirty"],
                       capture_output=True, text=True)
    return p.stdout.strip() if p.returncode == 0 else None


def test_in_a_git_tree_it_is_git_describe():
    want = git_describe()
    if want is None:
        pytest.skip("not a git checkout")
    assert fw_version.describe(env={}) == want


def test_without_git_the_version_file_then_unknown(tmp_path):
    assert fw_version.describe(str(tmp_path), env={}) == "unknown"
    (tmp_path / "VERSION").write_text("v2.0-3-gabcdef0\nsecond line ignored\n")
    assert fw_version.describe(str(tmp_path), env={}) == "v2.0-3-gabcdef0"


def test_the_environment_overrides_and_the_string_is_made_safe(tmp_path):
    assert fw_version.describe(str(tmp_path), env={"PERSEUS_FW_VERSION": "ci-42"}) == "ci-42"
    v = fw_version.describe(str(tmp_path), env={"PERSEUS_FW_VERSION": 'a "b"\\c d\x01' + "x" * 80})
    assert v == "abcd" + "x" * 36 and len(v) == fw_version.VERSION_MAX


def test_header_is_rewritten_only_when_the_version_changes(tmp_path):
    h = str(tmp_path / "gen" / "perseus_build_version.h")
    assert fw_version.write_header(h, "v1")
    assert '#define PERSEUS_FW_VERSION "v1"\n' in open(h).read()
    assert not fw_version.write_header(h, "v1")
    assert fw_version.write_header(h, "v2")


def test_the_native_build_carries_a_git_describe_of_this_repository():
    h = os.path.join(os.environ.get("PERSEUS_BUILD", os.path.join(ROOT, "build", "native")),
                     "generated", "perseus_build_version.h")
    if not os.path.exists(h) or git_describe() is None:
        pytest.skip("no native build or not a git checkout")
    text = open(h).read()
    version = text.split('PERSEUS_FW_VERSION "', 1)[1].split('"', 1)[0]
    assert fw_version.header_text(version) == text
    # tag-N-gHASH, or HASH, optionally -dirty: the commit it names is one of this repository's
    core = version[:-len("-dirty")] if version.endswith("-dirty") else version
    commit = core.rsplit("-g", 1)[-1]
    p = subprocess.run(["git", "-C", ROOT, "cat-file", "-e", commit + "^{commit}"], capture_output=True)
    assert p.returncode == 0, "the build's version %r names no commit of this repository" % version


def test_platformio_hook_defines_the_version(monkeypatch):
    class FakeEnv:
        def __init__(self):
            self.defines = []

        def subst(self, s):
            assert s == "$PROJECT_DIR"
            return ROOT

        def StringifyMacro(self, v):  # PlatformIO's: a C string literal
            return '\\"%s\\"' % v

        def Append(self, CPPDEFINES):
            self.defines += CPPDEFINES
    env = FakeEnv()
    runpy.run_path(os.path.join(ROOT, "scripts", "pio_fw_version.py"),
                   init_globals={"Import": lambda name: None, "env": env})
    assert env.defines == [("PERSEUS_FW_VERSION", '\\"%s\\"' % fw_version.describe())]
    # an older PlatformIO without StringifyMacro gets the same literal
    del FakeEnv.StringifyMacro
    env = FakeEnv()
    runpy.run_path(os.path.join(ROOT, "scripts", "pio_fw_version.py"),
                   init_globals={"Import": lambda name: None, "env": env})
    assert env.defines == [("PERSEUS_FW_VERSION", '\\"%s\\"' % fw_version.describe())]
