"""The dataset contract validator: one malformed dataset per rule, through the API and the CLI.

Each case copies the shipped `leonardo_button_press` dataset into tmp_path, breaks exactly one
rule (info.json edited, or the data parquet rewritten with pyarrow keeping its schema metadata),
and checks that `validate_dataset` raises InvalidDataset with a problem whose message holds a
pinned substring and which names the right file, demo and feature; and that
`python -m schemas.validate` exits 2 with `error:` lines on stderr and no traceback.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from schemas.dataset import validate_dataset
from schemas.errors import InvalidDataset, Problem
from schemas.robot_models import LEONARDO_URDF

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_DATASET = ROOT / "datasets" / "leonardo_button_press"
INFO = "meta/info.json"
DATA = "data/chunk-000/file-000.parquet"
STATE = "observation.state"
ACTION = "action"
TACTILE = "observation.tactile"
ENV = "observation.environment_state"


# ---------------------------------------------------------------- fixtures and mutation helpers


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    """A private copy of the shipped valid dataset."""
    dst = tmp_path / "leonardo_button_press"
    shutil.copytree(SHIPPED_DATASET, dst)
    return dst


def edit_info(root: Path, change: Callable[[dict], None]) -> None:
    path = root / INFO
    info = json.loads(path.read_text())
    change(info)
    path.write_text(json.dumps(info, indent=4))


def rewrite_data(root: Path, change: Callable[[pa.Table], pa.Table]) -> None:
    """Read the data parquet, change it, write it back with the original schema metadata."""
    path = root / DATA
    table = pq.read_table(path)
    new = change(table)
    pq.write_table(new.replace_schema_metadata(table.schema.metadata), path)


def episode_rows(table: pa.Table, demo: int) -> np.ndarray:
    return np.asarray(table.column("episode_index").to_pylist()) == demo


def list_values(table: pa.Table, key: str) -> np.ndarray:
    """A fixed-size-list float column as an (N, width) float32 array."""
    arr = table.column(key).combine_chunks()
    return np.array(arr.flatten().to_numpy(zero_copy_only=False), dtype=np.float32).reshape(len(arr), arr.type.list_size)


def set_list_column(table: pa.Table, key: str, values: np.ndarray) -> pa.Table:
    """Replace a fixed-size-list column by `values` (N, width), keeping its arrow field."""
    field = table.schema.field(key)
    width = field.type.list_size
    flat = pa.array(np.asarray(values, dtype=np.float32).ravel(), type=field.type.value_type)
    arr = pa.FixedSizeListArray.from_arrays(flat, width)
    return table.set_column(table.schema.get_field_index(key), field, arr.cast(field.type))


def set_timestamps(table: pa.Table, t: np.ndarray) -> pa.Table:
    field = table.schema.field("timestamp")
    return table.set_column(table.schema.get_field_index("timestamp"), field, pa.array(np.asarray(t, np.float32), type=field.type))


def timestamps(table: pa.Table) -> np.ndarray:
    return np.asarray(table.column("timestamp").to_pylist(), dtype=np.float32)


# ---------------------------------------------------------------- the mutations, one per rule


def nan_in_state_demo2(root: Path) -> None:
    def change(table):
        v = list_values(table, STATE)
        v[np.flatnonzero(episode_rows(table, 2))[5], 4] = np.nan
        return set_list_column(table, STATE, v)

    rewrite_data(root, change)


def timestamps_backwards_demo1(root: Path) -> None:
    def change(table):
        t = timestamps(table)
        i = np.flatnonzero(episode_rows(table, 1))[10]
        t[i], t[i + 1] = t[i + 1], t[i]
        return set_timestamps(table, t)

    rewrite_data(root, change)


def repeated_timestamp_demo3(root: Path) -> None:
    def change(table):
        t = timestamps(table)
        i = np.flatnonzero(episode_rows(table, 3))[20]
        t[i + 1] = t[i]
        return set_timestamps(table, t)

    rewrite_data(root, change)


def short_demo4(root: Path) -> None:
    def change(table):
        rows = episode_rows(table, 4)
        keep = ~rows
        keep[np.flatnonzero(rows)[:60]] = True  # 60 frames at 120 fps: 0.49 s
        return table.take(pa.array(np.flatnonzero(keep)))

    rewrite_data(root, change)


def env_zeros_demo5(root: Path) -> None:
    def change(table):
        v = list_values(table, ENV)
        v[episode_rows(table, 5)] = 0.0
        return set_list_column(table, ENV, v)

    rewrite_data(root, change)


def state_float64_in_parquet(root: Path) -> None:
    def change(table):
        i = table.schema.get_field_index(STATE)
        new_type = pa.list_(pa.float64(), 9)
        return table.set_column(i, pa.field(STATE, new_type), table.column(STATE).cast(new_type))

    rewrite_data(root, change)


def action_column_dropped(root: Path) -> None:
    rewrite_data(root, lambda table: table.drop_columns([ACTION]))


def env_width_mismatch(root: Path) -> None:
    """info.json declares a 7-wide object pose; the data holds 3 values a frame."""

    def change(info):
        info["features"][ENV]["shape"] = [7]
        info["features"][ENV]["names"] = ["x", "y", "z", "qx", "qy", "qz", "qw"]

    edit_info(root, change)


def garbage_data(root: Path) -> None:
    (root / DATA).write_bytes(b"this is not a parquet file \x00\x01\x02" * 40)


def truncated_info(root: Path) -> None:
    text = (root / INFO).read_text()
    (root / INFO).write_text(text[: len(text) // 2])


def deleted_info(root: Path) -> None:
    (root / INFO).unlink()


def version_v21(root: Path) -> None:
    edit_info(root, lambda info: info.update(codebase_version="v2.1"))


def fps_zero(root: Path) -> None:
    edit_info(root, lambda info: info.update(fps=0))


def fps_nan(root: Path) -> None:
    edit_info(root, lambda info: info.update(fps=float("nan")))


def action_feature_removed(root: Path) -> None:
    edit_info(root, lambda info: info["features"].pop(ACTION))


def features_not_object(root: Path) -> None:
    edit_info(root, lambda info: info.update(features=["observation.state"]))


def env_shape_2(root: Path) -> None:
    def change(info):
        info["features"][ENV]["shape"] = [2]
        info["features"][ENV]["names"] = ["x", "y"]

    edit_info(root, change)


def state_shape_2d(root: Path) -> None:
    edit_info(root, lambda info: info["features"][STATE].update(shape=[9, 1]))


def action_dtype_float64(root: Path) -> None:
    edit_info(root, lambda info: info["features"][ACTION].update(dtype="float64"))


def tactile_names_count(root: Path) -> None:
    edit_info(root, lambda info: info["features"][TACTILE].update(names=["fsr_0", "fsr_1"]))


def joint_renamed(root: Path) -> None:
    def change(info):
        names = info["features"][STATE]["names"]
        names[names.index("right_elbow")] = "left_elbow"

    edit_info(root, change)


def robot_type_unknown(root: Path) -> None:
    edit_info(root, lambda info: info.update(robot_type="wall_e"))


def bad_robot_urdf(root: Path) -> None:
    (root / "meta" / "robot.urdf").write_text('<robot name="broken"><link')


def tasks_removed(root: Path) -> None:
    (root / "meta" / "tasks.parquet").unlink()


def data_files_removed(root: Path) -> None:
    for f in (root / "data").rglob("*.parquet"):
        f.unlink()


@dataclass(frozen=True)
class Case:
    id: str
    mutate: Callable[[Path], None]
    message: str  # pinned substring of the problem's message
    file: str  # relative to the dataset folder ("" = the folder itself)
    demo: int | None = None
    feature: str | None = None


CASES = [
    Case("nan_in_state", nan_in_state_demo2, "1 frames hold NaN or Inf, first at t = ", DATA, 2, STATE),
    Case("timestamps_backwards", timestamps_backwards_demo1, "timestamps run backwards at frame 11", DATA, 1, "timestamp"),
    Case("repeated_timestamp", repeated_timestamp_demo3, "1 repeated timestamps, first at frame 21", DATA, 3, "timestamp"),
    Case("demo_too_short", short_demo4, "lasts 0.492 s, shorter than 1.0 s", DATA, 4, "timestamp"),
    Case("object_never_tracked", env_zeros_demo5, "the object is never tracked (every frame NaN or zeros)", DATA, 5, ENV),
    Case("parquet_float64", state_float64_in_parquet, "values are double, expected float32", DATA, None, STATE),
    Case("column_missing", action_column_dropped, "column missing from the data file", DATA, None, ACTION),
    Case("width_mismatch", env_width_mismatch, "holds 3 values a frame, info.json declares shape [7]", DATA, None, ENV),
    Case("garbage_parquet", garbage_data, "cannot be read as parquet", DATA),
    Case("truncated_info", truncated_info, "is not valid JSON", INFO),
    Case("missing_info", deleted_info, "missing: a LeRobot v3.0 dataset has meta/info.json", INFO),
    Case("codebase_v21", version_v21, "codebase_version is 'v2.1', expected 'v3.0'", INFO, None, "codebase_version"),
    Case("fps_zero", fps_zero, "fps must be a positive number of frames per second, got 0", INFO, None, "fps"),
    Case("fps_nan", fps_nan, "fps must be a positive number of frames per second, got nan", INFO, None, "fps"),
    Case("required_feature_missing", action_feature_removed, "required feature missing (a joint dataset needs", INFO, None, ACTION),
    Case("features_not_object", features_not_object, "has no 'features' object", INFO, None, "features"),
    Case("env_shape_2", env_shape_2, "shape is [2], expected one of [[3], [7]]", INFO, None, ENV),
    Case("shape_not_1d", state_shape_2d, "shape is [9, 1], expected one dimension [width]", INFO, None, STATE),
    Case("dtype_float64", action_dtype_float64, "dtype is 'float64', expected 'float32'", INFO, None, ACTION),
    Case("names_count", tactile_names_count, "has 2 names for shape [1]", INFO, None, TACTILE),
    Case("joint_renamed", joint_renamed, "do not match the 'leonardo' model's joints", INFO, None, STATE),
    Case("robot_type_unknown", robot_type_unknown, "robot_type 'wall_e' is not a built-in model", INFO, None, "robot_type"),
    Case("bad_urdf", bad_robot_urdf, "cannot be read as a URDF", "meta/robot.urdf"),
    Case("tasks_missing", tasks_removed, "missing: lerobot writes it on finalize()", "meta/tasks.parquet"),
    Case("no_data_files", data_files_removed, "holds no chunk-XXX/file-XXX.parquet data file", "data"),
]


def run_cli(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "schemas.validate", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


def problems_of(root: Path) -> list[Problem]:
    with pytest.raises(InvalidDataset) as exc:
        validate_dataset(root)
    assert exc.value.problems, "InvalidDataset raised with no problems"
    return exc.value.problems


def matching(problems: list[Problem], case: Case) -> Problem:
    hits = [p for p in problems if case.message in p.message]
    assert hits, f"no problem message holds {case.message!r}; got {[str(p) for p in problems]}"
    assert len(hits) == 1, [str(p) for p in hits]
    return hits[0]


# ---------------------------------------------------------------- tests


def test_shipped_dataset_is_valid(dataset: Path) -> None:
    info = validate_dataset(dataset)
    assert info["codebase_version"] == "v3.0"
    result = run_cli(dataset)
    assert result.returncode == 0, result.stderr
    assert "valid LeRobot v3.0 demo dataset, 6 demos, leonardo" in result.stdout
    assert "error:" not in result.stderr


def test_rewrite_without_change_keeps_dataset_valid(dataset: Path) -> None:
    """The rewrite helper alone changes nothing the contract sees: same schema, same metadata."""
    before = pq.read_schema(dataset / DATA)
    rewrite_data(dataset, lambda table: set_list_column(table, STATE, list_values(table, STATE)))
    after = pq.read_schema(dataset / DATA)
    assert after.equals(before, check_metadata=True)
    validate_dataset(dataset)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_malformed_dataset_is_rejected(dataset: Path, case: Case) -> None:
    case.mutate(dataset)
    problems = problems_of(dataset)
    assert len(problems) == 1, [str(p) for p in problems]  # the mutation breaks only its own rule
    problem = matching(problems, case)
    assert problem.file == str(dataset / case.file if case.file else dataset)
    assert problem.demo == case.demo
    assert problem.feature == case.feature

    result = run_cli(dataset)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr and "Traceback" not in result.stdout
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert errors, result.stderr
    assert any(case.message in line and str(dataset / case.file) in line for line in errors), errors
    if case.demo is not None:
        assert any(f"demo {case.demo}: " in line for line in errors), errors
    if case.feature is not None:
        assert any(f"feature '{case.feature}'" in line for line in errors), errors


def test_malformed_cases_cover_distinct_rules() -> None:
    assert len(CASES) >= 17
    assert len({c.id for c in CASES}) == len(CASES)
    messages = [c.message for c in CASES]
    assert len(set(messages)) == len(messages)
    # no pinned text is a substring of another rule's: each one identifies its rule
    for a in CASES:
        for b in CASES:
            if a is not b:
                assert a.message not in b.message, (a.id, b.id)


def test_rule_messages_are_distinct(tmp_path: Path) -> None:
    """Run every case and check that each rule's actual message matches only its own pin."""
    seen: dict[str, str] = {}
    for case in CASES:
        root = tmp_path / case.id
        shutil.copytree(SHIPPED_DATASET, root)
        case.mutate(root)
        problem = matching(problems_of(root), case)
        seen[case.id] = problem.message
        others = [c.id for c in CASES if c is not case and c.message in problem.message]
        assert not others, (case.id, others, problem.message)
    assert len(set(seen.values())) == len(seen)


