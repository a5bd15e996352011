"""Stage `ingest`: a demo dataset folder -> demos.parquet (one row per sample).

Reads the LeRobot v3.0 parquet with pyarrow (never `LeRobotDataset`: its import costs seconds),
computes the end effector by forward kinematics (or takes the tracked point of a tracked-point
dataset) and the demo's object point: the median of the tracked object point over the frames
before the hand first comes close to it (tracked, and not yet moved or occluded by the robot).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa

from schemas.artifacts import DEMOS
from schemas.dataset import (
    ACTION,
    EE_POSITION,
    ENVIRONMENT_STATE,
    ROBOT_URDF,
    STATE,
    TACTILE,
    dataset_kind,
    feature_names,
    object_tracked,
    read_frames,
    validate_dataset,
)
from schemas.errors import InvalidDataset, Problem, bad_parameter
from pipelines.io import arrow_of

if TYPE_CHECKING:
    from pipelines.kinematics import RobotModel


@dataclass(frozen=True)
class IngestParams:
    """approach_fraction: the object point is taken from frames before the hand's distance to
    the object first falls below this fraction of its distance at the demo's start (in (0, 1]);
    min_object_frames: fewer usable frames than this falls back to every tracked frame;
    touch: refine the point by touch: where the hand rests on the object (tactile contact while
    the end effector is still, first contact only), its forward kinematics is the contact
    point, far more precise than ~10 Hz vision with up to 0.5 in of noise; touch_agreement: the
    touch point is used only when it lies this close to the vision estimate [m];
    still_fraction: 'still' means slower than this fraction of the demo's peak speed;
    min_touch_frames: the fewest still contact frames that make a touch."""

    approach_fraction: float = 0.25
    min_object_frames: int = 3
    touch: bool = True
    touch_agreement: float = 0.03
    still_fraction: float = 0.05
    min_touch_frames: int = 6

    def __post_init__(self) -> None:
        if not 0.0 < self.approach_fraction <= 1.0:
            raise bad_parameter("ingest", "approach_fraction", self.approach_fraction, "a float in (0, 1]")


@dataclass
class Ingested:
    """The ingest result: the table, and what later stages need to know about the dataset."""

    table: pa.Table
    robot_type: str
    joint_names: list[str]
    fps: float
    kind: str
    object_sources: dict[int, str] = None  # demo -> 'touch' or 'vision': where its object point came from


def robot_for(root: Path, info: dict) -> RobotModel:
    """The robot model of a dataset: its own meta/robot.urdf wins over the built-in one."""
    from pipelines.kinematics import RobotModel  # pinocchio: imported only when ingest runs

    urdf = Path(root) / ROBOT_URDF
    return RobotModel.load(str(info.get("robot_type")), urdf if urdf.is_file() else None)


def unmoved_frames(ee: np.ndarray, env: np.ndarray, tracked: np.ndarray, params: IngestParams) -> np.ndarray:
    """(T,) bool: tracked frames before the hand first comes close to the object (not yet
    moved or occluded by the robot); every tracked frame when too few of those remain."""
    first = np.median(env[tracked, :3][: max(params.min_object_frames, 10)], axis=0)
    distance = np.linalg.norm(ee - first, axis=1)
    near = np.nonzero(distance < params.approach_fraction * distance[0])[0]
    usable = tracked & (np.arange(len(ee)) < (near[0] if len(near) else len(ee)))
    return usable if usable.sum() >= params.min_object_frames else tracked


def object_point(ee: np.ndarray, env: np.ndarray, params: IngestParams) -> np.ndarray:
    """The demo's object point (3,) [m] from the tracked point env (T, >=3) and the hand ee (T, 3)."""
    tracked = object_tracked(env)
    if not tracked.any():
        return np.full(3, np.nan)
    return np.median(env[unmoved_frames(ee, env, tracked, params), :3], axis=0)


def object_orientation(ee: np.ndarray, env: np.ndarray, params: IngestParams) -> np.ndarray:
    """The object's orientation, unit quaternion (4,) (x, y, z, w), from a 7-wide
    environment_state: the sign-aligned mean of the tracked quaternions over the same frames
    as the object point (before the hand comes close); NaN without orientation."""
    if env.shape[1] < 7:
        return np.full(4, np.nan)
    tracked = object_tracked(env) & np.all(np.isfinite(env[:, 3:7]), axis=1)
    if not tracked.any():
        return np.full(4, np.nan)
    q = env[unmoved_frames(ee, env, tracked, params), 3:7]
    q = q * np.where(q @ q[0] < 0, -1.0, 1.0)[:, None]  # q and -q are one rotation
    mean = q.mean(axis=0)
    return mean / np.linalg.norm(mean)


