"""Generated files get the user's umask, not mkstemp's private 0600 (issue 24 §1)."""
import os
import stat

from perseus import files


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


def test_a_generated_trajectory_follows_the_umask(tmp_path, run_gen):
    old = os.umask(0o022)
    try:
        out = tmp_path / "push.ptj"
        rc, _, err = run_gen("--preset", "push", "-o", out)
        assert rc == 0, err
        assert _mode(out) == 0o644
        os.umask(0o002)
        files.write_atomic(str(tmp_path / "x.txt"), "x\n")
        assert _mode(tmp_path / "x.txt") == 0o664
    finally:
        os.umask(old)


def test_an_explicit_mode_wins(tmp_path):
    files.write_atomic(str(tmp_path / "k.key"), "00\n", mode=0o600)
    assert _mode(tmp_path / "k.key") == 0o600
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]
