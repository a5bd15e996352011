"""python -m pipelines.import_tracked KEYPOINTS_OR_FOLDER --out DIR: tracked 2-D points -> a
LeRobot v3.0 *tracked-point* demo dataset at a fixed rate.

The input is a table with one row per camera frame (e.g. OpenPose keypoints of the
reach-to-grasp recordings): `movement`, `participant`, `object_size`, `Time` [s], and for
each keypoint `<kp>.x`, `<kp>.y` [image pixels] and `<kp>.prob` [0..1]. x, y and prob are 0
where tracking failed. Per movement the importer

1. drops rows whose `Time` is not finite, sorts the rows by time (stable) and counts the
   backward steps of the raw order (non-monotonic timestamps);
2. marks a sample of the point a *dropout* when its confidence is below `min_prob`, its x and
   y are both 0, or either is not finite, and drops it;
3. averages the remaining samples that share a timestamp (and counts every row whose
   timestamp repeats an earlier row's);
4. splits the tracked samples wherever two consecutive ones lie more than `max_gap` apart
   (a dropout run or a hole in the timestamps) and keeps the *longest* such clean stretch:
   a gap longer than `max_gap` is never interpolated across. The movement is rejected when
   that stretch lasts less than `min_duration`; otherwise the rest is trimmed (reported);
5. resamples the stretch onto the grid t_start + k / fps with PCHIP
   (`scipy.interpolate.PchipInterpolator`), which also bridges the dropouts (gaps <= max_gap)
   inside the stretch without overshoot;
6. converts pixels to metres with the movement's scale `upper_arm_length / median
   |RShoulder - RElbow|` [m/px]. This is an approximation: the upper arm is foreshortened in
   the image when it points towards the camera, so distances come out somewhat too large,
   and the image plane is not calibrated. Image y points down; it is flipped so +y is up.
   The origin is the image's top-left corner, z = 0 (the image plane).

Episode k of the dataset is the k-th accepted movement in sorted movement-id order; frame 0 of
an episode is at `Time = time_offset_s` of the source (in `meta/adverbs.parquet` and
`meta/import_report.parquet`), so source-time labels map to episode time by subtracting it.
Labels (labels.parquet) are never read here: they are for evaluation only.

Bad input (missing file, missing column, non-numeric column) stops with one clear line per
problem naming the file and the column, and exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.interpolate import PchipInterpolator

from schemas.dataset import EE_POSITION
from schemas.errors import InvalidInput, InvalidParameter, Problem, bad_parameter, run_cli

ROBOT_TYPE = "human"
KEYPOINTS_FILE = "keypoints.parquet"
ADVERBS = "meta/adverbs.parquet"
IMPORT_REPORT = "meta/import_report.parquet"
OBJECT_SIZE_M = {"S": 0.025, "M": 0.055, "L": 0.075}  # cube edge [m]
SCALE_FROM = ("RShoulder", "RElbow")  # the upper arm, for the pixel -> metre scale
ID_COLUMNS = ("movement", "participant", "object_size")
TIME_COLUMN = "Time"

# rejection reasons (the summary counts movements by these)
REASON_NO_POINT = "the point is never tracked"
REASON_SHORT = "longest clean stretch shorter than min_duration"
REASON_NO_SCALE = "shoulder and elbow never tracked together (no pixel scale)"


@dataclass(frozen=True)
class TrackedImportParams:
    """Parameters of the importer.

    fps: output rate [Hz] (integer: LeRobot stores an integer fps).
    point: the keypoint that becomes the end effector (`observation.ee_position`).
    max_gap: [s] the longest interval between two tracked samples that is bridged by
        interpolation. Longer gaps (dropout runs or timestamp holes) split the movement; the
        longest clean stretch is kept, the rest trimmed.
    min_duration: [s] a movement whose longest clean stretch is shorter is rejected.
    min_prob: a sample with confidence below this counts as a dropout (as do x = y = 0).
    upper_arm_length: [m] the assumed RShoulder-RElbow length that sets the pixel scale.
    """

    fps: int = 30
    point: str = "RWrist"
    max_gap: float = 0.25
    min_duration: float = 1.0
    min_prob: float = 0.1
    upper_arm_length: float = 0.30

    def __post_init__(self) -> None:
        def bad(name: str, want: str) -> InvalidParameter:
            return bad_parameter("import_tracked", name, getattr(self, name), want)

        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or self.fps <= 0:
            raise bad("fps", "a positive integer [Hz]")
        if not isinstance(self.point, str) or not self.point:
            raise bad("point", "a keypoint name, e.g. 'RWrist'")
        for name in ("max_gap", "min_duration", "upper_arm_length"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise bad(name, "a positive number")
        if isinstance(self.min_prob, bool) or not isinstance(self.min_prob, (int, float)) or not 0.0 <= self.min_prob <= 1.0:
            raise bad("min_prob", "a number in [0, 1]")


@dataclass
class MovementReport:
    """What happened to one movement. Times are in the source's time base [s]."""

    movement: str
    participant: str = ""
    object_size: str = ""
    n_raw_frames: int = 0  # rows of the movement in the table
    n_bad_timestamps: int = 0  # rows with a non-finite Time (dropped)
    n_nonmonotonic: int = 0  # backward steps of Time in the raw row order (fixed by sorting)
    n_repeated_timestamps: int = 0  # rows whose Time repeats an earlier row's (averaged)
    n_dropouts: int = 0  # samples of the point that are dropouts (dropped)
    n_bridged_gaps: int = 0  # intervals inside the kept stretch that held dropouts (interpolated)
    n_bridged_dropouts: int = 0  # dropout samples inside those intervals
    longest_gap_s: float = 0.0  # longest interval between tracked samples, whole movement
    trimmed: bool = False  # the kept stretch is shorter than the tracked span
    time_offset_s: float = math.nan  # Time of the episode's frame 0
    duration_s: float = 0.0  # duration of the episode written
    n_frames: int = 0  # frames written
    m_per_px: float = math.nan  # pixel scale
    accepted: bool = False
    reason: str = ""  # why rejected ("" when accepted)
    episode_index: int = -1  # in the dataset (-1 when rejected)


