"""The Due image for the virtual-Due tests (test_virtual_due*.py): a module that needs it calls
require_sources() first, which skips it in one line where the Arduino SAM core / WiFi / SD
sources are absent (CI); elf() builds the image (scripts/due_build.py, incremental) and
returns its path."""
import os

import pytest

import due_build

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKIP = ("Arduino SAM core 1.6.12 / WiFi 1.2.7 / SD 1.3.0 sources absent (ARDUINO_SAM_DIR etc.): "
        "no Due image for the virtual Due")


def require_sources():
    try:
        due_build.locate()
    except due_build.SourcesMissing:
        pytest.skip(SKIP, allow_module_level=True)


def elf():
    out = os.path.join(ROOT, "build/due")
    assert due_build.main(["--out", out]) == 0
    return os.path.join(out, "perseus-due.elf")
