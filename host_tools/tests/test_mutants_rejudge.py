"""scripts/mutants.py --rejudge: the survivors of an earlier report judged
again on today's tree (docs/testing.md): each mutated line found again where
the file moved it, a line no longer there counted as survived, and the earlier
sample's score recomputed from the new verdicts."""
import importlib.util
import json
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_spec = importlib.util.spec_from_file_location("mutants_script", os.path.join(ROOT, "scripts", "mutants.py"))
mutants = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mutants)


def test_a_mutated_line_is_found_at_its_line_or_the_nearest_copy_of_it():
    orig = ["a\n", "x = 1\n", "b\n", "c\n", "x = 1\n", "d\n"]
    assert mutants.relocate(orig, 2, "x = 1\n") == 1           # still at line 2
    assert mutants.relocate(orig, 4, "x = 1\n") == 4           # moved: the nearer copy (line 5)
    assert mutants.relocate(orig, 3, "b\nc\n") == 2           # a two-line original
    assert mutants.relocate(orig, 2, "x = 2\n") is None        # no longer in the file


def _report(tmp_path, rows, counts):
    path = tmp_path / "old" / "report.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"command": "scripts/mutants.py --seed 1", "libraries": {
        "host_tools/perseus": dict(counts, mutants_list=rows)}}))
    return str(path)


def test_only_the_survivors_come_back_as_todays_file_mutated(tmp_path, monkeypatch):
    tree = tmp_path / "tree"
    (tree / "pkg").mkdir(parents=True)
    (tree / "pkg" / "m.py").write_text("import math\n\n\nLIMIT = 10 / 3\nOTHER = 1\n")   # LIMIT moved down two lines
    monkeypatch.setattr(mutants, "TOP", str(tree))
    rows = [{"key": "pkg/m.py#div#0", "path": "pkg/m.py", "line": 2, "status": "survived",
             "before": "LIMIT = 10 / 3\n", "after": "LIMIT = 10 // 3\n"},
            {"key": "pkg/m.py#num#1", "path": "pkg/m.py", "line": 3, "status": "survived",
             "before": "GONE = 2\n", "after": "GONE = 3\n"},
            {"key": "pkg/m.py#num#2", "path": "pkg/m.py", "line": 5, "status": "killed",
             "before": "OTHER = 1\n", "after": "OTHER = 2\n"}]
    old, by_lib = mutants.rejudge_mutants(_report(tmp_path, rows, {"killed": 1, "timeout": 0, "survived": 2}))
    before, ms = by_lib["host_tools/perseus"]
    assert old["command"] == "scripts/mutants.py --seed 1" and before["survived"] == 2
    assert [m.key for m in ms] == ["pkg/m.py#div#0", "pkg/m.py#num#1"]
    assert ms[0].line == 4 and ms[0].text == "import math\n\n\nLIMIT = 10 // 3\nOTHER = 1\n"
    assert ms[1].text is None                                   # gone: judged as survived


def test_an_inserted_line_comes_back_inserted_at_its_line(tmp_path, monkeypatch):
    # universalmutator inserts a statement (difflib: nothing before it, recorded as "\n"); putting
    # it where a blank line was behaves the same
    tree = tmp_path / "tree"
    (tree / "pkg").mkdir(parents=True)
    (tree / "pkg" / "m.cpp").write_text("int f() {\n  g();\n\n}\n")
    monkeypatch.setattr(mutants, "TOP", str(tree))
    rows = [{"key": "pkg/m.cpp#u1", "path": "pkg/m.cpp", "line": 4, "status": "survived",
             "before": "\n", "after": "  return 1;\n"},
            {"key": "pkg/m.cpp#u2", "path": "pkg/m.cpp", "line": 9, "status": "survived",
             "before": "\n", "after": "  return 2;\n"}]       # past the end: the file is shorter now
    _, by_lib = mutants.rejudge_mutants(_report(tmp_path, rows, {"killed": 0, "timeout": 0, "survived": 2}))
    _, ms = by_lib["host_tools/perseus"]
    assert ms[0].line == 4 and ms[0].text == "int f() {\n  g();\n\n  return 1;\n}\n"
    assert ms[1].text is None


def test_the_score_is_the_earlier_samples_with_the_new_verdicts():
    ms = []
    for status, n in (("killed", 28), ("timeout", 2), ("equivalent", 8), ("survived", 2)):
        for _ in range(n):
            m = mutants.Mutant("p.py", "k", 1, "a\n", "b\n", text="b\n")
            m.status = status
            ms.append(m)
    sc = mutants.rejudge_score({"killed": 109, "timeout": 1, "survived": 40}, ms)
    assert (sc["detected"], sc["judged"]) == (109 + 1 + 30, 150 - 8)
    assert sc["score"] == pytest.approx(140 / 142.0)
    assert (sc["killed_now"], sc["equivalent_now"], sc["survived_now"]) == (30, 8, 2)


def test_a_file_that_is_not_a_report_is_refused_by_name(tmp_path, capsys):
    bad = tmp_path / "report.json"
    bad.write_text("{\"seed\": 1}")
    with pytest.raises(SystemExit):
        mutants.rejudge_mutants(str(bad))
    assert "--rejudge %s: not a report.json of scripts/mutants.py" % bad in capsys.readouterr().err


def test_a_kept_line_holding_a_bar_is_read_whole(tmp_path, monkeypatch):
    kept = tmp_path / "kept.txt"
    kept.write_text("# comment\n\np.py:3 | x = a | b | why: the or of two bools\np.cpp | y = 1; | one more byte\n")
    monkeypatch.setattr(mutants, "EQUIV_FILE", str(kept))
    assert mutants.read_equivalents() == {("p.py:3", "x = a | b"): "why: the or of two bools",
                                          ("p.cpp", "y = 1;"): "one more byte"}
    kept.write_text("p.py | no reason\n")
    with pytest.raises(SystemExit):
        mutants.read_equivalents()


def test_the_projects_kept_list_reads():
    kept = mutants.read_equivalents()
    assert len(kept) >= 30 and all(reason for reason in kept.values())
    assert ("host_tools/perseus/m3emu.py:680", "self.mu.emu_start(self.pc0 | 0, 0xFFFFFFFF)") in kept


def test_a_copy_made_before_the_native_build_reaches_it_once_built(tmp_path, monkeypatch):
    # a first run in a fresh clone (no build/native yet) left OUT/build-link empty, and every
    # later run's Python mutants failed before any mutant: "traj_check is not built"
    tree = tmp_path / "tree"
    for name in ("firmware", "host_tools", "tests_native"):
        (tree / name).mkdir(parents=True)
    monkeypatch.setattr(mutants, "TOP", str(tree))
    out = tmp_path / "out"
    src = mutants.prepare_copy(str(out))
    assert not os.path.exists(os.path.join(src, "build", "native"))
    (tree / "build" / "native" / "tools").mkdir(parents=True)
    (tree / "build" / "native" / "tools" / "traj_check").write_text("")
    src = mutants.prepare_copy(str(out))
    assert os.path.exists(os.path.join(src, "build", "native", "tools", "traj_check"))