def test_several_header_problems_reported_in_one_run(dataset: Path) -> None:
    fps_zero(dataset)
    action_dtype_float64(dataset)
    robot_type_unknown(dataset)
    tasks_removed(dataset)
    problems = problems_of(dataset)
    wanted = [c for c in CASES if c.id in ("fps_zero", "dtype_float64", "robot_type_unknown", "tasks_missing")]
    for case in wanted:
        matching(problems, case)
    result = run_cli(dataset)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert len([line for line in result.stderr.splitlines() if line.startswith("error: ")]) >= len(wanted)


def test_several_frame_problems_reported_in_one_run(dataset: Path) -> None:
    nan_in_state_demo2(dataset)
    timestamps_backwards_demo1(dataset)
    repeated_timestamp_demo3(dataset)
    env_zeros_demo5(dataset)
    problems = problems_of(dataset)
    wanted = [c for c in CASES if c.id in ("nan_in_state", "timestamps_backwards", "repeated_timestamp", "object_never_tracked")]
    for case in wanted:
        assert matching(problems, case).demo == case.demo
    result = run_cli(dataset)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    for demo in (1, 2, 3, 5):
        assert any(f"demo {demo}: " in line for line in errors), errors


def test_unknown_robot_type_with_own_urdf_passes(dataset: Path) -> None:
    robot_type_unknown(dataset)
    shutil.copy(LEONARDO_URDF, dataset / "meta" / "robot.urdf")
    info = validate_dataset(dataset)
    assert info["robot_type"] == "wall_e"
    result = run_cli(dataset)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
