"""python -m bench.time_baselines: the time analysis beside off-the-shelf baselines.

Markers: per demo, change points of the commanded end effector's speed |v_cmd_ee| (the
derivatives stage's 0.2 s spline; `cmd_ee` is what our default segmenter uses) or of its MSV
`msv_cmd_ee`, by `ruptures`: Pelt (l2 or rbf cost, a penalty) and Dynp (l2 cost, a known count
of change points per demo). Each change point becomes a begin when the mean speed after it (up
to the next change point) is higher than before it (from the previous one), else an end. The
signal is divided by its standard deviation over the demo (so one penalty fits every demo) and
taken every 3rd sample (120 Hz -> 40 Hz, a 25 ms grid; the 0.2 s spline leaves nothing above
that to lose) so that ruptures' pure-Python search over all 38 demos fits the bench's time. The
costs are ruptures' l2 and rbf costs computed from cumulative sums (`CumsumL2`, `CumsumRbf`:
the same values, O(1) per segment; tests/test_time_baselines.py checks they agree).

The penalty (Pelt) and the count of change points per demo (Dynp, a fixed number, or a rate
per second of demo) are tuned leave-one-dataset-out: for each of the six shipped datasets the
parameter with the best mean F1 over the other five is taken and the held-out dataset is scored
with it. On these data the mean F1 is a flat plateau (about 0.2) that rises slowly with the
number of change points, so the tuned value often sits at the dense end of the grid (the row
says 'grid edge'): the matches come from density more than from located onsets. Every score is `score_markers` (one-to-one matching at +-50 ms), as for ours: ours is
`time_figures(...).chosen` of the default DAG (and the candidates' recall), beside the thesis
mode's chosen F1.

Canonical motion: each demo's speed |v_ee| (0.2 s spline of the measured end effector, as
`peak_speed` takes it), (a) resampled uniformly to the mean length and averaged, (b) averaged by
tslearn's DTW barycenter averaging (profiles taken every 2nd sample, 60 Hz; barycenter of the
mean length; 30 iterations). Each peak is given as a ratio to the mean of the demos' peaks,
beside ours (peak of canonical 'speed', group 'all'). The demos are those the alignment used.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import ruptures as rpt
from ruptures.base import BaseCost
from ruptures.costs import CostRbf, NotEnoughPoints

from pipelines.align import SPEED_KNOTS, resample
from pipelines.derivatives import velocities
from pipelines.evaluate import TOLERANCE, time_figures, truth_markers
from pipelines.metrics import EMPTY, MarkerScore, score_markers
from pipelines.runner import run
from pipelines.stages import default_stages
from bench.table import print_table

ROOT = Path(__file__).resolve().parents[1]
DATASETS = sorted(p.name for p in (ROOT / "datasets").iterdir() if (p / "meta" / "info.json").is_file())
DECIMATE = 3  # change-point signal: every 3rd sample (120 Hz -> 40 Hz)
DBA_DECIMATE = 2  # DBA profiles: every 2nd sample (60 Hz)
MIN_SIZE = 2  # samples (50 ms at 40 Hz)
PENALTIES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0)  # Pelt, signal in std units
COUNTS = (2, 4, 6, 8, 9, 10, 11, 12, 14, 16, 20, 24, 28, 32, 40)  # change points per demo (Dynp)
RATES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0)  # change points per second of demo (Dynp)
METHODS = {
    # name: (algorithm, cost, signal, parameter grid)
    "Pelt l2, speed": ("pelt", "l2", "speed", PENALTIES),
    "Pelt rbf, speed": ("pelt", "rbf", "speed", PENALTIES),
    "Pelt l2, MSV": ("pelt", "l2", "msv", PENALTIES),
    "Dynp l2, speed, count/demo": ("dynp", "l2", "speed", COUNTS),
    "Dynp l2, speed, count/s": ("dynp_rate", "l2", "speed", RATES),
}


class CumsumL2(BaseCost):
    """ruptures' l2 cost (sum of squared deviations from the segment mean) by cumulative sums."""

    model = "l2_cumsum"

    def __init__(self) -> None:
        self.min_size = 1

    def fit(self, signal: np.ndarray) -> "CumsumL2":
        x = np.asarray(signal, float).reshape(len(signal), -1)
        self.signal = x
        zero = np.zeros((1, x.shape[1]))
        s, q = np.vstack([zero, np.cumsum(x, axis=0)]), np.vstack([zero, np.cumsum(x * x, axis=0)])
        # one channel: plain Python floats (ruptures' search calls error() once per candidate)
        self.s, self.q = (s[:, 0].tolist(), q[:, 0].tolist()) if x.shape[1] == 1 else (s, q)
        return self

    def error(self, start: int, end: int) -> float:
        n = end - start
        if n < self.min_size:
            raise NotEnoughPoints
        s = self.s[end] - self.s[start]
        e = self.q[end] - self.q[start] - s * s / n
        return e if isinstance(e, float) else float(np.sum(e))


