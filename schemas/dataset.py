"""The demo dataset contract (SPEC.md section 1) and its validator.

A dataset is a LeRobot v3.0 folder. Two kinds:

- a *joint* dataset (a robot was teleoperated): `observation.state` and `action` [n_joints]
  (rad, `names` = the robot model's joint names), `observation.environment_state` [3] or [7]
  (object point, m, robot base frame, optionally a unit quaternion x, y, z, qx, qy, qz, qw),
  and `observation.tactile` [n_taxels] (raw counts) where the recording had a touch sensor
  (a motion-capture file has none; the tactile term and the touch point are then off);
- a *tracked-point* dataset (motion capture of a person, no joints): `observation.ee_position`
  [3] (the tracked end effector, m) and optionally `observation.environment_state`.

The object is "not tracked" in a frame where `observation.environment_state` is NaN or all
zeros (trackers write zeros for a dropout). `validate_dataset` collects every violation and
raises once with the list; `read_frames` is the fast pyarrow reader that ingest uses too.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from schemas.errors import InvalidDataset, Problem

CODEBASE_VERSION = "v3.0"
STATE = "observation.state"
ACTION = "action"
TACTILE = "observation.tactile"
ENVIRONMENT_STATE = "observation.environment_state"
EE_POSITION = "observation.ee_position"
GROUND_TRUTH = "meta/ground_truth.parquet"
ROBOT_URDF = "meta/robot.urdf"
MIN_DEMO_DURATION = 1.0  # s
LEROBOT_INDEX_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")

# feature -> allowed shapes (None: any width >= 1, set from the robot or the sensor)
JOINT_FEATURES: dict[str, tuple | None] = {STATE: None, ACTION: None, ENVIRONMENT_STATE: ((3,), (7,))}
TRACKED_POINT_FEATURES: dict[str, tuple | None] = {EE_POSITION: ((3,),)}
OPTIONAL_FEATURES: dict[str, tuple | None] = {ENVIRONMENT_STATE: ((3,), (7,)), TACTILE: None, ACTION: None}


@dataclass
class Frames:
    """Every sample of a dataset as numpy arrays, rows in file order.

    columns: feature name -> (N, width) float array (float64, as read from float32);
    episode, timestamp: (N,) int and float [s] arrays.
    """

    episode: np.ndarray
    timestamp: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def demos(self) -> list[int]:
        return sorted(int(e) for e in np.unique(self.episode))


def feature_names(spec: dict) -> list[str]:
    """The element names of a feature, flattening lerobot's {"motors": [...]} form."""
    names = spec.get("names")
    if isinstance(names, dict):
        flat: list[str] = []
        for v in names.values():
            flat.extend(v)
        return flat
    return list(names) if names else []


def load_info(root: Path) -> dict:
    """meta/info.json as a dict, or InvalidDataset naming the file."""
    path = Path(root) / "meta" / "info.json"
    if not path.is_file():
        raise InvalidDataset(
            Problem(str(path), "missing: a LeRobot v3.0 dataset has meta/info.json (is this a dataset folder?)")
        )
    try:
        info = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InvalidDataset(Problem(str(path), f"is not valid JSON ({exc}); the file is truncated or corrupt")) from None
    if not isinstance(info, dict):
        raise InvalidDataset(Problem(str(path), "must hold a JSON object"))
    return info


def data_files(root: Path) -> list[Path]:
    return sorted((Path(root) / "data").glob("chunk-*/file-*.parquet"))


def read_frames(root: Path, keys: list[str]) -> Frames:
    """Read `keys` (fixed-size-list float features) and the index columns with pyarrow.

    Columns of other features (images, extra state) are never read. Raises InvalidDataset
    naming the file for a corrupt parquet file or a missing column.
    """
    root = Path(root)
    files = data_files(root)
    if not files:
        raise InvalidDataset(Problem(str(root / "data"), "holds no chunk-XXX/file-XXX.parquet data file"))
    episodes, times = [], []
    parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    for f in files:
        try:
            parquet = pq.ParquetFile(f)  # not pq.read_table: that imports pyarrow.dataset and pandas
            schema_names = parquet.schema_arrow.names
            wanted = ["episode_index", "timestamp"] + [k for k in keys if k in schema_names]
            table = parquet.read(columns=wanted)
        except (pa.ArrowException, OSError) as exc:
            raise InvalidDataset(Problem(str(f), f"cannot be read as parquet ({exc})")) from None
        missing = [k for k in ["episode_index", "timestamp", *keys] if k not in table.column_names]
        if missing:
            raise InvalidDataset([Problem(str(f), "column missing from the data file", feature=k) for k in missing])
        episodes.append(numpy_of(table.column("episode_index")).astype(np.int64))
        times.append(numpy_of(table.column("timestamp")).astype(float))
        for k in keys:
            parts[k].append(_matrix(table.column(k), f, k))
    return Frames(
        episode=np.concatenate(episodes).astype(np.int64),
        timestamp=np.concatenate(times),
        columns={k: np.concatenate(v) for k, v in parts.items()},
    )


