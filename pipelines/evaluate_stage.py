"""Stage `evaluate`: the figures of SPEC section 8 for the dataset just learned.

evaluation.parquet holds one row per demo and method: the leave-one-out contact error (the
plan from the other demos, for this demo's object point) of the joint RBF alone, the blend with
the thesis's skew IK and the blend with our frame-by-frame IK. With ground truth (synthetic
data) the error is measured to the true object point and the markers are scored; without it,
to the demo's own object point (its reproduction). metrics.json holds the summary: marker
precision / recall / F1 at +-50 ms, correlations before and after alignment, the canonical
peak speed, and the medians of the contact errors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from pipelines.evaluate import time_figures
from pipelines.evaluate_plans import BLEND_OF, METHODS, contact_error, plan_ee, truth_points
from pipelines.io import arrow_of
from pipelines.plan import PlanParams, Skill, make_plan
from schemas.artifacts import EVALUATION
from schemas.dataset import GROUND_TRUTH


def evaluate(dataset: Path, artifacts: Path) -> tuple[pa.Table, dict, dict]:
    """(evaluation table, its metadata, metrics) of the artifacts learned from `dataset`."""
    has_truth = (Path(dataset) / GROUND_TRUTH).is_file()
    f = time_figures(artifacts, dataset)
    rows = {"demo": [], "method": [], "contact_error": []}
    skill = Skill.load(artifacts) if Skill.plannable(artifacts) else None
    truth = truth_points(dataset) if has_truth else {}
    spatial = skill is not None and len(skill.demos) >= 2 and np.all(np.isfinite(skill.points))
    if spatial:
        for i, d in enumerate(skill.demos):
            target = truth.get(d, skill.points[i])
            plans = {b: make_plan(skill, target, PlanParams(blend=b), exclude=d) for b in dict.fromkeys(BLEND_OF[m] for m in METHODS)}
            for method in METHODS:
                ee, _ = plan_ee(skill, target, method, plan=plans[BLEND_OF[method]])
                rows["demo"].append(d)
                rows["method"].append(method)
                rows["contact_error"].append(contact_error(skill, ee, target))
    schema = EVALUATION.arrow_schema([])
    table = pa.Table.from_arrays(
        [
            arrow_of(np.asarray(rows["demo"], np.int32), pa.int32()),
            pa.array(rows["method"], pa.string()),
            arrow_of(np.asarray(rows["contact_error"], float), pa.float64()),
        ],
        schema=schema,
    )
    metrics = {
        "ground_truth": has_truth,
        "correlation_before": f.correlation_before,
        "correlation_after": f.correlation_after,
        "correlation_signal": "hand excursion (distance of the end effector from its start position)",
        "object_distance_correlation_before": f.object_distance_before,
        "object_distance_correlation_after": f.object_distance_after,
        "peak_speed_canonical": f.peak_speed_canonical,
        "peak_speed_demos_mean": f.peak_speed_demos_mean,
        "contact_error_reference": "true object point" if has_truth else "the demo's own object point (reproduction)",
        "spatial": bool(spatial),
    }
    if has_truth:
        for label, score in (("candidates", f.candidates), ("chosen", f.chosen)):
            metrics[f"{label}_precision"] = score.precision
            metrics[f"{label}_recall"] = score.recall
            metrics[f"{label}_f1"] = score.f1
    for method in METHODS:
        values = [e for m, e in zip(rows["method"], rows["contact_error"]) if m == method]
        if values:
            metrics[f"loo_contact_error_median_{method}"] = float(np.median(values))
            metrics[f"loo_contact_error_max_{method}"] = float(np.max(values))
    return table, {"reference": metrics["contact_error_reference"]}, metrics
