"""The Rerun recording of a learned skill: written offline and atomically, read back with Rerun's own reader."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipelines.recording import plan_object_points, record
from pipelines.runner import run
from pipelines.stages import default_stages

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    art = tmp_path_factory.mktemp("art")
    run(default_stages(), ROOT / "datasets" / "leonardo_button_press", art)
    out = tmp_path_factory.mktemp("rrd")
    start = time.perf_counter()
    path = record(art, out, "button", plan_points=3)
    elapsed = time.perf_counter() - start

    from rerun.experimental import RrdReader

    reader = RrdReader(path)
    chunks = list(reader.stream())
    return art, out, path, elapsed, reader, chunks


def _entities(chunks) -> set[str]:
    return {c.entity_path for c in chunks}


def _column(chunks, entity: str, component: str) -> list:
    values = []
    for c in chunks:
        if c.entity_path == entity:
            batch = c.to_record_batch()
            if component in batch.schema.names:
                values.extend(batch.column(component).to_pylist())
    return values


@pytest.mark.slow
def test_recording_is_written_atomically_small_and_fast(recorded):
    _, out, path, elapsed, reader, _ = recorded
    assert path == out / "button.rrd" and path.is_file()
    assert [p.name for p in out.iterdir()] == ["button.rrd"]  # no temporary file left behind
    assert path.stat().st_size < 20 * 2**20
    assert elapsed < 15  # < 5 s on an idle 2-core machine; slack for a loaded test run
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1  # the default blueprint travels with the recording


@pytest.mark.slow
def test_recording_holds_the_entities_and_timelines(recorded):
    art, _, _, _, _, chunks = recorded
    demos = [str(d) for d in pd.unique(pd.read_parquet(art / "demos.parquet")["demo"])]
    joints = [c for c in pd.read_parquet(art / "aligned.parquet").columns
              if c not in ("demo", "tau", "t", "speed") and not c.startswith(("ee_", "rel_"))]
    entities = _entities(chunks)
    timelines = set().union(*(c.timeline_names for c in chunks))
    assert {"demo_time", "tau"} <= timelines

    expected = {"/world/objects", "/world/canonical/ee_path", "/canonical/speed",
                "/objectivity/sigma_abs", "/objectivity/sigma_obj", "/objectivity/upsilon"}
    for d in demos:
        expected |= {f"/demos/{d}/joints/{j}" for j in joints}
        expected |= {f"/demos/{d}/msv", f"/demos/{d}/msv/c", f"/demos/{d}/msv/ck",
                     f"/demos/{d}/candidates/begin", f"/demos/{d}/candidates/end",
                     f"/demos/{d}/markers/begin", f"/demos/{d}/markers/end",
                     f"/world/demos/{d}/ee_path", f"/aligned/{d}/speed", f"/unaligned/{d}/speed"}
    for k in range(3):
        expected |= {f"/world/plans/{k}/ee_path", f"/world/plans/{k}/robot", f"/world/plans/{k}/object"}
    assert expected <= entities, sorted(expected - entities)
    assert len([e for e in entities if e.startswith("/world/demos/") and e.endswith("/ee_path")]) == len(demos)
    assert not any(e.startswith("/world/plans/3") for e in entities)

    # time series live on the right timelines
    for c in chunks:
        if c.entity_path.startswith(("/objectivity/", "/aligned/", "/canonical/")) and not c.is_static:
            assert "tau" in c.timeline_names
        if c.entity_path.startswith("/demos/") and not c.is_static:
            assert "demo_time" in c.timeline_names


@pytest.mark.slow
def test_recording_values_match_the_artifacts(recorded):
    art, _, _, _, _, chunks = recorded
    obj = pd.read_parquet(art / "objectivity.parquet")
    upsilon = np.asarray(_column(chunks, "/objectivity/upsilon", "Scalars:scalars"), float).ravel()
    assert len(upsilon) == len(obj)
    assert np.all((upsilon >= 0) & (upsilon <= 1))
    np.testing.assert_allclose(np.sort(upsilon), np.sort(obj["upsilon"].to_numpy()), atol=1e-12)

    demos = pd.read_parquet(art / "demos.parquet")
    d0 = demos[demos["demo"] == demos["demo"].iloc[0]]
    path = _column(chunks, f"/world/demos/{d0['demo'].iloc[0]}/ee_path", "LineStrips3D:strips")
    assert len(path) == 1 and len(path[0]) == 1
    np.testing.assert_allclose(np.asarray(path[0][0]), d0.sort_values("t")[["ee_x", "ee_y", "ee_z"]].to_numpy(),
                               atol=1e-6)

    from pipelines.io import read_metadata

    meta = read_metadata(art / "candidates.parquet")
    label = str(d0["demo"].iloc[0])
    ck = np.asarray(_column(chunks, f"/demos/{label}/msv/ck", "Scalars:scalars"), float).ravel()
    np.testing.assert_allclose(ck, meta["thresholds"][label]["ck"])
    n_chosen = (pd.read_parquet(art / "markers.parquet")["demo"] == d0["demo"].iloc[0]).sum()
    assert len(_column(chunks, f"/demos/{label}/markers/begin", "Scalars:scalars")) == n_chosen

    points = _column(chunks, "/world/objects", "Points3D:positions")
    assert len(points) == 1  # one static row holding every demo's object point
    assert np.asarray(points[0], float).shape == (demos["demo"].nunique(), 3)

    strips = _column(chunks, "/world/plans/0/robot", "LineStrips3D:strips")
    assert len(strips) > 1
    from pipelines.plan import Skill

    n_links = Skill.load(art).robot.model.njoints - 1
    assert all(len(row) == 1 and len(row[0]) >= n_links for row in strips)  # one polyline of joint origins per tau


def test_plan_object_points_are_the_centroid_then_midpoints():
    P = np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]])
    pts = plan_object_points(P, 3)
    np.testing.assert_allclose(pts[0], [0.5, 0.5, 0.5])
    np.testing.assert_allclose(pts[1], [0.25, 0.25, 0.25])
    np.testing.assert_allclose(pts[2], [1.25, 0.25, 0.25])
    assert plan_object_points(P, 0).shape == (0, 3)


@pytest.mark.slow
def test_recording_without_plans(recorded, tmp_path):
    art = recorded[0]
    path = record(art, tmp_path, "noplans", plan_points=0)
    from rerun.experimental import RrdReader

    entities = _entities(RrdReader(path).stream())
    assert "/objectivity/upsilon" in entities and not any(e.startswith("/world/plans") for e in entities)
    assert any(e.startswith("/demos/") and "/joints/" in e for e in entities)
