"""lerobot's own dataset viewer opens a shipped dataset (offline, saving a Rerun recording)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import DATASETS, ROOT

pytestmark = pytest.mark.slow


def test_lerobot_dataset_viz_writes_a_rerun_recording_of_a_shipped_dataset(tmp_path):
    viz = shutil.which("lerobot-dataset-viz") or str(Path(sys.executable).with_name("lerobot-dataset-viz"))
    r = subprocess.run(
        [viz, "--repo-id", "local/leonardo_button_press", "--root", str(DATASETS / "leonardo_button_press"), "--episode-index", "0", "--save", "1", "--output-dir", str(tmp_path), "--num-workers", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
    )
    assert r.returncode == 0, r.stderr[-2000:]
    files = list(tmp_path.glob("*.rrd"))
    assert len(files) == 1
    data = files[0].read_bytes()
    assert data[:4] == b"RRF2" and len(data) > 10_000  # a Rerun recording with the demo's frames