_NUMPY_OF_ARROW = {
    pa.float32(): np.float32,
    pa.float64(): np.float64,
    pa.int64(): np.int64,
    pa.int32(): np.int32,
    pa.int16(): np.int16,
    pa.int8(): np.int8,
}


def numpy_of(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """A primitive arrow column as a numpy array, straight from its buffer.

    pyarrow's own `to_numpy` imports pandas (a second of start-up); this does not. Nulls
    become NaN (floats only).
    """
    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    dtype = _NUMPY_OF_ARROW.get(arr.type)
    if dtype is None:
        raise TypeError(f"no numpy view for arrow type {arr.type}")
    out = np.frombuffer(arr.buffers()[1], dtype=dtype, count=len(arr), offset=arr.offset * np.dtype(dtype).itemsize)
    if arr.null_count:
        valid = np.unpackbits(np.frombuffer(arr.buffers()[0], np.uint8), bitorder="little")[arr.offset : arr.offset + len(arr)]
        out = np.where(valid.astype(bool), out, np.nan)
    return out


def _matrix(column: pa.ChunkedArray, file: Path, key: str) -> np.ndarray:
    """A fixed-size-list (or list) column as an (N, width) float64 array."""
    arr = column.combine_chunks()
    if pa.types.is_fixed_size_list(arr.type) and arr.type.value_type in _NUMPY_OF_ARROW:
        return numpy_of(arr.flatten()).astype(float).reshape(-1, arr.type.list_size)
    if (pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type)) and arr.type.value_type in _NUMPY_OF_ARROW:
        return numpy_of(arr.flatten()).astype(float).reshape(len(arr), -1)
    if arr.type in _NUMPY_OF_ARROW:
        return numpy_of(arr).astype(float)[:, None]
    raise InvalidDataset(Problem(str(file), f"has type {arr.type}, expected a list of float32", feature=key))


def parquet_value_type(file: Path, key: str) -> pa.DataType | None:
    schema = pq.read_schema(file)
    if key not in schema.names:
        return None
    t = schema.field(key).type
    return t.value_type if pa.types.is_list(t) or pa.types.is_fixed_size_list(t) or pa.types.is_large_list(t) else t


def dataset_kind(info: dict) -> str:
    """'joint' or 'tracked_point', from the declared features."""
    features = info.get("features", {})
    return "tracked_point" if EE_POSITION in features and STATE not in features else "joint"


def object_tracked(env: np.ndarray) -> np.ndarray:
    """(T,) bool: frames where the object point is tracked (finite and not all zeros)."""
    xyz = env[:, :3]
    return np.all(np.isfinite(xyz), axis=1) & np.any(xyz != 0.0, axis=1)


def validate_dataset(root: Path) -> dict:
    """Check the dataset folder against the contract; return info.json, or raise InvalidDataset.

    Every violation found is reported at once, each naming the file, the demo (episode index)
    and the feature.
    """
    root = Path(root)
    if not root.is_dir():
        raise InvalidDataset(Problem(str(root), "is not a folder (give the dataset folder, e.g. datasets/leonardo_button_press)"))
    info = load_info(root)
    info_path = str(root / "meta" / "info.json")
    version = info.get("codebase_version")
    if version != CODEBASE_VERSION:
        raise InvalidDataset(
            Problem(
                info_path,
                f"codebase_version is {version!r}, expected '{CODEBASE_VERSION}'; convert it with lerobot's "
                "converter: python -m lerobot.scripts.convert_dataset_v21_to_v30 --repo-id=... --root=...",
                feature="codebase_version",
            )
        )
    problems: list[Problem] = []
    fps = info.get("fps")
    if not isinstance(fps, (int, float)) or isinstance(fps, bool) or not math.isfinite(fps) or fps <= 0:
        problems.append(Problem(info_path, f"fps must be a positive number of frames per second, got {fps!r}", feature="fps"))
    for meta in ("meta/tasks.parquet", "meta/episodes"):
        if not (root / meta).exists():
            problems.append(Problem(str(root / meta), "missing: lerobot writes it on finalize(); the dataset is incomplete"))
    features = info.get("features")
    if not isinstance(features, dict):
        raise InvalidDataset(problems + [Problem(info_path, "has no 'features' object", feature="features")])
    kind = dataset_kind(info)
    required = JOINT_FEATURES if kind == "joint" else TRACKED_POINT_FEATURES
    declared: list[str] = []
    for key, shapes in {**OPTIONAL_FEATURES, **required}.items():
        spec = features.get(key)
        if spec is None:
            if key in required:
                problems.append(Problem(info_path, f"required feature missing (a {kind} dataset needs {sorted(required)})", feature=key))
            continue
        problems += _check_spec(info_path, key, spec, shapes)
        declared.append(key)
    if kind == "joint" and STATE in features:
        problems += _check_robot(root, info, features[STATE])
    files = data_files(root)
    if not files:
        problems.append(Problem(str(root / "data"), "holds no chunk-XXX/file-XXX.parquet data file"))
        raise InvalidDataset(problems)
    for f in files:
        try:
            pq.read_schema(f)
        except (pa.ArrowException, OSError) as exc:
            problems.append(Problem(str(f), f"cannot be read as parquet ({exc})"))
    if problems:
        raise InvalidDataset(problems)
    for key in declared:
        value_type = parquet_value_type(files[0], key)
        if value_type is not None and value_type != pa.float32():
            problems.append(Problem(str(files[0]), f"values are {value_type}, expected float32", feature=key))
    if problems:
        raise InvalidDataset(problems)
    frames = read_frames(root, declared)
    for key in declared:
        width = frames.columns[key].shape[1]
        if [width] != list(features[key]["shape"]):
            where = str(files[0]) if len(files) == 1 else str(root / "data")
            problems.append(Problem(where, f"holds {width} values a frame, info.json declares shape {list(features[key]['shape'])}", feature=key))
    problems += _check_frames(root, files, frames, kind)
    if problems:
        raise InvalidDataset(problems)
    return info


