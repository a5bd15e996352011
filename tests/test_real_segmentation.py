"""The real-recordings segmentation bench: label matching on a hand-made case, and segmentation
running on every movement of a real subset (P1, cube S)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from bench.real_segmentation import evaluate, failed, match_movement, nearest_offset, summarize

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real" / "reach_to_grasp"


def test_nearest_offset_is_signed_and_nan_without_candidates():
    assert nearest_offset(np.array([0.5, 1.0, 2.0]), 1.1) == pytest.approx(-0.1)
    assert nearest_offset(np.array([2.0, 0.5, 1.3]), 1.1) == pytest.approx(0.2)
    assert math.isnan(nearest_offset(np.empty(0), 1.0))


def test_matching_gives_known_fractions_and_offsets():
    # labels: onset 1.0 s, end 2.0 s in every movement
    a = match_movement("a", [0.8, 3.0], [2.1, 4.0], 1.0, 2.0)  # begin -0.2 (hit), end +0.1 (hit)
    b = match_movement("b", [0.6], [2.25], 1.0, 2.0)  # begin -0.4 (miss), end +0.25 (hit)
    c = match_movement("c", [1.1, 0.0], [2.5, 3.0], 1.0, 2.0)  # begin +0.1 (hit), end +0.5 (miss)
    d = match_movement("d", [0.75], [], 1.0, 2.0)  # begin -0.25 (hit), no end
    e = failed("e", "rejected at import: too short")
    assert (a.hit, b.hit, c.hit, d.hit, e.hit) == (True, False, False, False, False)
    assert d.ran is False and d.reason == "no end candidate" and d.n_begins == 1 and d.n_ends == 0
    s = summarize([a, b, c, d, e])
    assert s.n == 5 and s.n_ran == 3
    assert s.both == pytest.approx(1 / 5)
    assert s.begin == pytest.approx(3 / 5)  # a, c, d
    assert s.end == pytest.approx(2 / 5)  # a, b
    assert s.median_begin_offset == pytest.approx(-0.225)  # median of -0.2, -0.4, +0.1, -0.25
    assert s.median_end_offset == pytest.approx(0.25)  # median of +0.1, +0.25, +0.5
    assert s.median_n_begins == 2 and s.median_n_ends == 2  # over a, b, c


@pytest.mark.slow
@pytest.mark.skipif(not (REAL / "keypoints.parquet").is_file(), reason="real reach-to-grasp recordings not present")
def test_real_subset_segments_every_movement(tmp_path):
    from pipelines.import_tracked import IMPORT_REPORT, import_tracked
    from schemas.artifacts import CANDIDATES

    dataset = tmp_path / "rtg_P1_S"
    report = import_tracked(REAL, dataset, participants=["P1"], object_sizes=["S"])
    assert len(report.records) == 30
    matches, facts = evaluate(dataset, tmp_path / "artifacts", REAL)
    assert len(matches) == 30
    not_ran = [(m.movement, m.reason) for m in matches if not m.ran]
    assert not_ran == []
    # straight from the candidates table: a begin and an end for every imported episode
    c = pq.read_table(tmp_path / "artifacts" / CANDIDATES.file).to_pydict()
    episodes = pq.read_table(dataset / IMPORT_REPORT).column("episode_index").to_pylist()
    for k in episodes:
        kinds = {kind for demo, kind in zip(c["demo"], c["kind"]) if demo == k}
        assert kinds == {"begin", "end"}, k
    s = summarize(matches)
    assert all(math.isfinite(x) for x in (s.median_begin_offset, s.median_end_offset))
