"""lerobot-doctor (PyPI), a third-party quality checker, reports no FAIL on any shipped dataset."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import DATASETS, SHIPPED

pytestmark = pytest.mark.slow

DOCTOR = shutil.which("lerobot-doctor") or str(Path(sys.executable).with_name("lerobot-doctor"))


@pytest.mark.parametrize("name", SHIPPED)
def test_lerobot_doctor_reports_no_fail(name):
    out = subprocess.run([DOCTOR, str(DATASETS / name)], capture_output=True, text=True)
    report = out.stdout + out.stderr
    summary = re.search(r"Summary: (\d+) PASS(?: \| (\d+) WARN)?(?: \| (\d+) FAIL)?", report)
    assert summary, report[-2000:]
    assert "[FAIL]" not in report and not summary.group(3), report
    assert int(summary.group(1)) >= 8
