"""Time analysis (thesis 4-5, SPEC 4-6): detector, thresholds, refinement, warps, and the
figures of the issue on every shipped dataset against the generator's ground truth."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from demogen.motion import min_jerk
from pipelines.align import AlignParams, align, average_knots, warps
from pipelines.evaluate import excursion, object_distance, time_figures
from pipelines.io import read_metadata
from pipelines.metrics import mean_pairwise_correlation, pearson
from pipelines.runner import run
from pipelines.segment import SegmentParams, mataric, segment_demo, thresholds
from pipelines.stages import default_stages
from schemas.errors import InvalidParameter

from conftest import DATASETS

FPS = 120.0


def bump(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    u = np.clip((t - start) / duration, 0, 1)
    return 30 * u**2 * (1 - u) ** 2 / duration


def test_thresholds_follow_the_thesis_rule_and_say_when_it_breaks():
    msv = np.concatenate([np.full(50, 1.0), np.full(50, 3.0)])
    th = thresholds(msv, 0.5)
    assert not th.fallback
    assert th.c == pytest.approx(2.0 - 0.5) and th.ck == pytest.approx(2.0 + 0.5)
    heavy = np.concatenate([np.zeros(90), np.full(10, 100.0)])  # mu = 10, sigma = 30: mu - sigma/2 < 0
    th = thresholds(heavy, 0.5)
    assert th.fallback and th.c == np.quantile(heavy, 0.5) and th.ck == pytest.approx(10 + 15)


def test_mataric_detector_pairs_begins_and_ends():
    msv = np.array([0, 0, 1, 5, 1, 0, 0, 2, 0, 0, 1, 6, 6], float)  # c = 0.5, ck = 4
    b, e = mataric(msv, 0.5, 4.0)
    # the middle excursion (peak 2) never reaches c*k: not a segment
    assert b.tolist() == [2, 10] and e.tolist() == [5, 12]  # still moving at the end: an end there
    moving_first = np.array([3, 5, 1, 0, 0], float)
    b, e = mataric(moving_first, 0.5, 4.0)
    assert b.tolist() == [0] and e.tolist() == [3]


@pytest.mark.parametrize("fit", ["speed", "position"])
def test_refinement_moves_crossings_to_where_the_motion_starts_and_stops(fit):
    rng = np.random.default_rng(0)
    t = np.arange(0, 3.0, 1 / FPS)
    truth = [(0.5, 1.4), (1.8, 2.4)]
    direction = np.array([0.6, 0.8, 0.0])
    x = sum(0.1 * min_jerk((t - b) / (e - b))[:, None] * direction for b, e in truth)
    x = x + rng.normal(0, 1e-4, x.shape)  # tracking noise, 0.1 mm
    v = np.gradient(x, t, axis=0)
    speed = sum(0.1 * bump(t, b, e - b) for b, e in truth)
    c = segment_demo(t, speed**2, x, v, SegmentParams(scales=1, refine_fit=fit))
    crossings = np.array(list(zip(c.begins_crossing, c.ends_crossing)))
    refined = np.array(list(zip(c.begins, c.ends)))
    assert crossings.shape == refined.shape == (2, 2)
    assert np.all(np.abs(crossings - np.array(truth)) > 0.03)  # the plain crossings are off
    assert np.all(np.abs(refined - np.array(truth)) < 0.015)


def test_segment_parameters_are_validated_with_pinned_messages():
    with pytest.raises(InvalidParameter, match=r"the 'mode' parameter of segment must be one of \['default', 'thesis'\]. Got 'x' instead."):
        SegmentParams(mode="x")
    with pytest.raises(InvalidParameter, match="the 'source' parameter of segment must be one of"):
        SegmentParams(source="elbow")


def test_warps_are_monotone_and_put_every_marker_on_its_average():
    markers = {0: np.array([0.5, 1.5, 2.0, 2.5]), 1: np.array([0.8, 2.2, 2.4, 3.5])}
    lengths = {0: 3.0, 1: 4.5}
    tau, w = warps(markers, lengths)
    np.testing.assert_allclose(tau, [0, 0.65, 1.85, 2.2, 3.0, 3.0 + 0.75])
    grid = np.linspace(0, tau[-1], 2000)
    for d, warp in w.items():
        t = warp(grid)
        assert t[0] == 0.0 and np.all(np.diff(t) >= 0)  # time never runs backwards
        np.testing.assert_allclose(warp(tau[1:-1]), markers[d], atol=1e-12)
        assert warp(tau[-1:])[0] == pytest.approx(lengths[d])


def test_a_demo_that_moves_from_its_first_sample_keeps_every_knot():
    """A begin at 0 or an end at the last sample repeats a time in that demo only: every demo
    keeps the same knots (a skill interpolates each knot's time over the object point), and
    the warp holds still over the repeated stretch instead of dropping the knot."""
    markers = {0: np.array([0.0, 1.0]), 1: np.array([0.4, 1.2])}
    lengths = {0: 1.0, 1: 2.0}
    tau, w = warps(markers, lengths)
    np.testing.assert_allclose(tau, [0.0, 0.2, 1.1, 1.5])
    assert len(w[0].tau_knots) == len(w[1].tau_knots) == 4
    grid = np.linspace(0, tau[-1], 1000)
    for d in w:
        assert np.all(np.diff(w[d](grid)) >= 0)
    np.testing.assert_array_equal(w[0](np.linspace(0, 0.2, 11)), 0.0)  # still at its first sample
    np.testing.assert_allclose(w[0](np.linspace(1.1, 1.5, 11)), 1.0)  # and at its last


def test_average_knots_hold_the_mean_tail_after_the_last_end():
    knots = average_knots({0: np.array([1.0, 2.0]), 1: np.array([2.0, 4.0])}, {0: 3.0, 1: 4.0})
    np.testing.assert_allclose(knots, [0.0, 1.5, 3.0, 3.0 + 0.5 * (1.0 + 0.0)])


NAMES = ["leonardo_button_press", "leonardo_button_press_3d", "leonardo_slide", "leonardo_swat", "leonardo_ball_lift", "panda_button_press"]


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = {}
    for name in NAMES:
        art = tmp_path_factory.mktemp(name)
        run(default_stages("default"), DATASETS / name, art)
        out[name] = (time_figures(art, DATASETS / name), art)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_default_mode_reaches_the_issue_figures(name, figures):
    f, _ = figures[name]
    assert f.candidates.recall >= 0.98, f.candidates
    assert f.chosen.f1 >= 0.95, f.chosen
    assert f.correlation_after >= 0.95 and f.correlation_after > f.correlation_before
    assert abs(f.peak_speed_canonical / f.peak_speed_demos_mean - 1) <= 0.10


def dtw_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Pearson correlation of two 1-D signals after the best free time warp of one onto the
    other (tslearn's DTW path): what no alignment can beat."""
    from tslearn.metrics import dtw_path

    path = np.array(dtw_path(x / x.std(), y / y.std())[0])
    return pearson(x[path[:, 0]], y[path[:, 1]])


def truth_aligned_paths(name: str, art) -> tuple[dict, dict]:
    """Hand paths (demo -> (T, 3)) warped by the generator's true markers alone (no inner
    knots: the true timing), and the object points."""
    import pyarrow as pa

    demos = pq.read_table(art / "demos.parquet")
    gt = pq.read_table(DATASETS / name / "meta" / "ground_truth.parquet").to_pandas()
    markers = pa.table({k: pa.array(gt[k].to_numpy(), pa.int32() if k in ("demo", "segment") else pa.float64()) for k in ("demo", "segment", "begin_t", "end_t")})
    aligned = align(demos, markers, read_metadata(art / "demos.parquet")["joint_names"], AlignParams(peak_knots=False))["aligned.parquet"][0].to_pandas()
    d = demos.to_pandas()
    points = {k: g[["O_x", "O_y", "O_z"]].to_numpy()[0] for k, g in d.groupby("demo")}
    return {k: g[["ee_x", "ee_y", "ee_z"]].to_numpy() for k, g in aligned.groupby("demo")}, points


@pytest.mark.parametrize("name", NAMES)
def test_the_correlation_signal_measures_timing_not_geometry(name, figures):
    """The figure's signal must read near 1 when the timing is right: the hand excursion does
    with the generator's true markers on every dataset. The object distance does not on the
    swat (its retract passes the object closer or farther depending on where it lies): even a
    free time warp leaves it below 0.95, so no alignment could reach the figure on it."""
    _, art = figures[name]
    paths, points = truth_aligned_paths(name, art)
    assert mean_pairwise_correlation([excursion(x) for x in paths.values()]) >= 0.98
    if name == "leonardo_swat":
        to_object = [object_distance(x, points[d])[:, 0] for d, x in paths.items()]
        assert mean_pairwise_correlation(to_object) < 0.85
        free = [dtw_correlation(to_object[i], to_object[j]) for i in range(len(to_object)) for j in range(i + 1, len(to_object))]
        assert np.mean(free) < 0.95


@pytest.mark.parametrize("name", NAMES)
def test_artifacts_of_the_time_analysis_are_consistent(name, figures):
    _, art = figures[name]
    markers = pq.read_table(art / "markers.parquet").to_pandas()
    aligned = pq.read_table(art / "aligned.parquet").to_pandas()
    knots = pq.read_table(art / "alignment.parquet").to_pandas()
    choices = pq.read_table(art / "choices.parquet").to_pandas()
    assert markers.groupby("demo").segment.count().nunique() == 1  # every demo: the same N
    for d, g in markers.groupby("demo"):
        flat = g.sort_values("segment")[["begin_t", "end_t"]].to_numpy().ravel()
        assert np.all(np.diff(flat) > 0)
        assert choices[(choices.demo == d) & choices.chosen].shape[0] == 1
    for d, g in aligned.groupby("demo"):
        assert np.all(np.diff(g.t) >= 0)  # the warp never runs backwards
        k = knots[(knots.demo == d) & (knots.tau <= g.tau.max())]  # the grid stops within dt of the end
        slope = np.max(np.diff(g.t) / np.diff(g.tau))
        np.testing.assert_allclose(np.interp(k.tau, g.tau, g.t), k.t, atol=0.01 * slope)
    taus = aligned.groupby("demo").tau.apply(lambda s: tuple(np.round(s, 9)))
    assert taus.nunique() == 1  # one canonical grid


def test_thesis_mode_runs_on_the_button_press_and_is_reported(tmp_path):
    run(default_stages("thesis"), DATASETS / "leonardo_button_press", tmp_path)
    f = time_figures(tmp_path, DATASETS / "leonardo_button_press")
    # unrefined threshold crossings lie inside the true segments (SPEC section 1): late begins
    c = pq.read_table(tmp_path / "candidates.parquet").to_pandas()
    assert (c.t == c.crossing_t).all()
    assert f.candidates.recall < 0.5
