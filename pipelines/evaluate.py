"""Evaluation: the figures of SPEC section 8 that the time analysis produces.

The only module (with the tests and benchmarks) that reads `meta/ground_truth.parquet`.
With ground truth: candidate and chosen marker precision / recall / F1 at +-50 ms. Without:
the correlations of the demos before and after alignment, and the canonical motion's peak
speed against the demos' peaks.

Correlation signal: per demo, the hand's excursion, the distance of the end effector from its
start position. It is blind to the direction of travel, so demos whose object points lie in
different directions compare (a per-axis correlation of positions or velocities is negative
for two reaches that go opposite ways, however well aligned), and it reads near 1 when the
timing is right: with the generator's true markers 0.986-0.996 on every shipped dataset, and a
free time warp (DTW) reaches 0.998 or more.

The distance to the object point is reported beside it (`object_distance`), not in the
figure: its shape depends on where the object lies, not only on timing. On leonardo_swat the
retract passes the object at 0.6-2 cm depending on the demo, so even the true markers give
0.83 and no time warp at all, DTW included, gives more than 0.91 (tests/test_time_analysis.py
measures both).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipelines.align import SPEED_KNOTS, resample
from pipelines.metrics import MarkerScore, mean_pairwise_correlation, score_markers
from schemas.dataset import GROUND_TRUTH

TOLERANCE = 0.05  # s


def truth_markers(dataset: Path) -> dict | None:
    """(demo, 'begin'|'end') -> true times [s], or None for a dataset without ground truth."""
    path = Path(dataset) / GROUND_TRUTH
    if not path.is_file():
        return None
    gt = pq.read_table(path).to_pandas()
    out = {}
    for demo, g in gt.groupby("demo"):
        out[(int(demo), "begin")] = g.begin_t.to_numpy()
        out[(int(demo), "end")] = g.end_t.to_numpy()
    return out


def found_candidates(artifacts: Path) -> dict:
    c = pq.read_table(Path(artifacts) / "candidates.parquet").to_pandas()
    return {(int(d), k): g.t.to_numpy() for (d, k), g in c.groupby(["demo", "kind"])}


def found_markers(artifacts: Path) -> dict:
    m = pq.read_table(Path(artifacts) / "markers.parquet").to_pandas()
    out = {}
    for d, g in m.groupby("demo"):
        out[(int(d), "begin")] = g.begin_t.to_numpy()
        out[(int(d), "end")] = g.end_t.to_numpy()
    return out


def excursion(ee: np.ndarray) -> np.ndarray:
    """(T, 1): the hand's excursion, its distance from the start position [m]."""
    return np.linalg.norm(ee - ee[0], axis=1)[:, None]


def object_distance(ee: np.ndarray, O: np.ndarray) -> np.ndarray:
    """(T, 1): the distance of the hand to the object point [m]; None without an object point."""
    return np.linalg.norm(ee - O, axis=1)[:, None] if np.all(np.isfinite(O)) else None


def peak_speed(t: np.ndarray, x: np.ndarray) -> float:
    """Peak speed [m/s] of a path x (T, 3) sampled at t [s], by one estimator for every path
    (finite differences smoothed by the least-squares spline the canonical speed uses, knots every
    SPEED_KNOTS = 0.2 s)."""
    from pipelines.derivatives import velocities

    return float(np.max(np.linalg.norm(velocities(t, x, SPEED_KNOTS), axis=1)))


@dataclass
class TimeFigures:
    candidates: MarkerScore | None
    chosen: MarkerScore | None
    correlation_before: float  # the excursion, resampled uniformly to the mean length
    correlation_after: float  # the excursion, aligned
    object_distance_before: float  # NaN without object points
    object_distance_after: float
    peak_speed_canonical: float  # m/s
    peak_speed_demos_mean: float  # m/s


def time_figures(artifacts: Path, dataset: Path, grid_dt: float = 0.01) -> TimeFigures:
    artifacts = Path(artifacts)
    truth = truth_markers(dataset)
    cand = score_markers(truth, found_candidates(artifacts), TOLERANCE) if truth else None
    chosen = score_markers(truth, found_markers(artifacts), TOLERANCE) if truth else None
    demos = pq.read_table(artifacts / "demos.parquet").to_pandas()
    aligned = pq.read_table(artifacts / "aligned.parquet").to_pandas()
    used = sorted(aligned.demo.unique())
    demos = demos[demos.demo.isin(used)]
    xyz = ["ee_x", "ee_y", "ee_z"]
    mean_len = int(round(np.mean([g.t.max() for _, g in demos.groupby("demo")]) / grid_dt))
    O_of = {d: g[["O_x", "O_y", "O_z"]].to_numpy()[0] for d, g in demos.groupby("demo")}
    before = {d: resample(g.t.to_numpy(), g[xyz].to_numpy(), np.linspace(0, g.t.max(), mean_len)) for d, g in demos.groupby("demo")}
    after = {d: g[xyz].to_numpy() for d, g in aligned.groupby("demo")}

    def correlations(paths: dict) -> tuple[float, float]:
        """(hand excursion, object distance) mean pairwise correlations of aligned paths."""
        to_object = [object_distance(x, O_of[d]) for d, x in paths.items()]
        known = all(v is not None for v in to_object)
        return mean_pairwise_correlation([excursion(x) for x in paths.values()]), mean_pairwise_correlation(to_object) if known else float("nan")

    (hand_before, object_before), (hand_after, object_after) = correlations(before), correlations(after)
    canonical = pq.read_table(artifacts / "canonical.parquet").to_pandas()
    canon = canonical[canonical.group == "all"]
    peak_canon = float(canon.speed.max())
    peaks = [peak_speed(g.t.to_numpy(), g[xyz].to_numpy()) for _, g in demos.groupby("demo")]
    return TimeFigures(
        cand,
        chosen,
        hand_before,
        hand_after,
        object_before,
        object_after,
        peak_canon,
        float(np.mean(peaks)),
    )