@dataclass
class CleanTrack:
    """One movement's point after cleaning: unique, sorted times, tracked samples only."""

    t: np.ndarray  # (n,) [s]
    xy: np.ndarray  # (n, 2) [px]
    dropout_t: np.ndarray  # (m,) times of the dropout samples [s]


@dataclass
class ImportReport:
    """The importer's result: the dataset folder and one record per movement."""

    root: Path
    records: list[MovementReport] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def accepted(self) -> list[MovementReport]:
        return [r for r in self.records if r.accepted]

    @property
    def rejected(self) -> list[MovementReport]:
        return [r for r in self.records if not r.accepted]

    def rejected_by_reason(self) -> dict[str, int]:
        return dict(sorted(Counter(r.reason for r in self.rejected).items()))

    def summary(self) -> str:
        acc = self.accepted
        lines = [
            f"imported {len(acc)} of {len(self.records)} movements "
            f"({sum(r.n_frames for r in acc)} frames) in {self.wall_s:.1f} s -> {self.root}/",
            f"  repeated timestamps averaged: {sum(r.n_repeated_timestamps for r in self.records)}",
            f"  non-monotonic timestamps sorted: {sum(r.n_nonmonotonic for r in self.records)}"
            f" (non-finite dropped: {sum(r.n_bad_timestamps for r in self.records)})",
            f"  dropouts: {sum(r.n_dropouts for r in self.records)}; bridged in imported movements: "
            f"{sum(r.n_bridged_gaps for r in acc)} gaps ({sum(r.n_bridged_dropouts for r in acc)} samples)",
            f"  trimmed to the longest clean stretch (gap > max_gap): {sum(r.trimmed for r in acc)}",
            f"  rejected: {len(self.rejected)}",
        ]
        lines += [f"    {n}: {reason}" for reason, n in self.rejected_by_reason().items()]
        return "\n".join(lines)


# ---------------------------------------------------------------- pure functions


def dropout_mask(xy: np.ndarray, prob: np.ndarray, min_prob: float) -> np.ndarray:
    """(N,) bool: samples that are dropouts (low confidence, x = y = 0, or not finite)."""
    xy = np.asarray(xy, dtype=float)
    prob = np.asarray(prob, dtype=float)
    finite = np.all(np.isfinite(xy), axis=1) & np.isfinite(prob)
    zero = np.all(xy == 0.0, axis=1)
    return ~finite | zero | ~(prob >= min_prob)


