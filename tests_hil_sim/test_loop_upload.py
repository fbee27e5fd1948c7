"""Full loop: uploads that must not land (cut off, wrong checksum, unsafe
trajectory) are refused with a message naming what was wrong, and the file
stored before stays byte for byte, with nothing else listed. The emulator's
record shows the arm was not touched meanwhile."""

import re

import pytest

import loop_util as lu
from loop_util import loop_rig  # noqa: F401  (fixture)


@pytest.fixture
def stored(loop_rig):  # noqa: F811
    """A rig with PUSH stored; (rig, link, original bytes, show lines, list lines)."""
    r = loop_rig()
    link = r.link()
    data = lu.preset("push")
    rep = r.upload(link, "PUSH", data)
    assert rep.text.startswith("stored PUSH"), rep.line
    return r, link, data, r.stored(link, "PUSH"), r.listing(link)


def _assert_unchanged(r, link, data, show, listing):
    now = r.stored(link, "PUSH")
    assert now == show
    # `show` gives the file's lines: they are the uploaded bytes exactly
    assert "\n".join(now) + "\n" == data.decode()
    assert r.listing(link) == listing


def _no_motion(rec, t0):
    moved = [i for i in rec.instructions if i["t"] >= t0 and i["instruction"] in ("write", "sync_write", "reboot")]
    assert not moved, "the arm got %d write instructions during a refused upload: %s" % (len(moved), moved[:3])


def test_upload_cut_off_halfway_keeps_the_previous_file(stored):
    r, link, data, show, listing = stored
    other = r.link()                         # a second session hears the abandon event
    new = lu.preset("swing")
    t0 = r.chain.record.instructions[-1]["t"]
    cut = link                               # the session with control uploads, then vanishes
    ready = cut.command("put PUSH %d %08x replace" % (len(new), __import__("zlib").crc32(new) & 0xFFFFFFFF))
    assert ready.text.startswith("ready"), ready.line
    cut._t.send(new[:len(new) // 2], 10)
    cut.close()
    ev = lu.wait_event(other, r"upload 'PUSH' .*abandoned", 20)
    assert "connection lost after %d of %d bytes" % (len(new) // 2, len(new)) in ev, ev
    assert "'PUSH' unchanged" in ev, ev
    _assert_unchanged(r, r.link(), data, show, listing)
    _no_motion(r.chain.record, t0)


def test_upload_with_wrong_checksum_is_refused(stored):
    r, link, data, show, listing = stored
    new = lu.preset("swing")
    t0 = r.chain.record.instructions[-1]["t"]
    err = lu.put_raw(link, "PUSH", new, crc=0x12345678)
    assert isinstance(err, lu.LinkError), err
    assert err.kind == "upload", err
    assert re.search(r"crc mismatch: the data has [0-9a-f]{8}, put said 12345678; 'PUSH' unchanged", err.text), err
    _assert_unchanged(r, link, data, show, listing)
    _no_motion(r.chain.record, t0)


@pytest.mark.parametrize("rows,words", [
    # R0 at +100 deg: count trunc(100 * 4096 / 360 + 2048) = 3185, beyond 3072
    ([(0, 3185, 2048, 2048, 1), (1000, 2048, 2048, 2048, 1)], ["R0", "3185", "beyond", "3072"]),
    # R0 +90 deg, R1 +90 deg: link L1 swings south into the spacecraft body
    ([(0, 2048, 2048, 2048, 1), (2000, 3072, 3072, 2048, 1)], ["body"]),
], ids=["joint-at-100-deg", "body-collision"])
def test_unsafe_trajectory_is_refused(stored, rows, words):
    r, link, data, show, listing = stored
    t0 = r.chain.record.instructions[-1]["t"]
    err = lu.put_raw(link, "PUSH", lu.ptrj(rows))
    assert isinstance(err, lu.LinkError), err
    assert err.kind == "upload", err
    assert "unsafe" in err.text and "'PUSH' unchanged" in err.text, err
    for w in words:
        assert w in err.text, (w, err.text)
    _assert_unchanged(r, link, data, show, listing)
    _no_motion(r.chain.record, t0)
    # and it is not runnable under another name either: nothing was stored
    assert not any(line.split()[0] != "PUSH" for line in r.listing(link))


def test_largest_upload_is_checked_without_waiting_a_cycle_per_slice(loop_rig):  # noqa: F811
    # The commit reads back, parses and checks in slices of 40 bytes; the native
    # board slept until the next 10 ms cycle after each slice, so 1000 waypoints
    # (34 KB, ~850 slices) took at least 8.5 s by construction. The Due's loop()
    # never sleeps; perseus-native now does the same while a check is going.
    import time
    import bench  # tools/bench.py: the same 1000-waypoint file as `make bench`
    r = loop_rig()
    link = r.link()
    data = bench.ptrj_bytes(bench.dense_trajectory(1000))
    assert len(data) > 30000
    t = time.monotonic()
    rep = r.upload(link, "UP1000", data)
    took = time.monotonic() - t
    assert rep.text.startswith("stored UP1000"), rep.line
    assert "waypoints=1000" in rep.text, rep.text
    assert took < 4.0, "upload + sliced check of 1000 waypoints took %.1f s" % took
