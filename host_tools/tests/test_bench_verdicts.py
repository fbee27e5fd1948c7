"""bench.py's judging: a measurement that did not run or read zero is a
FAIL, never `ok`; correctness rows fail instead of missing (issue 14)."""
import pytest

import bench  # tools/bench.py (pytest.ini: pythonpath)


def test_zero_or_missing_measurements_fail():
    # 0 instructions at 0.0 % of the loop once read "ok"
    assert bench.Row("control_cycle: share", 0.0, "%", 10.0, "max").verdict == "FAIL"
    assert bench.Row("stop -> hold", 0.0, "cycles", 2.0, "max").verdict == "FAIL"
    assert bench.Row("rate", None, "Hz", 100.0, "min").verdict == "FAIL"
    assert "ZERO" in bench.Row("x", 0, "", 1.0, "max").cells()[5]
    assert bench.Row("control_cycle: share", 4.2, "%", 10.0, "max").verdict == "ok"
    assert bench.Row("control_cycle: share", 14.2, "%", 10.0, "max").verdict == "MISS"
    # counts whose honest value is 0 say so
    assert bench.Row("stops", 0, "", 0, "max", positive=False).verdict == "ok"


def test_correctness_rows_fail_and_near_rows_use_their_tolerance():
    assert bench.Row("campaign: faults not detected", 0, "", 0, "must", positive=False).verdict == "ok"
    assert bench.Row("campaign: faults not detected", 2, "", 0, "must", positive=False).verdict == "FAIL"
    assert bench.Row("soak: runs that did not finish", 18, "", 0, "must", positive=False).verdict == "FAIL"
    assert bench.Row("duration", 2090, "ms", 2000, "near", tol=0.05).verdict == "ok"
    assert bench.Row("duration", 2110, "ms", 2000, "near", tol=0.05).verdict == "MISS"


def test_table_names_the_commit_and_goes_between_the_markers(tmp_path):
    rows = [bench.Row("flash", 70.0, "KB", 512.0, "max")]
    table = bench.markdown_table(rows, [("soak", "RuntimeError: x")], ["--only", "m3"])
    assert bench.commit().split("+")[0] in table and "load average" in table
    assert "| soak | - | | | FAIL |" in table
    doc = tmp_path / "perf.md"
    doc.write_text("head\n%s\nold table\n%s\ntail\n" % (bench.TABLE_BEGIN, bench.TABLE_END))
    bench.write_doc(str(doc), table)
    text = doc.read_text()
    assert "old table" not in text and "| flash |" in text and text.startswith("head") and text.endswith("tail\n")
    with pytest.raises(bench.BenchError):
        bench.write_doc(str(tmp_path / "none.md") if (tmp_path / "none.md").write_text("x") else "", table)


def test_json_rows_keep_the_three_valued_verdict_and_flag_failures():
    import json
    rows = [bench.Row("share", 4.2, "%", 10.0, "max"), bench.Row("share", 14.2, "%", 10.0, "max"),
            bench.Row("bytes", 52, "B"), bench.Row("rate", None, "Hz", 900.0, "min"),
            bench.Row("faults not detected", 2, "", 0, "must", positive=False)]
    data = json.loads(json.dumps(bench.json_rows(rows, [("soak", "RuntimeError: x")])))
    got = [(r["figure"], r["measured"], r["target"], r["verdict"], r["failed"]) for r in data["rows"]]
    assert got == [("share", 4.2, 10.0, "ok", False), ("share", 14.2, 10.0, "MISS", False),
                   ("bytes", 52, None, None, False), ("rate", None, 900.0, "MISS", True),
                   ("faults not detected", 2, 0, "MISS", True), ("soak", None, None, None, True)]
    assert abs(data["rows"][0]["ratio"] - 0.42) < 1e-9 and data["rows"][2]["ratio"] is None
    assert all(r["verdict"] in ("ok", "MISS", None) for r in data["rows"])


def test_json_option_writes_the_rows_of_the_run(tmp_path):
    import json
    out = tmp_path / "rows.json"
    rc = bench.main(["--only", "busread", "--no-fuzz", "--campaign-runs", "0", "--out", str(tmp_path),
                     "--json", str(out)])
    data = json.loads(out.read_text())
    figures = [r["figure"] for r in data["rows"]]
    assert any("fast sync read" in f for f in figures), figures
    assert all(set(r) >= {"figure", "measured", "target", "ratio", "verdict"} for r in data["rows"])
    assert rc == 0  # busread's rows are figures without a target: nothing to fail or miss


def run_busread(tmp_path, monkeypatch, capsys, fn, *flags):
    """bench.main on --only busread with the part replaced by fn: (exit status, closing line)."""
    monkeypatch.setattr(bench, "bench_bus_read", fn)
    rc = bench.main(["--only", "busread", "--no-fuzz", "--campaign-runs", "0", "--out", str(tmp_path)] + list(flags))
    lines = [l for l in capsys.readouterr().out.splitlines() if l.startswith("bench: ")]
    return rc, lines[-1]


