"""bench/time_baselines.py: change points -> markers, leave-one-dataset-out tuning, DBA, costs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import ruptures as rpt

from bench import time_baselines as tb
from pipelines.metrics import MarkerScore, score_markers

BUMPS = [(0.7, 1.6), (2.2, 3.1), (3.8, 5.0)]  # s


def _bump_speed(fps: float = 120.0, duration: float = 6.0, seed: int = 0):
    t = np.arange(0.0, duration, 1.0 / fps)
    speed = np.zeros_like(t)
    for b, e in BUMPS:
        speed[(t >= b) & (t < e)] = 0.3
    return t, speed + 0.005 * np.random.default_rng(seed).standard_normal(len(t))


def test_conversion_of_given_change_points():
    t = np.arange(50) * 0.1
    speed = np.array([0.0] * 10 + [1.0] * 10 + [2.0] * 10 + [1.0] * 10 + [0.0] * 10)
    m = tb.markers_from_change_points(t, speed, [10, 20, 30, 40, 50])  # ruptures ends with len(signal)
    np.testing.assert_allclose(m["begin"], [0.95, 1.95])
    np.testing.assert_allclose(m["end"], [2.95, 3.95])


def test_synthetic_bumps_give_their_markers_within_50_ms():
    t, speed = _bump_speed()
    t, speed = t[:: tb.DECIMATE], speed[:: tb.DECIMATE]  # as the bench takes the signal
    unit = speed / speed.std()
    truth = {(0, "begin"): np.array([b for b, _ in BUMPS]), (0, "end"): np.array([e for _, e in BUMPS])}
    for algorithm, param in (("pelt", 5.0), ("dynp", 2 * len(BUMPS))):
        cps = tb.change_points_per_param(unit, algorithm, "l2", (param,), float(t[-1]))[param]
        m = tb.markers_from_change_points(t, speed, cps)
        found = {(0, "begin"): m["begin"], (0, "end"): m["end"]}
        score = score_markers(truth, found, 0.05)
        assert (score.true_positives, score.n_found) == (6, 6), (algorithm, m)
        assert max(abs(o) for o in score.offsets) <= 0.05


def _score(tp: int, n: int = 10) -> MarkerScore:
    return MarkerScore(tp, n, n, ())


def test_leave_one_dataset_out_never_shows_the_tuner_the_scored_dataset():
    # 'a' and 'b' prefer parameter 1 a little; 'c' prefers 2 by far, enough to win a mean over all three
    scores = {
        "a": {1: _score(6), 2: _score(5)},
        "b": {1: _score(6), 2: _score(5)},
        "c": {1: _score(0), 2: _score(10)},
    }
    seen = []

    def spy(given):
        seen.append(sorted(given))
        return tb.tune(given)

    out = tb.leave_one_dataset_out(scores, tuner=spy)
    assert seen == [["b", "c"], ["a", "c"], ["a", "b"]]
    assert out["c"] == (1, scores["c"][1])  # tuned on a and b only: their choice, though c prefers 2
    assert tb.tune(scores) == 2  # had c been seen, it would have won


def test_dba_of_identical_profiles_is_the_profile():
    s = np.linspace(0.0, 1.0, 100)
    profile = 30 * s**2 * (1 - s) ** 2  # minimum-jerk speed bump
    bary = tb.dba([profile, profile, profile])
    assert bary.shape == profile.shape
    np.testing.assert_allclose(bary, profile, atol=1e-6)


def test_dba_keeps_the_peak_of_shifted_bumps_that_plain_averaging_flattens():
    t = np.linspace(0.0, 4.0, 201)
    profiles = []
    for c in (1.2, 2.0, 2.8):
        s = np.clip((t - c + 0.5) / 1.0, 0.0, 1.0)
        profiles.append((t, 30 * s**2 * (1 - s) ** 2))
    peak = profiles[0][1].max()
    assert tb.plain_average(profiles).max() < 0.6 * peak
    assert tb.dba([v for _, v in profiles]).max() == pytest.approx(peak, rel=0.1)  # from the flat average it starts at


@pytest.mark.parametrize("model", ["l2", "rbf"])
def test_cumsum_costs_are_ruptures_costs(model):
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(0, 1, 60), rng.normal(3, 1, 60), rng.normal(1, 2, 60)])
    ours, theirs = tb.cost_of(model).fit(x), rpt.costs.cost_factory(model).fit(x)
    for start, end in ((0, 5), (3, 90), (60, 180), (100, 101)):
        assert ours.error(start, end) == pytest.approx(theirs.error(start, end), rel=1e-9, abs=1e-9)
    for pen in (1.0, 10.0):
        fast = rpt.Pelt(custom_cost=tb.cost_of(model), min_size=2, jump=1).fit(x).predict(pen=pen)
        assert fast == rpt.Pelt(model=model, min_size=2, jump=1).fit(x).predict(pen=pen)


@pytest.mark.slow
def test_speed_profiles_are_the_evaluators_demo_peaks(tmp_path: Path):
    from pipelines.evaluate import time_figures
    from pipelines.runner import run
    from pipelines.stages import default_stages

    dataset = tb.ROOT / "datasets" / "leonardo_swat"
    run(default_stages("default"), dataset, tmp_path)
    peaks = [v.max() for _, v in tb.speed_profiles(tmp_path)]
    assert np.mean(peaks) == pytest.approx(time_figures(tmp_path, dataset).peak_speed_demos_mean, rel=1e-9)
