"""python -m bench.time_options: each option of the time analysis, on and off, on the same data.

Every row runs the DAG on all six shipped datasets with one parameter changed from the default
mode (or from the thesis mode), and sums the figures over the datasets: candidate recall and
precision, chosen-marker F1 (+-50 ms, against the generator's ground truth), the worst of the
datasets' correlations after alignment (hand excursion; the figure holds per dataset), and the
worst canonical peak-speed ratio.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from pipelines.evaluate import time_figures
from pipelines.metrics import EMPTY
from pipelines.runner import run
from pipelines.stages import default_params, default_stages
from bench.table import print_table
from schemas.errors import SkillError

ROOT = Path(__file__).resolve().parents[1]
DATASETS = (
    "leonardo_button_press",
    "leonardo_button_press_3d",
    "leonardo_slide",
    "leonardo_swat",
    "leonardo_ball_lift",
    "panda_button_press",
)


BENCH_MAX_NODES = 200_000  # the exact joint search gives up past this (many extra candidates)


def variants() -> list[tuple[str, str, dict]]:
    seg, sel, ali = default_params("default")
    sel = replace(sel, max_nodes=BENCH_MAX_NODES)
    tseg, tsel, tali = default_params("thesis")
    return [
        ("default (all chosen options)", "default", {}),
        ("thesis mode (SPEC 4-6 exactly)", "thesis", {}),
        ("thesis mode + our refinement", "thesis", {"segment": replace(tseg, refine=True)}),
        ("default, refinement off", "default", {"segment": replace(seg, refine=False)}),
        ("default, refine by speed edge only", "default", {"segment": replace(seg, refine_fit="speed")}),
        ("default, one threshold scale", "default", {"segment": replace(seg, scales=1)}),
        ("default + dynamic c", "default", {"segment": replace(seg, dynamic_c=True)}),
        ("default + direction-change candidates", "default", {"segment": replace(seg, direction_change=True)}),
        ("default + joint-extrema candidates", "default", {"segment": replace(seg, joint_extrema=True)}),
        ("default, MSV of measured end effector", "default", {"segment": replace(seg, source="ee")}),
        ("default, MSV of joints", "default", {"segment": replace(seg, source="joint")}),
        ("default, weighted joint + end-effector MSV", "default", {"segment": replace(seg, source="ee+joint")}),
        ("default + weighted tactile term", "default", {"segment": replace(seg, tactile="weighted")}),
        ("default + thesis tactile term", "default", {"segment": replace(seg, tactile="thesis")}),
        ("default, summed ranking (not joint)", "default", {"selection": replace(sel, joint=False)}),
        ("default, no warp cost", "default", {"selection": replace(sel, warp_weight=0.0)}),
        ("default, no coverage reward", "default", {"selection": replace(sel, coverage_weight=0.0)}),
        ("default, no rest term", "default", {"selection": replace(sel, rest_weight=0.0)}),
        ("default, N = N_min (no size search)", "default", {"selection": replace(sel, n_segments=None)}),
        ("default, no peak knots", "default", {"alignment": replace(ali, peak_knots=False)}),
    ]


def evaluate(mode: str, overrides: dict, work: Path) -> dict:
    overrides = {"selection": replace(default_params(mode)[1], max_nodes=BENCH_MAX_NODES), **overrides}
    cand, chosen, corr, ratios = EMPTY, EMPTY, [], []
    for name in DATASETS:
        out = work / name
        run(default_stages(mode, **overrides), ROOT / "datasets" / name, out, force=True)
        f = time_figures(out, ROOT / "datasets" / name)
        cand, chosen = cand + f.candidates, chosen + f.chosen
        corr.append(f.correlation_after)
        ratios.append(f.peak_speed_canonical / f.peak_speed_demos_mean)
    return {
        "cand_recall": cand.recall,
        "cand_precision": cand.precision,
        "f1": chosen.f1,
        "worst_corr": min(corr),
        "worst_peak": max(ratios, key=lambda r: abs(1 - r)),
    }


def rows(verbose: bool = False) -> list[tuple[str, str, str]]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, mode, overrides in variants():
            t0 = time.perf_counter()
            try:
                r = evaluate(mode, overrides, Path(tmp) / "run")
            except SkillError as exc:  # e.g. the exact joint search gave up on too many candidates
                out.append((label, f"failed: {str(exc).splitlines()[0][:100]}", f"{time.perf_counter() - t0:.1f} s"))
                if verbose:
                    print(*out[-1], sep="  ", flush=True)
                continue
            out.append(
                (
                    label,
                    f"cand R {r['cand_recall']:.3f} P {r['cand_precision']:.3f} | chosen F1 {r['f1']:.3f} | worst corr {r['worst_corr']:.3f} | worst peak ratio {r['worst_peak']:.2f}",
                    f"{time.perf_counter() - t0:.1f} s",
                )
            )
            if verbose:
                print(*out[-1], sep="  ", flush=True)
    return out


def main() -> int:
    print_table(rows(verbose="-v" in sys.argv), "time analysis, 6 datasets, tolerance 50 ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