def clean_movement(t: np.ndarray, xy: np.ndarray, prob: np.ndarray, params: TrackedImportParams, report: MovementReport) -> CleanTrack:
    """Sort, drop dropouts and average repeated timestamps of one movement's point.

    t: (N,) [s] in the raw row order; xy: (N, 2) [px]; prob: (N,). Fills the counts of
    `report` (n_raw_frames, n_bad_timestamps, n_nonmonotonic, n_repeated_timestamps,
    n_dropouts) and returns the tracked samples at unique, increasing times.
    """
    t = np.asarray(t, dtype=float)
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    prob = np.asarray(prob, dtype=float)
    report.n_raw_frames = len(t)
    good_t = np.isfinite(t)
    report.n_bad_timestamps = int((~good_t).sum())
    t, xy, prob = t[good_t], xy[good_t], prob[good_t]
    report.n_nonmonotonic = int(np.sum(np.diff(t) < 0))
    order = np.argsort(t, kind="stable")
    t, xy, prob = t[order], xy[order], prob[order]
    report.n_repeated_timestamps = int(len(t) - len(np.unique(t)))
    drop = dropout_mask(xy, prob, params.min_prob)
    report.n_dropouts = int(drop.sum())
    tv, xyv = t[~drop], xy[~drop]
    ut, inverse, counts = np.unique(tv, return_inverse=True, return_counts=True)
    mean = np.zeros((len(ut), 2))
    np.add.at(mean, inverse, xyv)
    mean /= np.maximum(counts, 1)[:, None]
    return CleanTrack(t=ut, xy=mean, dropout_t=t[drop])


def longest_stretch(t: np.ndarray, max_gap: float) -> tuple[int, int]:
    """[start, stop) indices of the longest run of `t` (sorted) with no step > max_gap.

    Ties go to the earliest run. Empty input gives (0, 0).
    """
    if len(t) == 0:
        return 0, 0
    breaks = np.nonzero(np.diff(t) > max_gap)[0] + 1
    starts = np.concatenate([[0], breaks])
    stops = np.concatenate([breaks, [len(t)]])
    durations = t[stops - 1] - t[starts]
    k = int(np.argmax(durations))
    return int(starts[k]), int(stops[k])


def resample(t: np.ndarray, values: np.ndarray, fps: int) -> tuple[np.ndarray, np.ndarray]:
    """PCHIP through (t, values) on the grid t[0] + k / fps, k = 0.. while <= t[-1].

    Returns (grid times (T,), values (T, w)). Needs >= 2 samples at increasing times.
    """
    n = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    grid = t[0] + np.arange(n) / fps
    grid[-1] = min(grid[-1], t[-1])  # guard against rounding past the last sample
    return grid, PchipInterpolator(t, values, axis=0, extrapolate=False)(grid)


def pixel_scale(shoulder_xy: np.ndarray, shoulder_prob: np.ndarray, elbow_xy: np.ndarray, elbow_prob: np.ndarray, params: TrackedImportParams) -> float:
    """[m/px]: upper_arm_length / median shoulder-elbow pixel distance (NaN if never tracked)."""
    both = ~dropout_mask(shoulder_xy, shoulder_prob, params.min_prob) & ~dropout_mask(elbow_xy, elbow_prob, params.min_prob)
    if not both.any():
        return math.nan
    d = np.linalg.norm(np.asarray(shoulder_xy, float)[both] - np.asarray(elbow_xy, float)[both], axis=1)
    d = float(np.median(d))
    return params.upper_arm_length / d if d > 0 else math.nan


def pixels_to_metres(xy: np.ndarray, m_per_px: float) -> np.ndarray:
    """(T, 2) image pixels -> (T, 3) [m]: x right, y up (image y flipped), z = 0."""
    out = np.zeros((len(xy), 3))
    out[:, 0] = xy[:, 0] * m_per_px
    out[:, 1] = -xy[:, 1] * m_per_px
    return out


def process_movement(
    movement: str,
    t: np.ndarray,
    point_xy: np.ndarray,
    point_prob: np.ndarray,
    m_per_px: float,
    params: TrackedImportParams,
    participant: str = "",
    object_size: str = "",
) -> tuple[np.ndarray | None, MovementReport]:
    """Clean, trim and resample one movement: ((T, 3) float32 ee position [m] or None, report)."""
    report = MovementReport(movement=movement, participant=participant, object_size=object_size, m_per_px=m_per_px)
    track = clean_movement(t, point_xy, point_prob, params, report)
    if len(track.t) >= 2:
        report.longest_gap_s = float(np.max(np.diff(track.t)))
    if len(track.t) < 2:
        report.reason = REASON_NO_POINT
        return None, report
    a, b = longest_stretch(track.t, params.max_gap)
    ts, xys = track.t[a:b], track.xy[a:b]
    report.trimmed = bool(a > 0 or b < len(track.t))
    duration = float(ts[-1] - ts[0]) if len(ts) else 0.0
    if len(ts) < 2 or duration + 1e-9 < params.min_duration:
        report.reason = REASON_SHORT
        report.duration_s = duration
        return None, report
    # dropouts strictly inside an interval of the kept stretch are bridged by the interpolation
    inside = track.dropout_t[(track.dropout_t > ts[0]) & (track.dropout_t < ts[-1])]
    k = np.searchsorted(ts, inside, side="left")
    bridged = inside[ts[k] != inside]  # a dropout sharing its time with a tracked sample leaves no gap
    report.n_bridged_dropouts = int(len(bridged))
    report.n_bridged_gaps = int(len(np.unique(np.searchsorted(ts, bridged, side="left"))))
    if not math.isfinite(m_per_px):
        report.reason = REASON_NO_SCALE
        return None, report
    grid, xy = resample(ts, xys, params.fps)
    report.time_offset_s = float(grid[0])
    report.n_frames = len(grid)
    report.duration_s = (len(grid) - 1) / params.fps
    if report.duration_s + 1e-9 < params.min_duration:
        report.reason = REASON_SHORT
        return None, report
    report.accepted = True
    return pixels_to_metres(xy, m_per_px).astype(np.float32), report


