"""`perseus get-log` (issue 24 §1): a log fetched by hand (`printf 'log R00012\\n' |
nc ...`: a banner, `| ` prefixes, the `ok` line) becomes the file export,
predict and analyse read; a cut or refused reply is an error, never a file."""
import pytest

from perseus import runlog
from perseus.cli import main
from perseus.cli.arm import transcript_to_log
from perseus.errors import PerseusError

LOG = ["# PERSEUS run log R00012: trajectory PUSH, mode smooth",
       "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health,sent",
       "0,0,2,2048,2048,2048,1,2048,2048,2048,1,15,1",
       "10,1,2,2050,2048,2048,1,2049,2048,2048,1,15,1",
       "# end: 2 samples, 0 dropped, 0 write errors"]
TRANSCRIPT = ("* perseus link 1: tcp1 (auth to change anything; stop always works)\n"
              + "".join("| %s\n" % l for l in LOG) + "ok log R00012: 5 lines\n")


def test_a_transcript_becomes_the_run_log(tmp_path, capsys):
    src = tmp_path / "R00012.txt"
    src.write_text(TRANSCRIPT)
    out = tmp_path / "R00012.csv"
    assert main(["get-log", "--from-transcript", str(src), "-o", str(out)]) == 0
    assert out.read_text() == "\n".join(LOG) + "\n"
    log = runlog.read(str(out))
    assert log.log_name == "R00012" and len(log.rows) == 2
    assert main(["export", str(out), "-o", str(tmp_path / "r.mcap")]) == 0


@pytest.mark.parametrize("text, why", [
    (TRANSCRIPT.replace("ok log R00012: 5 lines\n", ""), "cut"),
    ("error name: no log named 'R00099'\n", "answered"),
    ("* perseus link 1: tcp1\nok\n", "no `| ` log lines"),
])
def test_a_bad_transcript_is_refused(text, why):
    with pytest.raises(PerseusError) as e:
        transcript_to_log(text)
    assert why in str(e.value)


def test_a_transcript_that_is_no_log_writes_nothing(tmp_path, capsys):
    src = tmp_path / "x.txt"
    src.write_text("| hello\nok\n")
    out = tmp_path / "x.csv"
    assert main(["get-log", "--from-transcript", str(src), "-o", str(out)]) == 1
    assert not out.exists()
    assert "x.txt" in capsys.readouterr().err
