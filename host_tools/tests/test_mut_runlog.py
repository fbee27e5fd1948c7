"""Run logs (perseus.runlog) on an edge `make mutants` found untested
(docs/testing.md): what the log itself says of the run's end."""
from perseus import runlog

HEAD = "# PERSEUS run log R00012: trajectory PUSH, mode smooth\n" + ",".join(runlog.BASE_COLUMNS) + "\n"


def _log(phases, end=True):
    rows = "".join(f"{10 * c},{c},{p},2048,2048,2048,1,2048,2048,2048,1,15\n" for c, p in enumerate(phases))
    tail = f"# end: {len(phases)} samples, 0 dropped, 0 write errors\n" if end else ""
    return runlog.parse(HEAD + rows + tail)


def test_a_log_with_a_fault_phase_row_says_the_run_failed():
    """Phase 5 (fault), the highest phase number, makes the run failed, end line or not."""
    assert _log([1, 2, 2, 5]).result() == "failed"
    assert _log([1, 2, 5, 5], end=False).result() == "failed"
    assert _log([1, 2, 3, 4]).result() == "unknown"
    assert _log([1, 2, 3, 4], end=False).result() == "cut"
