"""Shared fixtures of the host-tool tests: an in-process runner for
gen_traj.py (the package is installed into .venv by make: pip install -e .)."""
import pytest

import gen_traj


@pytest.fixture
def run_gen(capsys):
    """Run gen_traj.main(args) in-process; returns (exit code, stdout, stderr)."""
    def run(*args):
        rc = gen_traj.main([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err
    return run


@pytest.fixture
def ptrj_text():
    """Build PTRJ text from rows (t, c0, c1, c2, c3) with a valid header."""
    def make(rows, ids="1 2 3 4", extra_header=""):
        lines = ["PTRJ 1", f"actuators {ids}", "units ms count", f"waypoints {len(rows)}"]
        if extra_header:
            lines.append(extra_header)
        lines += [" ".join(str(v) for v in r) for r in rows]
        lines.append("end")
        return "\n".join(lines) + "\n"
    return make