class CumsumRbf(CostRbf):
    """ruptures' rbf cost (same Gram matrix, median heuristic) by a summed-area table."""

    model = "rbf_cumsum"

    def fit(self, signal: np.ndarray) -> "CumsumRbf":
        super().fit(np.asarray(signal, float))
        g = self.gram
        self.area = np.zeros((len(g) + 1, len(g) + 1))
        self.area[1:, 1:] = g.cumsum(axis=0).cumsum(axis=1)
        self.diag = np.concatenate([[0.0], np.cumsum(np.diagonal(g))]).tolist()
        self.area = self.area.tolist()
        return self

    def error(self, start: int, end: int) -> float:
        if end - start < self.min_size:
            raise NotEnoughPoints
        a = self.area
        block = a[end][end] - a[start][end] - a[end][start] + a[start][start]
        return float(self.diag[end] - self.diag[start] - block / (end - start))


def cost_of(model: str) -> BaseCost:
    return {"l2": CumsumL2, "rbf": CumsumRbf}[model]()


def markers_from_change_points(t: np.ndarray, speed: np.ndarray, change_points) -> dict[str, np.ndarray]:
    """Begin and end times [s] from change points (indices where a new regime starts, as ruptures
    returns them; len(speed) is dropped): a begin where the mean speed after the change point
    (to the next one) exceeds the mean before it (from the previous one), else an end. The time
    is midway between the last sample of the old regime and the first of the new."""
    n = len(speed)
    cps = sorted(int(c) for c in change_points if 0 < int(c) < n)
    edges = [0, *cps, n]
    begins, ends = [], []
    for i, c in enumerate(cps):
        before = float(np.mean(speed[edges[i] : c]))
        after = float(np.mean(speed[c : edges[i + 2]]))
        (begins if after > before else ends).append(0.5 * (t[c - 1] + t[c]))
    return {"begin": np.asarray(begins, float), "end": np.asarray(ends, float)}


def change_points_per_param(signal: np.ndarray, algorithm: str, model: str, grid, duration: float, fitted: dict | None = None) -> dict:
    """param -> change points (ruptures' list, ending with len(signal)) for every value of grid.
    algorithm: 'pelt' (param: penalty), 'dynp' (param: change points per demo) or 'dynp_rate'
    (param: change points per second of demo). fitted: a cache of fitted Dynp searches, keyed by
    (model, id of signal), so the two Dynp grids share one search."""
    if algorithm == "pelt":
        algo = rpt.Pelt(custom_cost=cost_of(model), min_size=MIN_SIZE, jump=1).fit(signal)
        return {p: algo.predict(pen=p) for p in grid}
    fitted = {} if fitted is None else fitted
    key = (model, id(signal))
    if key not in fitted:
        fitted[key] = (rpt.Dynp(custom_cost=cost_of(model), min_size=MIN_SIZE, jump=1).fit(signal), {})
    algo, cache = fitted[key]
    max_bkps = len(signal) // MIN_SIZE - 1
    out = {}
    for p in grid:
        k = int(p) if algorithm == "dynp" else max(1, int(round(p * duration)))
        k = min(k, max_bkps)
        if k not in cache:
            cache[k] = algo.predict(n_bkps=k)
        out[p] = cache[k]
    return out


def demo_signals(der, demo: int) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """(t, {'speed', 'msv'} each divided by its std, raw speed) of one demo, every DECIMATE-th sample."""
    g = der[der.demo == demo]
    t = g.t.to_numpy()[::DECIMATE]
    speed = np.linalg.norm(g[["v_cmd_ee_x", "v_cmd_ee_y", "v_cmd_ee_z"]].to_numpy(), axis=1)[::DECIMATE]
    msv = g.msv_cmd_ee.to_numpy()[::DECIMATE]
    unit = {"speed": speed / (speed.std() or 1.0), "msv": msv / (msv.std() or 1.0)}
    return t, unit, speed


