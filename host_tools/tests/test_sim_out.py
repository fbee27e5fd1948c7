"""`perseus sim` / sim_run.py deletes nothing it did not make (issue 24 §1):
`--out results --build missing` deleted an unrelated notes.txt and ended in a
traceback."""
import os

import sim_run


def test_a_missing_build_is_a_clear_error_and_touches_nothing(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    rc = sim_run.main(["--out", str(out), "--build", str(tmp_path / "missing")])
    assert rc == 2
    assert "is not built" in capsys.readouterr().out
    assert (out / "notes.txt").read_text() == "mine\n"


def test_a_folder_it_did_not_make_is_refused(tmp_path, capsys):
    build = tmp_path / "build"
    build.mkdir()
    (build / "perseus-native").write_text("")
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    rc = sim_run.main(["--out", str(out), "--build", str(build)])
    assert rc == 2
    assert "did not make" in capsys.readouterr().out
    assert os.listdir(out) == ["notes.txt"]


def test_its_own_folder_keeps_other_files(tmp_path):
    out = tmp_path / "sim_out"
    sim_run.claim_out(str(out))
    (out / "rig").mkdir()
    (out / "rig" / "old.csv").write_text("x")
    (out / "mine.txt").write_text("x")
    sim_run.claim_out(str(out))      # a second run in its own folder
    assert sorted(os.listdir(out)) == [".perseus-sim", "mine.txt"]
