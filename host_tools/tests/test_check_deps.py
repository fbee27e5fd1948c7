"""scripts/check_deps.py: the files a link opened are what it maps to
packages; link-time optimisation's own temporaries (ltrans objects in /tmp)
are the build's, not a package's, and must not be reported missing."""
import importlib.util
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def load():
    spec = importlib.util.spec_from_file_location("check_deps", os.path.join(ROOT, "scripts", "check_deps.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_link_trace_keeps_system_files_and_drops_lto_temporaries(tmp_path):
    trace = tmp_path / "link.trace"
    trace.write_text("/usr/lib/gcc/arm-none-eabi/12.2.1/thumb/v7-m/nofp/crti.o\n"
                     "/tmp/ccfdU3v9.ltrans0.ltrans.o\n"
                     "/tmp/ccfdU3v9.ltrans12.ltrans.o\n"
                     "(/usr/lib/arm-none-eabi/newlib/thumb/v7-m/nofp/libc_nano.a)memcpy-stub.o\n")
    got = load().link_trace(str(trace))
    assert "/usr/lib/gcc/arm-none-eabi/12.2.1/thumb/v7-m/nofp/crti.o" in got
    assert "/usr/lib/arm-none-eabi/newlib/thumb/v7-m/nofp/libc_nano.a" in got
    assert not any("ltrans" in p for p in got), got


def test_python_half_reports_an_import_requirements_txt_does_not_name(tmp_path):
    # the self-test of `make check-deps` once covered the system packages only:
    # an import missing from requirements.txt could go unreported
    import sys
    mod = load()
    (tmp_path / "tool").mkdir()
    (tmp_path / "tool" / "a.py").write_text("import os\nimport numpy as np\nfrom tool import b\n"
                                            "import nosuchmodule_perseus\n")
    (tmp_path / "tool" / "b.py").write_text("import json\n")
    files = ["tool/a.py", "tool/b.py"]
    req = mod.requirements()
    assert "numpy" in req
    got = mod.python_problems(sys.executable, files=files, req=req, top=str(tmp_path))
    assert got == ["tool/a.py imports 'nosuchmodule_perseus', which no installed distribution provides: "
                   "add it to requirements.txt"]
    got = mod.python_problems(sys.executable, files=files, req=req - {"numpy"}, top=str(tmp_path))
    assert "tool/a.py imports 'numpy' (distribution numpy), which requirements.txt does not name" in got
    assert len(got) == 2


def test_requirements_are_read_by_their_normalised_names(tmp_path):
    req = tmp_path / "requirements.txt"
    req.write_text("# comment\npytest>=7\ndynamixel-sdk==4.1.0  # the SDK\nFoxglove_SDK==0.30.3\nPy.Elftools\n\n")
    assert load().requirements(str(req)) == {"pytest", "dynamixel-sdk", "foxglove-sdk", "py-elftools"}