def _demo_task(args) -> tuple[str, int, dict]:
    """All methods, all parameters, one demo: method -> param -> {'begin','end'} times."""
    dataset, demo, artifacts = args
    der = pq.read_table(Path(artifacts) / "derivatives.parquet").to_pandas()
    t, unit, speed = demo_signals(der, demo)
    out, fitted = {}, {}
    for name, (algorithm, model, signal, grid) in METHODS.items():
        cps = change_points_per_param(unit[signal], algorithm, model, grid, float(t[-1] - t[0]), fitted)
        out[name] = {p: markers_from_change_points(t, speed, c) for p, c in cps.items()}
    return dataset, demo, out


def tune(scores: dict[str, dict]) -> object:
    """The parameter with the best mean F1 over the datasets given (dataset -> param ->
    MarkerScore); ties go to the first parameter in the grid's order."""
    grid = list(next(iter(scores.values())))
    mean_f1 = [np.mean([scores[d][p].f1 for d in scores]) for p in grid]
    return grid[int(np.argmax(mean_f1))]


def leave_one_dataset_out(scores: dict[str, dict], tuner=tune) -> dict[str, tuple[object, MarkerScore]]:
    """dataset -> (parameter tuned on the other datasets only, the dataset's score with it)."""
    out = {}
    for held_out in scores:
        others = {d: s for d, s in scores.items() if d != held_out}
        p = tuner(others)
        out[held_out] = (p, scores[held_out][p])
    return out


def dba(profiles: list[np.ndarray], size: int | None = None, max_iter: int = 30) -> np.ndarray:
    """tslearn DTW barycenter (length `size`, default the mean length) of 1-D profiles."""
    from tslearn.barycenters import dtw_barycenter_averaging
    from tslearn.utils import to_time_series_dataset

    size = size or int(round(np.mean([len(p) for p in profiles])))
    return dtw_barycenter_averaging(to_time_series_dataset(profiles), barycenter_size=size, max_iter=max_iter, tol=1e-7).ravel()


