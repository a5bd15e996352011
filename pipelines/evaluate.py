"""Evaluation: the figures of SPEC section 8 that the time analysis produces.

The only module (with the tests and benchmarks) that reads `meta/ground_truth.parquet`.
With ground truth: candidate and chosen marker precision / recall / F1 at +-50 ms. Without:
the correlations of the demos before and after alignment, and the canonical motion's peak
speed against the demos' peaks.

Correlation signal: per demo, the distance of the end effector from its start position and
from its object point (2 channels). Both are blind to the direction of travel, so demos whose
object points lie in different directions compare (a per-axis correlation of positions or
velocities is negative for two reaches that go opposite ways, however well aligned).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipelines.align import resample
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


def distance_signal(ee: np.ndarray, O: np.ndarray) -> np.ndarray:
    """(T, 2): distance from the start position and to the object point [m]."""
    to_object = np.linalg.norm(ee - O, axis=1) if np.all(np.isfinite(O)) else np.zeros(len(ee))
    return np.stack([np.linalg.norm(ee - ee[0], axis=1), to_object], axis=1)


PEAK_KNOTS = 0.2  # s: the thesis's velocity filter, the estimator the canonical speed uses too


def peak_speed(t: np.ndarray, x: np.ndarray) -> float:
    """Peak speed [m/s] of a path x (T, 3) sampled at t [s], by one estimator for every path
    (finite differences smoothed by a least-squares spline with knots every 0.05 s)."""
    from pipelines.derivatives import velocities

    return float(np.max(np.linalg.norm(velocities(t, x, PEAK_KNOTS), axis=1)))


@dataclass
class TimeFigures:
    candidates: MarkerScore | None
    chosen: MarkerScore | None
    correlation_before: float
    correlation_after: float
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
    before = [
        distance_signal(resample(g.t.to_numpy(), g[xyz].to_numpy(), np.linspace(0, g.t.max(), mean_len)), g[["O_x", "O_y", "O_z"]].to_numpy()[0])
        for _, g in demos.groupby("demo")
    ]
    O_of = {d: g[["O_x", "O_y", "O_z"]].to_numpy()[0] for d, g in demos.groupby("demo")}
    after = [distance_signal(g[xyz].to_numpy(), O_of[d]) for d, g in aligned.groupby("demo")]
    canonical = pq.read_table(artifacts / "canonical.parquet").to_pandas()
    canon = canonical[canonical.group == "all"]
    peak_canon = float(canon.speed.max())
    peaks = [peak_speed(g.t.to_numpy(), g[xyz].to_numpy()) for _, g in demos.groupby("demo")]
    return TimeFigures(cand, chosen, mean_pairwise_correlation(before), mean_pairwise_correlation(after), peak_canon, float(np.mean(peaks)))
