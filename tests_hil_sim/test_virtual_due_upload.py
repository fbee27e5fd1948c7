"""The upload check on the Due's time (issue 23 §5): the largest file the firmware takes
(1 024 waypoints) uploaded to the Due image over the virtual WiFi, authenticated, gets its
verdict within 0.5 s of simulated time after the firmware took its last byte, whether it is
stored or refused (and a refusal keeps the old version), over the console at 115 200 baud too
(no flow control there: the check must keep up with the line). tools/virtual_due/upload_check.py does
the upload; about 25 s of wall time each on an idle machine. Skipped, in one line, where the
SAM core / WiFi / SD sources are absent."""
import os
import re

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
import due_image

due_image.require_sources()

from virtual_due import upload_check  # noqa: E402

VERDICT_S = 0.5   # simulated seconds from the last byte to the verdict


def _elf():
    return due_image.elf()


def test_the_largest_upload_is_stored_within_half_a_second_of_its_last_byte(tmp_path):
    r = upload_check.measure(_elf(), str(tmp_path), 1024)
    assert r["verdict"].startswith("ok stored BIG %d bytes" % r["bytes"]) and "waypoints=1024" in r["verdict"], r
    assert 0 < r["after_last_byte_s"] <= VERDICT_S, r["after_last_byte_s"]
    assert any(line.startswith("BIG ") for line in r["listing"]), r["listing"]


def test_an_unsafe_largest_upload_is_refused_as_quickly_and_the_old_version_stays(tmp_path):
    good = upload_check.largest_file(40)
    lines = upload_check.largest_file(1024).decode().split("\n")
    # waypoint 1000 (the header's 6 lines come first): R0 jumps 1500 counts in 100 ms
    f = lines[6 + 1000].split()
    f[1] = str(int(f[1]) + 1500)
    lines[6 + 1000] = " ".join(f)
    bad = "\n".join(lines).encode()
    r = upload_check.measure(_elf(), str(tmp_path), data=bad, before=good)
    assert r["verdict"].startswith("error upload: unsafe: ") and "'BIG' unchanged" in r["verdict"], r["verdict"]
    assert re.search(r"first: waypoint (99[89]|1000)", r["verdict"]), r["verdict"]   # the jump, found
    assert 0 < r["after_last_byte_s"] <= VERDICT_S, r["after_last_byte_s"]
    big = [line for line in r["listing"] if line.startswith("BIG ")]
    assert big and ("%d bytes" % len(good) in big[0] or "size=%d" % len(good) in big[0]), r["listing"]


def test_over_the_console_the_check_keeps_up_with_the_line(tmp_path):
    # 115 200 baud is 87 us a byte and cannot be held back; the check took about 100 us a byte
    # of soft float (0.730 s after the last byte) before the segment tests lost their extra
    # divisions and roots
    r = upload_check.measure_console(_elf(), str(tmp_path), 1024)
    assert r["verdict"].startswith("ok stored BIG %d bytes" % r["bytes"]), r
    assert 0 < r["after_last_byte_s"] <= VERDICT_S, r["after_last_byte_s"]