def speed_profiles(artifacts: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(t, |v_ee|) of every demo the alignment used, by the estimator `peak_speed` uses."""
    demos = pq.read_table(Path(artifacts) / "demos.parquet").to_pandas()
    used = set(pq.read_table(Path(artifacts) / "aligned.parquet", columns=["demo"]).to_pandas().demo.unique())
    out = []
    for d, g in demos.groupby("demo"):
        if d in used:
            t = g.t.to_numpy()
            out.append((t, np.linalg.norm(velocities(t, g[["ee_x", "ee_y", "ee_z"]].to_numpy(), SPEED_KNOTS), axis=1)))
    return out


def plain_average(profiles: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Each profile resampled uniformly (PCHIP) to the mean length in samples, then averaged."""
    n = int(round(np.mean([len(t) for t, _ in profiles])))
    return np.mean([resample(t, v[:, None], np.linspace(t[0], t[-1], n))[:, 0] for t, v in profiles], axis=0)


def _fmt(s: MarkerScore) -> str:
    return f"P {s.precision:.2f} R {s.recall:.2f} F1 {s.f1:.2f}"


def rows() -> list[tuple[str, str, str]]:
    t_start = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="time_baselines_"))
    ours, thesis, truth, canon = {}, {}, {}, {}
    tasks = []
    for ds in DATASETS:
        out = work / ds
        run(default_stages("default"), ROOT / "datasets" / ds, out)
        run(default_stages("thesis"), ROOT / "datasets" / ds, work / f"{ds}.thesis")
        ours[ds] = time_figures(out, ROOT / "datasets" / ds)
        thesis[ds] = time_figures(work / f"{ds}.thesis", ROOT / "datasets" / ds)
        truth[ds] = truth_markers(ROOT / "datasets" / ds)
        demos = pq.read_table(out / "derivatives.parquet", columns=["demo"]).to_pandas().demo.unique()
        tasks += [(ds, int(d), str(out)) for d in sorted(demos)]
    t_pipe = time.perf_counter() - t_start
    with Pool(2) as pool:
        results = pool.map(_demo_task, tasks, chunksize=1)
    t_rpt = time.perf_counter() - t_start - t_pipe
    found: dict = {}  # method -> dataset -> param -> {(demo, kind): times}
    for ds, demo, per_method in results:
        for name, per_param in per_method.items():
            for p, m in per_param.items():
                found.setdefault(name, {}).setdefault(ds, {}).setdefault(p, {}).update({(demo, k): v for k, v in m.items()})
    lodo = {}
    for name in METHODS:
        scores = {ds: {p: score_markers(truth[ds], f, TOLERANCE) for p, f in found[name][ds].items()} for ds in DATASETS}
        lodo[name] = leave_one_dataset_out(scores)

    t0 = time.perf_counter()
    for ds in DATASETS:
        profiles = speed_profiles(work / ds)
        plain = plain_average(profiles)
        bary = dba([v[::DBA_DECIMATE] for _, v in profiles])
        canon[ds] = (float(plain.max()), float(bary.max()))
    t_canon = time.perf_counter() - t0
    shutil.rmtree(work, ignore_errors=True)

    out_rows = []
    for ds in DATASETS:
        f = ours[ds]
        out_rows.append((f"{ds}: markers, ours (default)", f"{_fmt(f.chosen)}; candidates R {f.candidates.recall:.2f}", f"thesis mode F1 {thesis[ds].chosen.f1:.2f}"))
        for name in METHODS:
            p, s = lodo[name][ds]
            unit = "pen" if METHODS[name][0] == "pelt" else ("n" if METHODS[name][0] == "dynp" else "/s")
            grid = METHODS[name][3]
            edge = ", grid edge" if p in (grid[0], grid[-1]) else ""
            out_rows.append((f"{ds}: ruptures {name} ({unit} {p:g}{edge}, tuned on other 5)", _fmt(s), f"ours F1 {f.chosen.f1:.2f}"))
    total = lambda scores: sum(scores, EMPTY)  # noqa: E731
    out_rows.append(("all six: markers, ours (default)", _fmt(total([ours[d].chosen for d in DATASETS])), f"thesis mode F1 {total([thesis[d].chosen for d in DATASETS]).f1:.2f}"))
    ours_all = total([ours[d].chosen for d in DATASETS]).f1
    for name in METHODS:
        out_rows.append((f"all six: ruptures {name}, leave-one-dataset-out", _fmt(total([lodo[name][d][1] for d in DATASETS])), f"ours F1 {ours_all:.2f}"))
    for ds in DATASETS:
        f = ours[ds]
        mean_peak = f.peak_speed_demos_mean
        plain_peak, dba_peak = canon[ds]
        out_rows.append((f"{ds}: canonical peak speed / mean demo peak, ours", f"{f.peak_speed_canonical / mean_peak:.3f} ({f.peak_speed_canonical:.3f} / {mean_peak:.3f} m/s)", "goal within 10 % (0.90-1.10)"))
        out_rows.append((f"{ds}: same, plain average (uniform resampling)", f"{plain_peak / mean_peak:.3f}", f"ours {f.peak_speed_canonical / mean_peak:.3f}"))
        out_rows.append((f"{ds}: same, tslearn DBA (60 Hz)", f"{dba_peak / mean_peak:.3f}", f"ours {f.peak_speed_canonical / mean_peak:.3f}"))
    for ds in DATASETS:
        f, th = ours[ds], thesis[ds]
        out_rows.append((f"{ds}: correlation of the demos (hand excursion), before -> after", f"{f.correlation_before:.3f} -> {f.correlation_after:.3f}", f"goal >= 0.95 and above before; thesis mode {th.correlation_after:.3f}"))
        out_rows.append((f"{ds}: same, distance to the object point (not the figure)", f"{f.object_distance_before:.3f} -> {f.object_distance_after:.3f}", "its shape depends on where the object lies"))
    out_rows.append(("bench time: pipelines (default + thesis) / ruptures / canonical", f"{t_pipe:.1f} / {t_rpt:.1f} / {t_canon:.1f} s", f"{len(tasks)} demos, 2 processes"))
    return out_rows


if __name__ == "__main__":  # python -m bench.time_baselines: this section alone (python -m bench runs them all)
    print_table(rows())
