#!/usr/bin/env python3
"""Writes the bad-input corpus of trajectory files: tests_native/corpus/traj/*.ptj
and its manifest expected.txt.

Every file breaks one rule of docs/trajectory-format.md (or one safety check)
and the manifest says what the device's error must contain for a user to
find and fix the problem: the line, and what was expected. The expectations
are written from the format document, not copied from the firmware's output;
an entry marked @known-wrong is one where the firmware does not say it yet
(see docs/robustness.md). The output is deterministic and committed; run this
after adding a case:

    python3 tests_native/corpus/make_traj_corpus.py
"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "traj")

# A valid file; line numbers below refer to it:
#  1 PTRJ 1 / 2 name / 3 actuators / 4 units / 5 waypoints / 6-8 data / 9 end
LINES = [
    b"PTRJ 1",
    b"name push",
    b"actuators 1 2 3 4",
    b"units ms count",
    b"waypoints 3",
    b"0 2048 2048 2048 1",
    b"1000 2100 2000 2048 1",
    b"2000 2148 1950 2048 1",
    b"end",
]


def base(**repl):
    """The valid file with some lines replaced: line number -> bytes (None drops it)."""
    lines = list(LINES)
    for k, v in sorted(repl.items(), key=lambda kv: -int(kv[0][1:])):
        i = int(k[1:]) - 1
        if v is None:
            del lines[i]
        else:
            lines[i] = v
    return b"\n".join(lines) + b"\n"


def rows(n, step_ms=100):
    return b"".join(b"%d 2048 2048 2048 1\n" % (i * step_ms) for i in range(n))


HEAD = b"PTRJ 1\nactuators 1 2 3 4\nunits ms count\n"

CASES = [
    # --- bytes and lines
    ("byte_nul.ptj", base(l6=b"0 2048 20\x0048 2048 1"), ["line 6:", "0x00", "not printable"]),
    ("byte_latin1.ptj", base(l2=b"name pouss\xe9e"), ["line 2:", "0xE9", "not printable"]),
    ("byte_utf8_bom.ptj", b"\xef\xbb\xbf" + base(), ["line 1:", "0xEF", "column 1"]),
    ("byte_escape.ptj", base(l7=b"1000 2100 \x1b[0m2000 2048 1"), ["line 7:", "0x1B"]),
    ("byte_del.ptj", base(l8=b"2000 2148 1950 2048 1\x7f"), ["line 8:", "0x7F"]),
    ("byte_formfeed.ptj", base(l4=b"units ms count\x0c"), ["line 4:", "0x0C"]),
    ("cr_alone.ptj", base().replace(b"waypoints 3\n", b"waypoints 3\r"), ["line 5:", "CR", "LF"]),
    ("line_too_long.ptj", base(l2=b"name push # " + b"x" * 90), ["line 2:", "96 bytes"]),
    ("line_97_bytes.ptj", base(l2=b"name push #" + b"x" * 86), ["line 2:", "96 bytes"]),
    ("line_97_bytes_crlf.ptj", base(l2=b"name push #" + b"x" * 86).replace(b"\n", b"\r\n"), ["line 2:", "96 bytes"]),
    ("line_too_long_data.ptj", base(l7=b"1000" + b" " * 80 + b"2100 2000 2048 1"), ["line 7:", "96 bytes"]),
    # --- the magic line
    ("empty.ptj", b"", ["empty"]),
    ("blank_only.ptj", b"\n  \n\t\n", ["empty"]),
    ("comments_only.ptj", b"# nothing here\n# at all\n", ["empty"], "@known-wrong"),
    ("magic_wrong_word.ptj", base(l1=b"PTRK 1"), ["line 1:", "PTRJ 1", "'PTRK'"]),
    ("magic_lower_case.ptj", base(l1=b"ptrj 1"), ["line 1:", "PTRJ 1"]),
    ("magic_version_2.ptj", base(l1=b"PTRJ 2"), ["line 1:", "version 2", "expected 1"]),
    ("magic_version_word.ptj", base(l1=b"PTRJ one"), ["line 1:", "'one'", "expected 1"]),
    ("magic_no_version.ptj", base(l1=b"PTRJ"), ["line 1:", "PTRJ 1"]),
    ("magic_extra_field.ptj", base(l1=b"PTRJ 1 beta"), ["line 1:", "PTRJ 1"]),
    ("magic_missing.ptj", base(l1=None), ["line 1:", "PTRJ 1", "'name'"]),
    ("magic_after_comments.ptj", b"# generated\n\n" + base(l1=b"actuators 1 2 3 4"), ["line 3:", "PTRJ 1"]),
    ("magic_twice.ptj", base(l2=b"PTRJ 1"), ["line 2:", "PTRJ"]),
    # --- header lines
    ("header_unknown.ptj", base(l2=b"speed 5"), ["line 2:", "unknown keyword 'speed'", "waypoints"]),
    ("header_typo.ptj", base(l5=b"waypoint 3"), ["line 5:", "'waypoint'"]),
    ("header_upper_case.ptj", base(l4=b"UNITS ms count"), ["line 4:", "'UNITS'"]),
    ("header_duplicate_name.ptj", base(l3=b"name again\nactuators 1 2 3 4"), ["line 3:", "duplicate", "'name'"]),
    ("header_duplicate_units.ptj", base(l5=b"units ms count\nwaypoints 3"), ["line 5:", "duplicate", "'units'"]),
    ("name_too_long.ptj", base(l2=b"name pushpushpush"), ["line 2:", "8 characters"]),
    ("name_bad_char.ptj", base(l2=b"name push.1"), ["line 2:", "A-Z a-z 0-9 _ -"]),
    ("name_two_words.ptj", base(l2=b"name push it"), ["line 2:", "name", "1-8 characters"]),
    ("name_missing_value.ptj", base(l2=b"name"), ["line 2:", "name", "1-8 characters"]),
    ("actuators_three.ptj", base(l3=b"actuators 1 2 3"), ["line 3:", "4 IDs"]),
    ("actuators_five.ptj", base(l3=b"actuators 1 2 3 4 5"), ["line 3:", "4 IDs"]),
    ("actuators_id_253.ptj", base(l3=b"actuators 1 2 253 4"), ["line 3:", "R2", "253", "0..252"]),
    ("actuators_id_word.ptj", base(l3=b"actuators 1 two 3 4"), ["line 3:", "R1", "'two'", "0..252"]),
    ("actuators_id_negative.ptj", base(l3=b"actuators -1 2 3 4"), ["line 3:", "R0", "'-1'"]),
    ("actuators_id_repeated.ptj", base(l3=b"actuators 1 2 2 4"), ["line 3:", "ID 2", "R1", "R2"]),
    ("units_degrees.ptj", base(l4=b"units deg count"), ["line 4:", "ms count"]),
    ("units_incomplete.ptj", base(l4=b"units ms"), ["line 4:", "ms count"]),
    ("waypoints_one.ptj", base(l5=b"waypoints 1"), ["line 5:", "waypoints 1", "2..1024"]),
    ("waypoints_zero.ptj", base(l5=b"waypoints 0"), ["line 5:", "2..1024"]),
    ("waypoints_1025.ptj", base(l5=b"waypoints 1025"), ["line 5:", "1025", "2..1024"]),
    ("waypoints_word.ptj", base(l5=b"waypoints three"), ["line 5:", "'three'", "2..1024"]),
    ("waypoints_8_digits.ptj", base(l5=b"waypoints 00000003"), ["line 5:", "more than 7 digits"]),
    ("waypoints_missing_value.ptj", base(l5=b"waypoints"), ["line 5:", "2..1024"]),
    ("missing_actuators.ptj", base(l3=None), ["line 5:", "missing 'actuators'"]),
    ("missing_units.ptj", base(l4=None), ["line 5:", "missing 'units'"]),
    ("missing_waypoints.ptj", base(l5=None), ["line 5:", "missing 'waypoints'"]),
    ("header_after_data.ptj", base(l7=b"name late\n1000 2100 2000 2048 1"), ["line 7:", "'name'", "after the data"]),
    # --- data lines
    ("data_four_fields.ptj", base(l7=b"1000 2100 2000 2048"), ["line 7:", "4 fields", "T C0 C1 C2 C3"]),
    ("data_six_fields.ptj", base(l7=b"1000 2100 2000 2048 1 1"), ["line 7:", "6 fields"]),
    ("data_commas.ptj", base(l7=b"1000,2100,2000,2048,1"), ["line 7:"]),
    ("time_first_not_zero.ptj", base(l6=b"10 2048 2048 2048 1"), ["line 6:", "first waypoint", "0"]),
    ("time_repeated.ptj", base(l7=b"0 2100 2000 2048 1"), ["line 7:", "time 0", "not after"]),
    ("time_backwards.ptj", base(l8=b"500 2148 1950 2048 1"), ["line 8:", "500", "1000"]),
    ("time_beyond_hour.ptj", base(l8=b"3600001 2148 1950 2048 1"), ["line 8:", "3600001", "3600000"]),
    ("time_negative.ptj", base(l7=b"-1000 2100 2000 2048 1"), ["line 7:", "time", "'-1000'"]),
    ("time_plus_sign.ptj", base(l7=b"+1000 2100 2000 2048 1"), ["line 7:", "time", "'+1000'"]),
    ("time_decimal.ptj", base(l7=b"1000.5 2100 2000 2048 1"), ["line 7:", "'1000.5'"]),
    ("time_8_digits.ptj", base(l8=b"10000000 2148 1950 2048 1"), ["line 8:", "more than 7 digits"]),
    ("goal_4096.ptj", base(l7=b"1000 2100 4096 2048 1"), ["line 7:", "R1", "4096", "0..4095"]),
    ("goal_word.ptj", base(l7=b"1000 2100 x12 2048 1"), ["line 7:", "R1", "'x12'", "expected 0..4095"]),
    ("goal_hex.ptj", base(l7=b"1000 0x834 2000 2048 1"), ["line 7:", "R0", "'0x834'"]),
    ("goal_negative.ptj", base(l7=b"1000 2100 2000 2048 -1"), ["line 7:", "gripper", "'-1'"]),
    ("goal_8_digits.ptj", base(l7=b"1000 2100 2000 00002048 1"), ["line 7:", "R2", "more than 7 digits"]),
    ("goal_degrees.ptj", base(l7=b"1000 10.5deg 2000 2048 1"), ["line 7:", "R0", "'10.5deg'"]),
    ("data_too_many.ptj", base(l9=b"3000 2148 1950 2048 1\nend"), ["line 9:", "more data lines", "waypoints 3"]),
    ("data_too_few.ptj", base(l8=None), ["line 8:", "2 data lines", "waypoints 3"]),
    # --- the end
    ("end_missing.ptj", base(l9=None), ["truncated", "'end'"]),
    ("end_missing_cut_line.ptj", base(l9=None).rstrip(b"\n")[:-8], ["line 8:", "fields"]),
    ("end_with_argument.ptj", base(l9=b"end now"), ["line 9:", "'end'"]),
    ("end_upper_case.ptj", base(l9=b"END"), ["line 9:", "'END'", "'end'"], "@known-wrong"),
    ("end_early.ptj", b"PTRJ 1\nend\n", ["line 2:", "waypoints"]),
    ("after_end.ptj", base() + b"4000 2048 2048 2048 1\n", ["line 10:", "after end"]),
    ("header_only.ptj", b"PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n", ["truncated", "'end'"]),
    # --- the legacy format
    ("legacy_nine_numbers.ptj", b"2048 2048 2048 2048 2048 2048 2048 2048 1\n", ["9 numbers", "multiple of 4"]),
    ("legacy_letter.ptj", b"2048 2048 2048 2048 x048 2048 2048 2048\n", ["line 1:", "'x'", "digit"]),
    ("legacy_one_waypoint.ptj", b"2048 2048 2048 1\n", ["fewer than 2 waypoints"]),
    ("legacy_4096.ptj", b"2048 2048 4096 2048 2048 2048 1 1\n", ["number 3", "4096", "0..4095"]),
    ("legacy_8_digits.ptj", b"2048 2048 2048 2048 2048 2048 1 10000000\n", ["line 1:", "more than 7 digits"]),
    ("legacy_negative.ptj", b"2048 -2048 2048 2048 2048 2048 1 1\n", ["line 1:", "'-'", "digit"]),
    ("legacy_too_many.ptj", b"2048 " * 4100 + b"\n", ["more than 4096 numbers"]),
    ("legacy_comment.ptj", b"2048 2048 2048 2048 # R0\n2048 2048 1 1\n", ["line 1:", "'#'", "digit"]),
    # --- parses, but the device's safety checks refuse it
    ("check_joint_below.ptj", base(l7=b"1000 1000 2000 2048 1"), ["unsafe", "waypoint 1", "R0", "1000", "min 1024", "CW"]),
    ("check_joint_above.ptj", base(l7=b"1000 2100 3100 2048 1"), ["unsafe", "waypoint 1", "R1", "3100", "max 3072", "CCW"]),
    ("check_gripper_zero.ptj", base(l6=b"0 2048 2048 2048 0"), ["unsafe", "waypoint 0", "gripper", "min 1"]),
    ("check_gripper_above.ptj", base(l8=b"2000 2148 1950 2048 1100"), ["unsafe", "waypoint 2", "gripper", "max 1025"]),
    ("check_range_line.ptj", base(l7=b"1000 1000 2000 2048 1"), ["unsafe", "line 7"], "@known-wrong"),
    ("check_ids.ptj", base(l3=b"actuators 5 6 7 8"), ["unsafe", "R0", "ID 5", "ID 1"]),
    ("check_speed.ptj", base(l7=b"200 2900 2000 2048 1"), ["unsafe", "R0", "speed", "max 2389"]),
    ("check_accel.ptj", base(l7=b"1000 2100 2000 2048 1", l8=b"1100 2148 1950 2048 1"), ["unsafe", "acceleration", "max 20000"]),
    ("check_message_cut.ptj", base(l7=b"1000 2100 2000 2048 1", l8=b"1100 2148 1950 2048 1"), ["unsafe", "(max 20000)"]),
    ("check_collision.ptj", base(l7=b"4000 1024 1024 2048 1", l8=b"8000 1024 1024 2048 1"), ["unsafe", "L1", "body"]),
    ("check_many.ptj", base(l7=b"1000 1000 3100 4000 2000"), ["unsafe", "violations, first"]),
    ("check_legacy_range.ptj", b"1030 1020 2048 2048 2048 2048 1 1\n", ["unsafe", "waypoint 1", "R0", "1020"]),
]


def main():
    os.makedirs(OUT, exist_ok=True)
    for f in os.listdir(OUT):
        if f.endswith(".ptj"):
            os.remove(os.path.join(OUT, f))
    seen = set()
    lines = [
        "# The bad-input corpus of trajectory files, written by make_traj_corpus.py.",
        "# FILE<TAB>SUBSTRING[<TAB>SUBSTRING...][<TAB>@known-wrong]",
        "# Every substring must be in the device's error (TrajSink: parse, then the",
        "# safety checks with the default limits). @known-wrong: the firmware does",
        "# not say it yet (docs/robustness.md); the test then requires it still fails.",
    ]
    for case in CASES:
        name, data, expect = case[0], case[1], case[2]
        flags = list(case[3:])
        assert name not in seen, name
        seen.add(name)
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(data)
        lines.append("\t".join([name] + expect + flags))
    with open(os.path.join(OUT, "expected.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("%d files" % len(CASES))


if __name__ == "__main__":
    main()
