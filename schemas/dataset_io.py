"""Writing and opening demo datasets through the `lerobot` library (its import costs seconds).

This is the only module that imports lerobot; learning never does (ingest reads the v3.0
parquet with pyarrow). Datasets are written with lerobot's own API (`create`, `add_frame`,
`save_episode`, `finalize`), so that `LeRobotDataset(repo_id, root=...)` opens them.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pyarrow as pa

VIDEO_BACKEND = "pyav"  # we store no video; naming a backend keeps torchcodec's loader quiet


@dataclass
class DemoArrays:
    """One demo to write, sampled at the dataset's fps: arrays of shape (T, width), float32.

    Keys of `features` are the feature names of SPEC.md section 1 (observation.state, ...).
    """

    features: dict[str, np.ndarray]
    task: str


def _quiet_imports() -> None:
    os.environ.setdefault("HF_DATASETS_DISABLE_PROGRESS_BARS", "1")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    logging.getLogger("lerobot").setLevel(logging.ERROR)
    logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)


def feature_spec(names: dict[str, list[str]]) -> dict:
    """The lerobot `features` dict for our float32 vector features, from their element names."""
    return {key: {"dtype": "float32", "shape": (len(n),), "names": list(n)} for key, n in names.items()}


def write_dataset(
    root: Path,
    repo_id: str,
    fps: int,
    robot_type: str,
    names: dict[str, list[str]],
    demos: list[DemoArrays],
    meta_tables: dict[str, "pa.Table"] | None = None,
) -> Path:
    """Write `demos` as a LeRobot v3.0 dataset at `root` (replaced when it exists), with
    `meta_tables` (path under the dataset, e.g. "meta/import_report.parquet" -> table) beside.

    Written into a temporary sibling folder and renamed when complete, so a killed run leaves
    no half-written dataset. `meta/stats.json` is rewritten with its keys in feature order
    (lerobot's own order follows a set, which varies between runs), so that the output is
    byte-identical for identical input.
    """
    _quiet_imports()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(root)
    tmp = root.with_name(root.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    ds = LeRobotDataset.create(
        repo_id=repo_id,
        fps=fps,
        features=feature_spec(names),
        root=tmp,
        robot_type=robot_type,
        use_videos=False,
        video_backend=VIDEO_BACKEND,
    )
    for demo in demos:
        length = len(next(iter(demo.features.values())))
        for k in range(length):
            frame = {key: np.asarray(value[k], dtype=np.float32) for key, value in demo.features.items()}
            frame["task"] = demo.task
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    canonicalize_stats(tmp)
    if meta_tables:
        import pyarrow.parquet as pq

        for rel, table in meta_tables.items():
            pq.write_table(table, tmp / rel)
    if root.exists():
        shutil.rmtree(root)
    tmp.rename(root)
    return root


def canonicalize_stats(root: Path) -> None:
    """Rewrite meta/stats.json with features in info.json order (content unchanged)."""
    info = json.loads((root / "meta" / "info.json").read_text())
    path = root / "meta" / "stats.json"
    stats = json.loads(path.read_text())
    order = [k for k in info["features"] if k in stats] + sorted(k for k in stats if k not in info["features"])
    path.write_text(json.dumps({k: stats[k] for k in order}, indent=4))


def open_with_lerobot(root: Path, repo_id: str = "local/dataset"):
    """`LeRobotDataset(repo_id, root=root)`, offline and quiet (for tests and publishing)."""
    _quiet_imports()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend=VIDEO_BACKEND)