def test_a_part_that_raises_fails_the_run(tmp_path, monkeypatch, capsys):
    def broken():
        raise RuntimeError("no bus")
    rc, closing = run_busread(tmp_path, monkeypatch, capsys, broken)
    assert rc == 1
    assert closing.startswith("bench: 0 ok, 0 MISS, 1 FAIL") and closing.endswith("exit 1"), closing


def test_a_fail_row_fails_the_run_and_a_miss_only_with_strict(tmp_path, monkeypatch, capsys):
    fail = lambda: [bench.Row("faults not detected", 1, "", 0, "must", positive=False),
                    bench.Row("share", 4.2, "%", 10.0, "max")]
    rc, closing = run_busread(tmp_path, monkeypatch, capsys, fail)
    assert (rc, closing) == (1, "bench: 1 ok, 0 MISS, 1 FAIL; exit 1")
    miss = lambda: [bench.Row("share", 14.2, "%", 10.0, "max"), bench.Row("share", 4.2, "%", 10.0, "max")]
    rc, closing = run_busread(tmp_path, monkeypatch, capsys, miss)
    assert rc == 0 and closing.startswith("bench: 1 ok, 1 MISS, 0 FAIL") and closing.endswith("exit 0"), closing
    rc, closing = run_busread(tmp_path, monkeypatch, capsys, miss, "--strict")
    assert (rc, closing) == (1, "bench: 1 ok, 1 MISS, 0 FAIL; exit 1")
    ok = lambda: [bench.Row("share", 4.2, "%", 10.0, "max")]
    assert run_busread(tmp_path, monkeypatch, capsys, ok, "--strict") == (0, "bench: 1 ok, 0 MISS, 0 FAIL; exit 0")


def test_bus_read_counts_the_ten_byte_feedback_block():
    # the chain reads current, velocity and position (126..135) of four servos:
    # Sync Write 10+4+4*5 = 34 and request 10+4+4 = 18 out; in 4 status packets
    # of 11+10, or one Fast Sync Read packet of 8 + 4*(10+4). The table once
    # counted the 4-byte position alone (112/92 B, 893/1087 Hz at 1 Mbps).
    rows = {r.figure: r.value for r in bench.bench_bus_read(bauds=(1000000,))}
    assert rows["exchange bytes/cycle, sync read"] == 52 + 84
    assert rows["exchange bytes/cycle, fast sync read"] == 52 + 64
    assert round(rows["bus limit @ 1 M baud, sync read"]) == round(1e6 / (136 * 10))
    assert round(rows["bus limit @ 1 M baud, fast sync read"]) == round(1e6 / (116 * 10))


def test_bus_limit_comes_from_the_packet_layouts_and_the_servo_count():
    # the spec's own example (dynamixel-xh430.md, "Bus budget"): a Sync Write of
    # four 4-byte goals (34 B), the Sync Read request (18 B) and four 15-byte
    # status packets of the 4-byte position: 112 bytes, about 890 Hz at 1 Mbps
    assert bench.exchange_bytes("sync", servos=4, goal=4, feedback=4) == (34 + 18, 4 * 15)
    assert 890 <= bench.bus_limit_hz(1000000, "sync", feedback=4) < 895
    # the chain's 10-byte block; Fast Sync Read: 8-byte header + 4 sections of ERR ID data CRC
    assert bench.exchange_bytes("sync") == (52, 84) and bench.exchange_bytes("fast") == (52, 64)
    # one servo fewer: 5 + 1 bytes less out, one status packet (21 B) or section (14 B) less in
    assert bench.exchange_bytes("sync", servos=3) == (46, 63) and bench.exchange_bytes("fast", servos=3) == (46, 50)
    # Return Delay Time: each reply waits it (2 us x 250 = 500 us, the factory value)
    assert abs(1.0 / bench.bus_limit_hz(57600, "fast", rdt_us=500) - (116 * 10 / 57600.0 + 4 * 500e-6)) < 1e-12
    with pytest.raises(ValueError):
        bench.exchange_bytes("bulk")


def test_fuzz_seconds_zero_is_refused_not_run_forever(tmp_path, capsys):
    # libFuzzer's -max_total_time=0 has no limit: `--fuzz-seconds 0` once hung make bench
    with pytest.raises(SystemExit) as e:
        bench.main(["--only", "busread", "--fuzz-seconds", "0", "--campaign-runs", "0", "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "--fuzz-seconds must be 1 or more" in capsys.readouterr().err


def test_fuzz_sh_refuses_zero_seconds():
    import os
    import subprocess
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p = subprocess.run(["bash", os.path.join(root, "scripts", "fuzz.sh"), "0"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and "1 or more" in p.stderr, (p.returncode, p.stderr)


def test_assumed_figures_are_read_whole_from_the_config_header():
    # the first-start-bit rows judge against perseus_config.h's own numbers, by full name:
    # a prefix of two defines (PERSEUS_CYCLE_PRE_US, _PRE_SYNC_US) names neither
    assert bench.config_define("PERSEUS_CYCLE_PRE_US") > 0
    assert bench.config_define("PERSEUS_MAX_WAYPOINTS") == 1024
    for name in ("PERSEUS_CYCLE_PRE", "PERSEUS_NO_SUCH_FIGURE"):
        with pytest.raises(ValueError, match=name):
            bench.config_define(name)
