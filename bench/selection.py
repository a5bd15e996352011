"""python -m bench.selection: timings of the marker selection (pipelines/select.py, SPEC section 5).

Synthetic demos (pipelines.select.synthetic_demos): 4 true minimum-jerk velocity bumps per demo
with random timing, plus false candidate segments (a bump split by a dip, or a small spurious bump
in a rest), candidates jittered by +-0.02 s; N = 4 segments chosen (N_min when a demo has 4
candidate segments). The fast default mode is timed beside plain enumeration of the same
objective (brute force, only where its estimated time, from the count of choice pairs, is a few
seconds), the exact joint search, and the thesis mode on small cases.
"""

from __future__ import annotations

import time

import numpy as np

from pipelines.select import SelectParams, select, select_brute_force, synthetic_demos, valid_choices
from schemas.errors import InvalidParameter
from bench.table import print_table

DEMOS = (3, 6, 10, 12)
SEGMENTS = (4, 8, 12)
N_TRUE = 4
BRUTE_LIMIT_S = 5.0
THESIS_LIMIT_S = 60.0
JOINT_MAX_ELEMENTS = 1.5e7  # pair-matrix entries the joint search may hold (8 bytes each)


def _case(n_demos: int, n_cands: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    demos, truth = synthetic_demos(rng, n_demos, N_TRUE, [n_cands - N_TRUE] * n_demos)
    return demos, truth


def _best_time(fn, repeats: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _recovered(sel, truth, tol=0.05) -> int:
    return sum(
        len(m) == len(truth[d]) and bool(np.all(np.abs(np.ravel(m) - np.ravel(truth[d])) < tol)) for d, m in sel.markers.items()
    )


def _choice_counts(demos, n):
    return [len(valid_choices(d.begins, d.ends, n)) for d in demos]


def _pairs(sizes) -> float:
    s = np.asarray(sizes, dtype=float)
    return float((s.sum() ** 2 - (s * s).sum()) / 2)


def scaling_rows() -> list[tuple[str, str, str]]:
    rows = []
    p = SelectParams(n_segments=N_TRUE)
    pj = SelectParams(n_segments=N_TRUE, joint=True)
    demos, _ = _case(6, 8)  # calibrate brute force: choice pairs per second
    t_cal, _ = _best_time(lambda: select_brute_force(demos, p), repeats=1)
    rate = _pairs(_choice_counts(demos, N_TRUE)) / t_cal
    for D in DEMOS:
        for M in SEGMENTS:
            demos, truth = _case(D, M)
            sizes = _choice_counts(demos, N_TRUE)
            pairs = _pairs(sizes)
            select(demos, p)  # warm-up
            t_fast, fast = _best_time(lambda: select(demos, p))
            est = pairs / rate
            if est <= BRUTE_LIMIT_S:
                t_brute, brute = _best_time(lambda: select_brute_force(demos, p), repeats=1)
                same = brute.markers == fast.markers
                brute_txt = f"brute {t_brute:.3f} s ({'same' if same else 'DIFFERENT'})"
            else:
                brute_txt = f"brute skipped (> {BRUTE_LIMIT_S:.0f} s est. {est:.0f} s)"
            if pairs <= JOINT_MAX_ELEMENTS:
                try:
                    t_joint, joint = _best_time(lambda: select(demos, pj), repeats=1)
                    joint_txt = f"joint {t_joint:.2f} s, {int(joint.stats.get('bnb_nodes', 0))} nodes, {_recovered(joint, truth)}/{D} true"
                except InvalidParameter:
                    joint_txt = "joint gave up (max_nodes)"
            else:
                joint_txt = f"joint skipped ({pairs:.1e} pair entries)"
            rows.append(
                (
                    f"default, {D} demos x {M} candidate segments, N = {N_TRUE}",
                    f"{t_fast * 1000:.1f} ms, {_recovered(fast, truth)}/{D} true; {sum(sizes)} choices, {pairs:.1e} pairs",
                    f"{brute_txt}; {joint_txt}" + ("; goal < 1 s" if (D, M) == (10, 8) else ""),
                )
            )
    return rows


def thesis_rows() -> list[tuple[str, str, str]]:
    rows = []
    per_comparison = None
    for D, M, n in ((3, 3, 3), (4, 4, 3), (6, 4, 4), (6, 5, 4), (6, 6, 4)):
        rng = np.random.default_rng(1)
        n_true = n
        demos, truth = synthetic_demos(rng, D, n_true, [0] + [M - n_true] * (D - 1))  # demo 0 sets N_min = n
        sizes = _choice_counts(demos, n)
        pairs = _pairs(sizes)
        p = SelectParams(mode="thesis")
        est = pairs * per_comparison if per_comparison else 0.0
        if est > THESIS_LIMIT_S:
            rows.append((f"thesis, {D} demos x <= {M} candidate segments, N = {n}", "-", f"skipped (> {THESIS_LIMIT_S:.0f} s est. {est:.0f} s, {pairs:.1e} comparisons)"))
            continue
        t_thesis, sel = _best_time(lambda: select(demos, p), repeats=1)
        per_comparison = t_thesis / max(pairs, 1.0)
        pd = SelectParams(n_segments=n)
        t_def, dsel = _best_time(lambda: select(demos, pd))
        if pairs <= 2e3:
            t_plain, plain = _best_time(lambda: select_brute_force(demos, p), repeats=1)
            plain_txt = f"plain per-comparison enumeration {t_plain:.2f} s ({'same' if plain.markers == sel.markers else 'DIFFERENT'})"
        else:
            plain_txt = "plain enumeration skipped"
        rows.append(
            (
                f"thesis, {D} demos x <= {M} candidate segments, N = {n}",
                f"{t_thesis:.2f} s, {_recovered(sel, truth)}/{D} true; {pairs:.0f} comparisons",
                f"{plain_txt}; default {t_def * 1000:.1f} ms, {_recovered(dsel, truth)}/{D} true",
            )
        )
    return rows


def rows() -> list[tuple[str, str, str]]:
    return scaling_rows() + thesis_rows()


if __name__ == "__main__":  # python -m bench.selection: this section alone (python -m bench runs them all)
    print_table(rows())