def _check_spec(info_path: str, key: str, spec: dict, shapes: tuple | None) -> list[Problem]:
    out = []
    if spec.get("dtype") != "float32":
        out.append(Problem(info_path, f"dtype is {spec.get('dtype')!r}, expected 'float32'", feature=key))
    shape = tuple(spec.get("shape") or ())
    if len(shape) != 1 or shape[0] < 1:
        out.append(Problem(info_path, f"shape is {list(shape)}, expected one dimension [width]", feature=key))
    elif shapes is not None and shape not in shapes:
        out.append(Problem(info_path, f"shape is {list(shape)}, expected one of {[list(s) for s in shapes]}", feature=key))
    names = feature_names(spec)
    if names and len(shape) == 1 and len(names) != shape[0]:
        out.append(Problem(info_path, f"has {len(names)} names for shape {list(shape)}", feature=key))
    return out


def _check_robot(root: Path, info: dict, state_spec: dict) -> list[Problem]:
    from pipelines.kinematics import RobotModel
    from schemas.robot_models import BUILTIN_ROBOT_TYPES

    info_path = str(root / "meta" / "info.json")
    robot_type = info.get("robot_type")
    urdf = root / ROBOT_URDF
    if robot_type not in BUILTIN_ROBOT_TYPES and not urdf.is_file():
        return [
            Problem(
                info_path,
                f"robot_type {robot_type!r} is not a built-in model {list(BUILTIN_ROBOT_TYPES)} and there is no "
                f"{ROBOT_URDF}; add the robot's URDF there",
                feature="robot_type",
            )
        ]
    try:
        robot = RobotModel.load(str(robot_type), urdf if urdf.is_file() else None)
    except InvalidDataset as exc:
        return exc.problems
    names = feature_names(state_spec)
    if names != robot.joint_names:
        return [
            Problem(
                info_path,
                f"joint names {names} do not match the {robot_type!r} model's joints {robot.joint_names} "
                "(same names, same order)",
                feature=STATE,
            )
        ]
    return []


def _check_frames(root: Path, files: list[Path], frames: Frames, kind: str) -> list[Problem]:
    out = []
    where = str(files[0]) if len(files) == 1 else str(root / "data")
    for demo in frames.demos():
        rows = frames.episode == demo
        t = frames.timestamp[rows]
        dt = np.diff(t)
        if np.any(dt < 0):
            k = int(np.argmax(dt < 0))
            out.append(Problem(where, f"timestamps run backwards at frame {k + 1} ({t[k]:.4f} s then {t[k + 1]:.4f} s)", demo, "timestamp"))
        if np.any(dt == 0):
            k = int(np.argmax(dt == 0))
            out.append(Problem(where, f"{int(np.sum(dt == 0))} repeated timestamps, first at frame {k + 1} ({t[k]:.4f} s)", demo, "timestamp"))
        duration = float(t[-1] - t[0]) if len(t) else 0.0
        if duration < MIN_DEMO_DURATION:
            out.append(Problem(where, f"lasts {duration:.3f} s, shorter than {MIN_DEMO_DURATION} s", demo, "timestamp"))
        for key in (STATE, ACTION, EE_POSITION):
            if key in frames.columns:
                bad = ~np.isfinite(frames.columns[key][rows])
                if bad.any():
                    first = int(np.argmax(bad.any(axis=1)))
                    out.append(Problem(where, f"{int(bad.any(axis=1).sum())} frames hold NaN or Inf, first at t = {t[first]:.3f} s", demo, key))
        if ENVIRONMENT_STATE in frames.columns and not object_tracked(frames.columns[ENVIRONMENT_STATE][rows]).any():
            out.append(Problem(where, "the object is never tracked (every frame NaN or zeros)", demo, ENVIRONMENT_STATE))
    return out