# ---------------------------------------------------------------- I/O


def keypoints_file(path: Path) -> Path:
    """The keypoints table: `path` itself, or `path/keypoints.parquet` for a folder."""
    path = Path(path)
    return path / KEYPOINTS_FILE if path.is_dir() else path


def required_columns(params: TrackedImportParams) -> list[str]:
    cols = [*ID_COLUMNS, TIME_COLUMN]
    for kp in dict.fromkeys([params.point, *SCALE_FROM]):
        cols += [f"{kp}.x", f"{kp}.y", f"{kp}.prob"]
    return cols


def read_keypoints(path: Path, params: TrackedImportParams) -> dict[str, np.ndarray]:
    """The columns the importer needs, as numpy arrays (strings for the id columns).

    Raises InvalidInput naming the file (and the column) for a missing or unreadable file, a
    missing column, or a non-numeric value column.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(Problem(str(path), f"no such file (give the {KEYPOINTS_FILE} table or the folder holding it)"))
    try:
        parquet = pq.ParquetFile(path)
        names = parquet.schema_arrow.names
    except (pa.ArrowException, OSError) as exc:
        raise InvalidInput(Problem(str(path), f"cannot be read as parquet ({exc})")) from None
    wanted = required_columns(params)
    missing = [c for c in wanted if c not in names]
    if missing:
        raise InvalidInput([Problem(str(path), "column missing from the keypoints table", feature=c) for c in missing])
    try:
        table = parquet.read(columns=wanted)
    except (pa.ArrowException, OSError) as exc:
        raise InvalidInput(Problem(str(path), f"cannot be read as parquet ({exc})")) from None
    out: dict[str, np.ndarray] = {}
    problems = []
    for c in wanted:
        col = table.column(c)
        if c in ID_COLUMNS:
            out[c] = np.asarray(col.cast(pa.string()).to_pylist(), dtype=object)
        elif pa.types.is_integer(col.type) or pa.types.is_floating(col.type):
            out[c] = np.asarray(col.cast(pa.float64()).fill_null(math.nan).to_numpy(zero_copy_only=False), dtype=float)
        else:
            problems.append(Problem(str(path), f"has type {col.type}, expected numbers", feature=c))
    if problems:
        raise InvalidInput(problems)
    if any(v is None for v in out["movement"]):
        raise InvalidInput(Problem(str(path), "has rows with no movement id", feature="movement"))
    return out


def task_of(object_size: str) -> str:
    return f"reach and grasp the {object_size} cube"


def import_tracked(
    keypoints_path: Path,
    out_root: Path,
    params: TrackedImportParams = TrackedImportParams(),
    participants: Iterable[str] | None = None,
    object_sizes: Iterable[str] | None = None,
) -> ImportReport:
    """Import the keypoints table at `keypoints_path` (file or folder) into a tracked-point
    dataset at `out_root` (replaced when it exists), with meta/adverbs.parquet and
    meta/import_report.parquet. `participants` / `object_sizes` keep only those movements.

    Written into a sibling folder and renamed when complete: a failed run leaves no
    half-written dataset.
    """
    from schemas.dataset_io import DemoArrays, write_dataset

    t0 = time.perf_counter()
    src = keypoints_file(keypoints_path)
    cols = read_keypoints(src, params)
    keep = np.ones(len(cols["movement"]), dtype=bool)
    if participants is not None:
        keep &= np.isin(cols["participant"], list(participants))
    if object_sizes is not None:
        keep &= np.isin(cols["object_size"], list(object_sizes))
    movements, inverse = np.unique(cols["movement"][keep].astype(str), return_inverse=True)
    rows_of = np.nonzero(keep)[0]
    records: list[MovementReport] = []
    demos: list[DemoArrays] = []
    p = params.point

    def xy(kp: str, rows: np.ndarray) -> np.ndarray:
        return np.stack([cols[f"{kp}.x"][rows], cols[f"{kp}.y"][rows]], axis=1)

    for i, movement in enumerate(movements):
        rows = rows_of[inverse == i]  # file order
        sh, el = SCALE_FROM
        scale = pixel_scale(xy(sh, rows), cols[f"{sh}.prob"][rows], xy(el, rows), cols[f"{el}.prob"][rows], params)
        participant, size = str(cols["participant"][rows[0]]), str(cols["object_size"][rows[0]])
        ee, rec = process_movement(
            str(movement), cols[TIME_COLUMN][rows], xy(p, rows), cols[f"{p}.prob"][rows], scale, params, participant, size
        )
        if ee is not None:
            rec.episode_index = len(demos)
            demos.append(DemoArrays(features={EE_POSITION: ee}, task=task_of(size)))
        records.append(rec)
    out_root = Path(out_root)
    report = ImportReport(root=out_root, records=records)
    if not demos:
        raise InvalidInput(
            Problem(str(src), f"no movement could be imported ({len(records)} selected; rejected: {report.rejected_by_reason()})")
        )
    accepted = report.accepted
    adverbs = {
        "episode_index": pa.array([r.episode_index for r in accepted], pa.int64()),
        "movement": pa.array([r.movement for r in accepted], pa.string()),
        "participant": pa.array([r.participant for r in accepted], pa.string()),
        "object_size": pa.array([r.object_size for r in accepted], pa.string()),
        "object_size_m": pa.array([OBJECT_SIZE_M.get(r.object_size, math.nan) for r in accepted], pa.float64()),
        "time_offset_s": pa.array([r.time_offset_s for r in accepted], pa.float64()),
    }
    out_root.parent.mkdir(parents=True, exist_ok=True)
    meta = {ADVERBS: pa.table(adverbs), IMPORT_REPORT: report_table(records)}
    write_dataset(out_root, f"local/{out_root.name}", params.fps, ROBOT_TYPE, {EE_POSITION: ["x", "y", "z"]}, demos, meta)
    report.wall_s = time.perf_counter() - t0
    return report


def report_table(records: list[MovementReport]) -> pa.Table:
    """The per-movement report as an arrow table (one column per MovementReport field)."""
    return pa.Table.from_pylist([asdict(r) for r in records], schema=_REPORT_SCHEMA)


_ARROW_OF = {int: pa.int64(), float: pa.float64(), bool: pa.bool_(), str: pa.string()}
_REPORT_SCHEMA = pa.schema([(f.name, _ARROW_OF[{"int": int, "float": float, "bool": bool, "str": str}[f.type]]) for f in fields(MovementReport)])


# ---------------------------------------------------------------- CLI


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.import_tracked", description=__doc__.split("\n\n")[0])
    d = TrackedImportParams()
    parser.add_argument("keypoints", type=Path, help=f"the keypoints table, or a folder holding {KEYPOINTS_FILE}")
    parser.add_argument("--out", type=Path, required=True, help="dataset folder to write (replaced)")
    parser.add_argument("--fps", type=int, default=d.fps, help=f"output rate [Hz] (default {d.fps})")
    parser.add_argument("--point", default=d.point, help=f"keypoint that becomes the end effector (default {d.point})")
    parser.add_argument("--max-gap", type=float, default=d.max_gap, help=f"longest gap bridged [s] (default {d.max_gap})")
    parser.add_argument("--min-duration", type=float, default=d.min_duration, help=f"[s] (default {d.min_duration})")
    parser.add_argument("--min-prob", type=float, default=d.min_prob, help=f"dropout confidence (default {d.min_prob})")
    parser.add_argument("--upper-arm-length", type=float, default=d.upper_arm_length, help=f"[m] (default {d.upper_arm_length})")
    parser.add_argument("--participant", action="append", default=None, help="keep only this participant (repeatable)")
    parser.add_argument("--size", action="append", default=None, help="keep only this object size (repeatable)")
    args = parser.parse_args(argv)

    def action() -> int:
        params = TrackedImportParams(
            fps=args.fps,
            point=args.point,
            max_gap=args.max_gap,
            min_duration=args.min_duration,
            min_prob=args.min_prob,
            upper_arm_length=args.upper_arm_length,
        )
        report = import_tracked(args.keypoints, args.out, params, args.participant, args.size)
        print(report.summary())
        return 0

    return run_cli(action, str(args.out))

if __name__ == "__main__":
    sys.exit(main())
