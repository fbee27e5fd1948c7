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