def touch_point(t: np.ndarray, ee: np.ndarray, tactile: np.ndarray, params: IngestParams) -> np.ndarray | None:
    """Where the hand first rests on the object (3,) [m], or None without a clear touch.

    Contact: the tactile signal above its resting level by a quarter of its range (and the
    range clearly above the noise); still: the end effector slower than `still_fraction` of
    its peak speed. The first run of still contact frames gives the median hand position.
    """
    if not np.all(np.isfinite(tactile)) or len(t) < 3:
        return None
    rest = float(np.quantile(tactile, 0.1))
    top = float(np.max(tactile))
    noise = float(np.std(tactile[tactile <= np.quantile(tactile, 0.5)])) + 1.0
    if top - rest < 10.0 * noise:
        return None
    contact = tactile > rest + 0.25 * (top - rest)
    speed = np.linalg.norm(np.gradient(ee, t, axis=0), axis=1)
    speed = np.convolve(np.pad(speed, 4, mode="edge"), np.ones(9) / 9, mode="valid")  # quantised joints: noisy differences
    still = speed < params.still_fraction * float(np.max(speed))
    touching = contact & still
    if touching.sum() < params.min_touch_frames:
        return None
    idx = np.nonzero(touching)[0]
    runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
    first = next((r for r in runs if len(r) >= params.min_touch_frames), None)
    return None if first is None else np.median(ee[first], axis=0)


def ingest(root: Path, params: IngestParams = IngestParams()) -> Ingested:
    """Validate the dataset and build the demos table (schema `schemas.artifacts.DEMOS`)."""
    root = Path(root)
    info = validate_dataset(root)
    kind = dataset_kind(info)
    features = info["features"]
    keys = [k for k in (STATE, ACTION, TACTILE, ENVIRONMENT_STATE, EE_POSITION) if k in features]
    frames = read_frames(root, keys)
    n = len(frames.episode)
    if kind == "joint":
        robot = robot_for(root, info)
        joint_names = robot.joint_names
        q = frames.columns[STATE]
        ee = robot.fk(q)
        if ACTION in frames.columns and feature_names(features[ACTION]) == joint_names:
            action = frames.columns[ACTION]
            cmd_ee = robot.fk(action)
        else:
            action = np.full_like(q, np.nan)
            cmd_ee = np.full((n, 3), np.nan)
    else:
        joint_names, q, action = [], np.empty((n, 0)), np.empty((n, 0))
        ee = frames.columns[EE_POSITION]
        cmd_ee = np.full((n, 3), np.nan)
    tactile = frames.columns[TACTILE].sum(axis=1) if TACTILE in frames.columns else np.full(n, np.nan)
    env = frames.columns.get(ENVIRONMENT_STATE, np.full((n, 3), np.nan))
    obj = np.where(object_tracked(env)[:, None], env[:, :3], np.nan)
    O = np.empty((n, 3))
    Q = np.full((n, 4), np.nan)
    t = np.empty(n)
    sources: dict[int, str] = {}
    for demo in frames.demos():
        rows = frames.episode == demo
        t[rows] = frames.timestamp[rows] - frames.timestamp[rows][0]
        seen = object_point(ee[rows], env[rows], params)
        Q[rows] = object_orientation(ee[rows], env[rows], params)
        touched = touch_point(t[rows], ee[rows], tactile[rows], params) if params.touch else None
        if touched is not None and np.all(np.isfinite(seen)) and np.linalg.norm(touched - seen) <= params.touch_agreement:
            O[rows], sources[demo] = touched, "touch"
        else:
            O[rows], sources[demo] = seen, "vision"
    columns = {"demo": frames.episode.astype(np.int32), "t": t}
    for j, name in enumerate(joint_names):
        columns[name] = q[:, j]
    for j, name in enumerate(joint_names):
        columns[f"action.{name}"] = action[:, j]
    columns["tactile"] = tactile
    for j, axis in enumerate("xyz"):
        columns[f"obj_{axis}"] = obj[:, j]
    for j, axis in enumerate("xyz"):
        columns[f"O_{axis}"] = O[:, j]
    for j, axis in enumerate("xyzw"):
        columns[f"O_q{axis}"] = Q[:, j]
    for j, axis in enumerate("xyz"):
        columns[f"ee_{axis}"] = ee[:, j]
    for j, axis in enumerate("xyz"):
        columns[f"cmd_ee_{axis}"] = cmd_ee[:, j]
    schema = DEMOS.arrow_schema(joint_names)
    table = pa.Table.from_arrays([arrow_of(columns[f.name], f.type) for f in schema], schema=schema)
    if any(np.isnan(O[frames.episode == d]).all() for d in frames.demos()) and kind == "joint":
        missing = [d for d in frames.demos() if np.isnan(O[frames.episode == d]).all()]
        raise InvalidDataset([Problem(str(root), "no object point could be derived", demo=d, feature=ENVIRONMENT_STATE) for d in missing])
    return Ingested(table, str(info.get("robot_type")), joint_names, float(info["fps"]), kind, sources)
