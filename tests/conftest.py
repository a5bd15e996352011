from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATASETS = ROOT / "datasets"
SHIPPED = sorted(p.name for p in DATASETS.iterdir() if (p / "meta" / "info.json").is_file())
REAL = ROOT.parent / "shared" / "real" / "reach_to_grasp"

os.environ.setdefault("HF_DATASETS_DISABLE_PROGRESS_BARS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="session")
def shipped() -> list[str]:
    assert len(SHIPPED) == 6, SHIPPED
    return SHIPPED
