"""push_traj.py / `perseus push` name rules (issue 24 §1): the file's `name`
header wins, a file name that does not fit is refused (never cut), and two
different files of one invocation that map to one stored name are refused
before anything is sent."""
import push_traj


def ptj(path, name=None, r0=0):
    head = ["PTRJ 1"] + (["name %s" % name] if name else []) + ["actuators 1 2 3 4", "units ms count",
                                                                 "waypoints 2"]
    path.write_text("\n".join(head + ["0 %d 2048 2048 1" % (2048 + r0), "1000 2100 2048 2048 1", "end"]) + "\n")
    return str(path)


def names(*argv):
    a = push_traj.parse_args(list(argv) + ["--host", "127.0.0.1:1"])
    out = push_traj.load_files(a)
    return [n for _, n, _ in out] if isinstance(out, list) else out


def test_the_name_header_is_the_stored_name(tmp_path):
    assert names(ptj(tmp_path / "maneuver_for_today.ptj", name="wave")) == ["WAVE"]
    assert names(ptj(tmp_path / "push.ptj")) == ["PUSH"]


def test_a_long_file_name_is_refused_not_cut(tmp_path, capsys):
    a = ptj(tmp_path / "push_long_a.ptj")
    assert push_traj.main([a, "--host", "127.0.0.1:1", "--key-file", a]) == 2
    err = capsys.readouterr().err
    assert "push_long_a" in err and "--name" in err


def test_two_files_mapping_to_one_name_are_refused(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    one = ptj(tmp_path / "push.ptj")
    two = ptj(tmp_path / "a" / "PUSH.ptj", r0=10)
    rc = push_traj.main([one, two, "--host", "127.0.0.1:1", "--key-file", one])
    assert rc == 2
    err = capsys.readouterr().err
    assert "both be stored as PUSH" in err and one in err and two in err
    three = ptj(tmp_path / "x.ptj", name="push", r0=20)
    assert push_traj.main([one, three, "--host", "127.0.0.1:1", "--key-file", one]) == 2


def test_the_same_file_twice_is_one_upload(tmp_path):
    one = ptj(tmp_path / "push.ptj")
    assert names(one, one) == ["PUSH"]
