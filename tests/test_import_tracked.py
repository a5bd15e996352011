"""The tracked-point importer: cleaning counts, PCHIP resampling, gaps, the real reach-to-grasp set."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipelines.import_tracked import (
    ADVERBS,
    IMPORT_REPORT,
    REASON_NO_POINT,
    REASON_SHORT,
    MovementReport,
    TrackedImportParams,
    clean_movement,
    import_tracked,
    longest_stretch,
    main,
    process_movement,
)
from schemas.dataset import EE_POSITION, read_frames, validate_dataset
from schemas.errors import EXIT_BAD_INPUT, InvalidParameter

from conftest import REAL, ROOT

KEYPOINTS = ("RShoulder", "RElbow", "RWrist")
M_PER_PX = 0.30 / 100.0  # shoulder-elbow is 100 px in the synthetic table


def fx(t):
    return 300.0 + 80.0 * np.sin(1.7 * t)


def fy(t):
    return 200.0 + 60.0 * np.cos(1.1 * t)


def synthetic_movement(rng: np.random.Generator):
    """Movement A (rows in file order) and the exact counts it was built with.

    4 s at irregular 15-35 ms steps; the wrist follows (fx, fy). Tracked span broken by a long
    dropout run of zeros (3.0 s < t < 3.45 s), so the first 3 s are the longest clean stretch.
    Inside it: 6 zero dropouts in 4 runs, 1 low-confidence sample, 5 repeated timestamps (4
    pairs at +-20 px, 1 whose copy is a zero dropout), 1 pair of rows swapped.
    """
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.015, 0.035, 400))])
    t = t[t <= 4.0]
    n = len(t)
    x, y, prob = fx(t), fy(t), np.full(n, 0.8)
    drop = np.zeros(n, bool)
    drop[[10, 30, 50, 70, 71, 72]] = True  # bridged gaps: 10, 30, 50, 70-72
    long = (t > 3.0) & (t < 3.45)
    drop |= long
    x[drop], y[drop], prob[drop] = 0.0, 0.0, 0.0
    x[90], y[90], prob[90] = 900.0, 900.0, 0.05  # low confidence: a dropout, with garbage xy
    rows = [dict(Time=t[k], x=x[k], y=y[k], prob=prob[k]) for k in range(n)]
    out = []
    for k, r in enumerate(rows):
        if k in (5, 25, 45, 65):  # repeated timestamps whose mean is the true value
            out.append({**r, "x": r["x"] + 20.0, "y": r["y"] - 20.0})
            out.append({**r, "x": r["x"] - 20.0, "y": r["y"] + 20.0})
        elif k == 100:  # repeated timestamp whose copy is a zero dropout
            out.append(r)
            out.append({**r, "x": 0.0, "y": 0.0, "prob": 0.0})
        else:
            out.append(r)
    i = next(j for j, r in enumerate(out) if r["Time"] == t[80])
    out[i], out[i + 1] = out[i + 1], out[i]  # one backward step
    counts = dict(
        n_raw_frames=len(out),
        n_nonmonotonic=1,
        n_repeated_timestamps=5,
        n_dropouts=6 + 1 + 1 + int(long.sum()),
        n_bridged_gaps=5,
        n_bridged_dropouts=7,
    )
    last_before = float(t[t <= 3.0][-1])
    first_after = float(t[t >= 3.45][0])
    return out, counts, last_before, first_after


def table_of(movements: dict[str, list[dict]], drop_column: str | None = None) -> pa.Table:
    cols: dict[str, list] = {c: [] for c in ("movement", "participant", "object_size", "Time")}
    for kp in KEYPOINTS:
        for s in ("x", "y", "prob"):
            cols[f"{kp}.{s}"] = []
    for name, rows in movements.items():
        for r in rows:
            cols["movement"].append(name)
            cols["participant"].append(name.split("_")[0])
            cols["object_size"].append(name.split("_")[1])
            cols["Time"].append(r["Time"])
            cols["RShoulder.x"].append(100.0), cols["RShoulder.y"].append(50.0), cols["RShoulder.prob"].append(0.9)
            cols["RElbow.x"].append(100.0), cols["RElbow.y"].append(150.0), cols["RElbow.prob"].append(0.9)
            cols["RWrist.x"].append(r["x"]), cols["RWrist.y"].append(r["y"]), cols["RWrist.prob"].append(r["prob"])
    arrays = {k: pa.array(v, pa.string() if k in ("movement", "participant", "object_size") else pa.float32() if "." in k else pa.float64()) for k, v in cols.items()}
    if drop_column:
        arrays.pop(drop_column)
    return pa.table(arrays)


def short_movement() -> list[dict]:
    """Two 0.8 s tracked stretches split by a 0.4 s hole in the timestamps: rejected."""
    t = np.concatenate([np.arange(0, 0.8001, 0.02), np.arange(1.2, 2.0001, 0.02)])
    return [dict(Time=v, x=fx(v), y=fy(v), prob=0.9) for v in t]


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    rng = np.random.default_rng(3)
    rows_a, counts, last_before, first_after = synthetic_movement(rng)
    path = tmp_path_factory.mktemp("synthetic") / "keypoints.parquet"
    pq.write_table(table_of({"P9_S_01": rows_a, "P9_L_02": short_movement()}), path)
    out = path.parent / "dataset"
    report = import_tracked(path.parent, out)
    return dict(path=path, out=out, report=report, counts=counts, last_before=last_before, first_after=first_after)


def test_synthetic_counts_are_exact(synthetic):
    rep = pq.read_table(synthetic["out"] / IMPORT_REPORT).to_pylist()
    by = {r["movement"]: r for r in rep}
    a = by["P9_S_01"]
    for key, value in synthetic["counts"].items():
        assert a[key] == value, key
    assert a["accepted"] and a["reason"] == "" and a["trimmed"]
    assert a["episode_index"] == 0
    assert a["longest_gap_s"] == pytest.approx(synthetic["first_after"] - synthetic["last_before"])
    assert a["m_per_px"] == pytest.approx(M_PER_PX)
    b = by["P9_L_02"]
    assert not b["accepted"] and b["reason"] == REASON_SHORT and b["episode_index"] == -1
    assert b["longest_gap_s"] == pytest.approx(0.4)
    assert synthetic["report"].rejected_by_reason() == {REASON_SHORT: 1}


def test_synthetic_resampled_values_follow_the_function(synthetic):
    validate_dataset(synthetic["out"])
    frames = read_frames(synthetic["out"], [EE_POSITION])
    assert set(np.unique(frames.episode)) == {0}
    ee = frames.columns[EE_POSITION]
    t = frames.timestamp
    np.testing.assert_allclose(np.diff(t), 1 / 30, atol=1e-5)
    assert t[0] == 0.0
    # the kept stretch starts at the first tracked sample (Time 0); it ends before the long gap
    assert len(t) == int(np.floor(synthetic["last_before"] * 30 + 1e-9)) + 1
    np.testing.assert_allclose(ee[:, 0], fx(t) * M_PER_PX, atol=1e-3)  # 1 mm = 0.33 px
    np.testing.assert_allclose(ee[:, 1], -fy(t) * M_PER_PX, atol=1e-3)  # image y flipped: +y up
    np.testing.assert_array_equal(ee[:, 2], 0.0)
    adverbs = pq.read_table(synthetic["out"] / ADVERBS).to_pylist()
    assert adverbs == [
        dict(episode_index=0, movement="P9_S_01", participant="P9", object_size="S", object_size_m=0.025, time_offset_s=0.0)
    ]


def test_long_gap_is_never_interpolated_across(synthetic):
    frames = read_frames(synthetic["out"], [EE_POSITION])
    assert frames.timestamp[-1] <= synthetic["last_before"] + 1e-9
    # and when the later stretch is the longer one, the earlier one is dropped instead
    t = np.concatenate([np.arange(0, 0.5001, 0.02), np.arange(1.0, 2.5001, 0.02)])
    ee, rec = process_movement("X", t, np.stack([fx(t), fy(t)], 1), np.full(len(t), 0.9), M_PER_PX, TrackedImportParams())
    assert rec.accepted and rec.trimmed and rec.time_offset_s == pytest.approx(1.0)
    assert rec.n_frames == 46 and rec.n_bridged_gaps == 0
    np.testing.assert_allclose(ee[:, 0], fx(1.0 + np.arange(46) / 30) * M_PER_PX, atol=1e-4)


@pytest.mark.parametrize("seed", range(20))
def test_every_output_frame_lies_between_close_tracked_samples(seed):
    """Random tracks with random dropout runs: each output frame is bracketed by tracked
    samples at most max_gap apart, so nothing is ever bridged over a longer gap."""
    rng = np.random.default_rng(seed)
    params = TrackedImportParams()
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.04, 300))])
    xy = np.stack([fx(t), fy(t)], 1)
    prob = np.full(len(t), 0.9)
    for _ in range(6):
        k = rng.integers(0, len(t))
        prob[k : k + rng.integers(1, 25)] = 0.0
    ee, rec = process_movement("R", t, xy, prob, M_PER_PX, params)
    tracked = t[prob >= params.min_prob]
    if not rec.accepted:
        assert rec.reason == REASON_SHORT
        a, b = longest_stretch(tracked, params.max_gap)
        assert tracked[b - 1] - tracked[a] < params.min_duration
        return
    grid = rec.time_offset_s + np.arange(rec.n_frames) / params.fps
    k = np.clip(np.searchsorted(tracked, grid, side="right"), 1, len(tracked) - 1)
    prev, nxt = tracked[k - 1], tracked[k]
    exact = np.isclose(grid, prev) | np.isclose(grid, nxt)
    assert np.all(exact | ((prev <= grid) & (grid <= nxt) & (nxt - prev <= params.max_gap)))
    assert np.all(np.isfinite(ee)) and rec.duration_s >= params.min_duration


def test_clean_movement_averages_repeats_and_sorts():
    t = np.array([0.0, 0.1, 0.1, 0.3, 0.2, 0.4, 0.4])
    xy = np.array([[1, 1], [2, 2], [4, 6], [7, 7], [5, 5], [0, 0], [9, 9]], float)
    prob = np.array([0.9, 0.9, 0.9, 0.9, 0.9, 0.0, 0.9])
    rec = MovementReport("m")
    track = clean_movement(t, xy, prob, TrackedImportParams(), rec)
    np.testing.assert_array_equal(track.t, [0.0, 0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(track.xy, [[1, 1], [3, 4], [5, 5], [7, 7], [9, 9]])
    assert (rec.n_raw_frames, rec.n_nonmonotonic, rec.n_repeated_timestamps, rec.n_dropouts) == (7, 1, 2, 1)


def test_never_tracked_point_is_rejected():
    t = np.arange(0, 2, 0.02)
    ee, rec = process_movement("Z", t, np.zeros((len(t), 2)), np.zeros(len(t)), M_PER_PX, TrackedImportParams())
    assert ee is None and rec.reason == REASON_NO_POINT and rec.n_dropouts == len(t)


def test_cli_summary_and_bad_parameter(synthetic, tmp_path, capsys):
    assert main([str(synthetic["path"]), "--out", str(tmp_path / "ds")]) == 0
    out = capsys.readouterr().out
    assert "imported 1 of 2 movements" in out
    assert "repeated timestamps averaged: 5" in out
    assert "bridged in imported movements: 5 gaps (7 samples)" in out
    assert f"1: {REASON_SHORT}" in out
    with pytest.raises(InvalidParameter):
        TrackedImportParams(fps=0)
    assert main([str(synthetic["path"]), "--out", str(tmp_path / "ds2"), "--max-gap", "-1"]) == EXIT_BAD_INPUT


def test_missing_column_is_one_clear_line(tmp_path, capsys):
    path = tmp_path / "keypoints.parquet"
    pq.write_table(table_of({"P9_S_01": short_movement()}, drop_column="RWrist.y"), path)
    assert main([str(path), "--out", str(tmp_path / "ds")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "'RWrist.y'" in err[0], err
    assert not (tmp_path / "ds").exists()
    # as a process: exit status 2, no traceback
    proc = subprocess.run(
        [sys.executable, "-m", "pipelines.import_tracked", str(tmp_path / "nowhere"), "--out", str(tmp_path / "ds")],
        capture_output=True, text=True, cwd=ROOT,
    )
    assert proc.returncode == EXIT_BAD_INPUT
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert str(tmp_path / "nowhere") in proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(not (REAL / "keypoints.parquet").is_file(), reason="real reach-to-grasp recordings not present")
def test_real_subset_imports_validates_and_ingests(tmp_path):
    from pipelines.ingest import ingest

    out = tmp_path / "p1_s"
    report = import_tracked(REAL, out, participants=["P1"], object_sizes=["S"])
    assert len(report.records) == 30 and len(report.accepted) >= 25
    info = validate_dataset(out)
    assert info["robot_type"] == "human" and info["fps"] == 30
    assert info["features"][EE_POSITION]["names"] == ["x", "y", "z"]
    ingested = ingest(out)
    assert ingested.kind == "tracked_point"
    demo = np.asarray(ingested.table.column("demo"))
    assert sorted(set(demo.tolist())) == list(range(len(report.accepted)))
    adverbs = pq.read_table(out / ADVERBS).to_pylist()
    assert [a["movement"] for a in adverbs] == sorted(r.movement for r in report.accepted)
    assert [a["episode_index"] for a in adverbs] == list(range(len(adverbs)))
    assert all(a["object_size_m"] == 0.025 and a["participant"] == "P1" for a in adverbs)
    assert pq.read_table(out / IMPORT_REPORT).num_rows == 30
    # frame 0 of each episode is the tracked wrist at Time = time_offset_s, scaled and y-flipped
    raw = pq.read_table(REAL / "keypoints.parquet", columns=["movement", "Time", "RWrist.x", "RWrist.y", "RWrist.prob"]).to_pylist()
    ee_x, ee_y = np.asarray(ingested.table.column("ee_x")), np.asarray(ingested.table.column("ee_y"))
    for rec in report.accepted:
        first = np.nonzero(demo == rec.episode_index)[0][0]
        at = [r for r in raw if r["movement"] == rec.movement and r["Time"] == rec.time_offset_s and r["RWrist.prob"] >= 0.1]
        assert at
        assert ee_x[first] / rec.m_per_px == pytest.approx(np.mean([r["RWrist.x"] for r in at]), rel=1e-5)
        assert -ee_y[first] / rec.m_per_px == pytest.approx(np.mean([r["RWrist.y"] for r in at]), rel=1e-5)
        assert rec.duration_s >= 1.0 and rec.n_frames == np.sum(demo == rec.episode_index)


def test_a_tracked_dataset_learns_with_a_report_and_no_plans(synthetic, tmp_path):
    """make learn on tracked points (a person, no robot): every stage runs, exit 0, and the
    report and the recording say there is no robot to plan with instead of failing on it."""
    import json

    from pipelines.learn import main as learn

    assert learn([str(synthetic["out"]), "--artifacts", str(tmp_path / "art"), "--reports", str(tmp_path / "reports")]) == 0
    folder = tmp_path / "reports" / synthetic["out"].name
    html = (folder / "index.html").read_text()
    assert 'id="no-plans"' in html and "of tracked points (no robot)" in html
    assert (folder / f"{synthetic['out'].name}.rrd").stat().st_size > 0
    metrics = json.loads((tmp_path / "art" / "metrics.json").read_text())
    assert metrics["spatial"] is False and metrics["object_distance_correlation_after"] is None
