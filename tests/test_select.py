"""Choosing the true markers (pipelines/select.py, SPEC section 5, thesis 5.2)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import PchipInterpolator

from pipelines import select as S
from pipelines.select import (
    DemoCandidates,
    SelectParams,
    greedy_chain,
    running_total_valid,
    select,
    select_brute_force,
    synthetic_demos,
    thesis_pair_score,
    valid_choices,
)
from schemas.errors import InvalidParameter


def _enumerate(begins, ends, n):
    """Straightforward: every n-subset of begins x every n-subset of ends, kept if the running-total test passes."""
    return [
        (bi, ej)
        for bi in itertools.combinations(range(len(begins)), n)
        for ej in itertools.combinations(range(len(ends)), n)
        if running_total_valid(begins, ends, bi, ej)
    ]


def _recovered(sel, truth, tol=0.05):
    return sum(
        len(m) == len(truth[d]) and bool(np.all(np.abs(np.ravel(m) - np.ravel(truth[d])) < tol)) for d, m in sel.markers.items()
    )


def _random_demo(rng, demo, n_begins, n_ends, T=3.0, dt=0.01, channels=2):
    t = np.arange(int(round(T / dt)) + 1) * dt
    sig = np.cumsum(rng.normal(size=(len(t), channels)), axis=0) * 0.01
    b = np.sort(rng.uniform(0.0, T, n_begins))
    e = np.sort(rng.uniform(0.0, T, n_ends))
    return DemoCandidates(demo=demo, t=t, signal=sig, begins=b, ends=e)


# ---------------------------------------------------------------------------------------------
# valid choices


def test_valid_choices_hand_cases():
    # b e b e: one choice of two segments; three of one segment (incl. [b1, e2] across the middle)
    assert valid_choices([0.0, 2.0], [1.0, 3.0], 2) == [((0, 1), (0, 1))]
    assert valid_choices([0.0, 2.0], [1.0, 3.0], 1) == [((0,), (0,)), ((0,), (1,)), ((1,), (1,))]
    # an end before every begin can never be chosen
    assert all(0 not in ej for _, ej in valid_choices([1.0, 3.0], [0.5, 2.0, 4.0], 2))
    # two begins in a row without an end between: no choice of 2 uses both before an end
    assert valid_choices([0.0, 1.0], [2.0, 3.0], 2) == []
    # a begin and an end at the same time are not ordered: invalid
    assert valid_choices([1.0], [1.0], 1) == []
    assert valid_choices([0.0], [1.0], 0) == []


def test_greedy_chain_never_overlaps():
    """A single demo's candidates are taken as chosen: they must read b1 < e1 < b2 < ...
    (pairing begins with ends by position gave (0, 2) and (1, 3), two overlapping segments)."""
    assert greedy_chain([0.0, 1.0], [2.0, 3.0]) == [(0.0, 2.0)]
    assert greedy_chain([0.0, 2.5], [1.0, 2.0, 3.0]) == [(0.0, 1.0), (2.5, 3.0)]
    assert greedy_chain([1.0], [0.5]) == []


def test_fig_5_1_true_segment_holds_a_false_end_then_a_false_begin():
    # true segment [0.5, 3.0]; a false end at 1.6 and a false begin at 1.8 inside it (a dip)
    begins, ends = [0.5, 1.8, 4.0], [1.6, 3.0, 5.0]
    n1 = valid_choices(begins, ends, 1)
    assert ((0,), (1,)) in n1  # b1 .. e2 spans the false pair: must be a valid choice
    two = valid_choices(begins, ends, 2)
    assert ((0, 2), (1, 2)) in two  # the true segments [0.5, 3.0] and [4.0, 5.0]
    assert ((0, 1), (0, 1)) in two  # the split one is valid too (selection decides)
    assert not running_total_valid(begins, ends, (0, 1), (1, 2))  # b1 b2 e2 e3: a begin before its end
    assert not running_total_valid(begins, ends, (1, 2), (0, 2))  # e1 before any begin (Fig 5-2)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.integers(0, 30), min_size=0, max_size=7),
    st.lists(st.integers(0, 30), min_size=0, max_size=7),
    st.integers(1, 4),
)
def test_valid_choices_equal_the_running_total_enumeration(bs, es, n):
    begins, ends = sorted(x / 10 for x in bs), sorted(x / 10 for x in es)
    got = valid_choices(begins, ends, n)
    want = _enumerate(begins, ends, n)
    assert sorted(got) == sorted(want)
    assert len(set(got)) == len(got)
    # the dynamic-programming count used by the fast search agrees
    ii, jj = S._intervals(np.array(begins), np.array(ends))
    if len(ii):
        comp = S._chain_matrix(np.array(begins), np.array(ends), ii, jj)
        counts, total = S._counts(comp, n)
        assert total == len(want)
        for k in range(n):  # count[k, I]: choices whose k-th interval is I
            for p in range(len(ii)):
                assert counts[k, p] == sum(1 for bi, ej in want if (bi[k], ej[k]) == (ii[p], jj[p]))
    else:
        assert want == []


# ---------------------------------------------------------------------------------------------
# thesis comparison


def test_thesis_pair_score_identical_demos_is_one():
    rng = np.random.default_rng(3)
    demos, truth = synthetic_demos(rng, 1, 3, [1])
    d = demos[0]
    assert thesis_pair_score(d, truth[0], d, truth[0]) == pytest.approx(1.0, abs=1e-12)
    # and any other valid choice of the same demo against itself
    bi, ej = valid_choices(d.begins, d.ends, 2)[0]
    m = [(d.begins[i], d.ends[j]) for i, j in zip(bi, ej)]
    assert thesis_pair_score(d, m, d, m) == pytest.approx(1.0, abs=1e-12)


def test_thesis_pair_score_symmetric_bounded_and_constant_channel_zero():
    rng = np.random.default_rng(4)
    (a, b), truth = synthetic_demos(rng, 2, 2, [0, 1])
    s_ab = thesis_pair_score(a, truth[0], b, truth[1])
    s_ba = thesis_pair_score(b, truth[1], a, truth[0])
    assert s_ab == pytest.approx(s_ba, abs=1e-12)
    assert 0.5 < s_ab <= 1.0  # true markers of similar demos align well
    # a constant extra channel contributes 0 to the mean over channels
    def with_const(d):
        return DemoCandidates(d.demo, d.t, np.hstack([d.signal, np.ones((len(d.t), 1))]), d.begins, d.ends)

    C = a.signal.shape[1]
    s3 = thesis_pair_score(with_const(a), truth[0], with_const(b), truth[1])
    assert s3 == pytest.approx(s_ab * C / (C + 1), abs=1e-12)


def test_warp_is_pchip_monotone_and_maps_zero_to_zero():
    rng = np.random.default_rng(5)
    for _ in range(50):
        n = int(rng.integers(1, 5))
        ma = np.sort(rng.uniform(0.05, 5.0, 2 * n))
        mb = np.sort(rng.uniform(0.05, 5.0, 2 * n))
        avg = 0.5 * (ma + mb)
        for m in (ma, mb):
            w = S.warp_function(m, avg)
            assert isinstance(w, PchipInterpolator)
            assert w(0.0) == pytest.approx(0.0, abs=1e-15)
            np.testing.assert_allclose(w(m), avg, atol=1e-12)
            x = np.linspace(0.0, m[-1], 4001)
            assert np.all(np.diff(w(x)) >= -1e-12)  # warped time never runs backwards
            # the batched PCHIP of select() is scipy's, to rounding
            xk, yk = S._warp_knots(m, avg)
            np.testing.assert_allclose(S._pchip_eval(xk[None], yk[None], x[None])[0], w(x), rtol=0, atol=1e-12)
    # a marker at 0 s: 0 -> 0 wins
    w = S.warp_function([0.0, 1.0], [0.2, 1.2])
    assert w(0.0) == 0.0 and w(1.0) == pytest.approx(1.2)


def test_thesis_batched_comparison_equals_thesis_pair_score():
    rng = np.random.default_rng(6)
    demos, _ = synthetic_demos(rng, 2, 2, [1, 2])
    a, b = demos
    ca, cb = valid_choices(a.begins, a.ends, 2), valid_choices(b.begins, b.ends, 2)
    ma = np.array([np.ravel([(a.begins[i], a.ends[j]) for i, j in zip(*c)]) for c in ca])
    mb = np.array([np.ravel([(b.begins[i], b.ends[j]) for i, j in zip(*c)]) for c in cb])
    A = np.repeat(ma, len(mb), 0)
    B = np.tile(mb, (len(ma), 1))
    avg = 0.5 * (A + B)
    ra, na = S._warp_resample_batch(a, A, avg, 0.01)
    rb, _ = S._warp_resample_batch(b, B, avg, 0.01)
    got = S._pearson_batch(ra, rb, na)
    want = [thesis_pair_score(a, x, b, y, 0.01) for x, y in zip(A, B)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# select == plain enumeration


def _assert_same(fast, brute, top_k):
    assert fast.n_segments == brute.n_segments
    assert fast.markers == brute.markers
    fc = {c.demo: c for c in fast.choices if c.chosen}
    bc = {c.demo: c for c in brute.choices if c.chosen}
    assert fc.keys() == bc.keys()
    for d in fc:
        assert fc[d].score == pytest.approx(bc[d].score, rel=1e-9, abs=1e-9)
        # the fast top-k are the k best of the full enumeration
        f = [c.score for c in fast.choices if c.demo == d]
        b = sorted((c.score for c in brute.choices if c.demo == d), reverse=True)[: len(f)]
        np.testing.assert_allclose(f, b, rtol=1e-9, atol=1e-9)
        assert len(f) == min(top_k, len([c for c in brute.choices if c.demo == d]))
    for n in fast.size_scores:
        assert fast.size_scores[n] == pytest.approx(brute.size_scores[n], rel=1e-9, abs=1e-9)


def _random_case(rng):
    D = int(rng.integers(3, 6))
    if rng.random() < 0.5:
        n_true = int(rng.integers(1, 4))
        demos, _ = synthetic_demos(rng, D, n_true, [int(x) for x in rng.integers(0, 3, D)], channels=int(rng.integers(1, 4)))
    else:
        demos = [_random_demo(rng, d, int(rng.integers(3, 7)), int(rng.integers(3, 7))) for d in range(D)]
    return demos


def test_default_per_demo_equals_brute_force():
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 30:
        demos = _random_case(rng)
        nmin = min(d.n_candidates for d in demos)
        n = int(rng.integers(1, min(nmin, 4) + 1))
        if any(not valid_choices(d.begins, d.ends, n) for d in demos):
            continue
        p = SelectParams(n_segments=n, warp_weight=float(rng.uniform(0, 1)), top_k=int(rng.integers(1, 6)))
        _assert_same(select(demos, p), select_brute_force(demos, p), p.top_k)
        checked += 1


def test_default_joint_equals_brute_force():
    rng = np.random.default_rng(12)
    checked = 0
    while checked < 25:
        demos = _random_case(rng)[: int(rng.integers(3, 5))]
        nmin = min(d.n_candidates for d in demos)
        n = int(rng.integers(1, min(nmin, 3) + 1))
        sizes = [len(valid_choices(d.begins, d.ends, n)) for d in demos]
        if 0 in sizes or np.prod(sizes, dtype=float) > 3e5:
            continue
        p = SelectParams(n_segments=n, joint=True, warp_weight=float(rng.uniform(0, 1)), top_k=3)
        fast, brute = select(demos, p), select_brute_force(demos, p)
        _assert_same(fast, brute, p.top_k)
        checked += 1


def test_default_auto_size_equals_brute_force_and_finds_the_true_count():
    for seed in range(4):
        rng = np.random.default_rng(40 + seed)
        n_true = 2 + seed % 2
        demos, truth = synthetic_demos(rng, 4, n_true, [1, 1, 2, 1])
        for joint in (False, True):
            p = SelectParams(n_segments="auto", joint=joint)
            fast = select(demos, p)
            if not joint:
                _assert_same(fast, select_brute_force(demos, p), p.top_k)
            if joint:  # the true count, N_min being larger
                assert min(d.n_candidates for d in demos) > n_true
                assert fast.n_segments == n_true
                assert _recovered(fast, truth) == 4
            assert set(fast.size_scores) == set(range(1, min(d.n_candidates for d in demos) + 1))


def test_thesis_select_equals_plain_enumeration():
    for seed in range(3):
        rng = np.random.default_rng(20 + seed)
        demos, _ = synthetic_demos(rng, 3, 2, [0, 1, 2])
        p = SelectParams(mode="thesis")
        fast, brute = select(demos, p), select_brute_force(demos, p)
        assert fast.markers == brute.markers
        assert len(fast.choices) == len(brute.choices) == sum(len(valid_choices(d.begins, d.ends, fast.n_segments)) for d in demos)
        for x, y in zip(fast.choices, brute.choices):
            assert (x.demo, x.begins, x.ends, x.chosen) == (y.demo, y.begins, y.ends, y.chosen)
            assert x.score == pytest.approx(y.score, abs=1e-9)


def test_thesis_scores_are_sums_over_every_comparison():
    rng = np.random.default_rng(30)
    demos, _ = synthetic_demos(rng, 3, 1, [0, 1, 1])
    sel = select(demos, SelectParams(mode="thesis"))
    assert sel.n_segments == 1
    ch = {d.demo: valid_choices(d.begins, d.ends, 1) for d in demos}
    c0 = next(c for c in sel.choices if c.demo == 0)
    m0 = list(zip(c0.begins, c0.ends))
    want = sum(
        thesis_pair_score(demos[0], m0, demos[b], [(demos[b].begins[i], demos[b].ends[j]) for i, j in zip(*c)])
        for b in (1, 2)
        for c in ch[b]
    )
    assert c0.score == pytest.approx(want, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# recovery of the true markers


def test_all_modes_recover_true_markers_of_clean_timing():
    rng = np.random.default_rng(7)
    demos, truth = synthetic_demos(rng, 4, 3, [0, 1, 1, 2])
    for p in (SelectParams(), SelectParams(joint=True), SelectParams(mode="thesis")):
        sel = select(demos, p)
        assert sel.n_segments == 3
        assert _recovered(sel, truth) == 4, (p, sel.markers)


def test_recovery_rates_over_seeds():
    """Measured on 10 random cases (4 demos, 3 true segments, 0-2 false ones each, 40 demos in
    all): the joint search recovers all of them, the thesis's per-demo summed ranking (on either
    score) most of them (it also sums over the partners' false choices)."""
    got = {"default": 0, "joint": 0, "thesis": 0}
    for seed in range(10):
        rng = np.random.default_rng(seed)
        demos, truth = synthetic_demos(rng, 4, 3, [0, 1, 1, 2])
        got["default"] += _recovered(select(demos, SelectParams()), truth)
        got["joint"] += _recovered(select(demos, SelectParams(joint=True)), truth)
        got["thesis"] += _recovered(select(demos, SelectParams(mode="thesis")), truth)
    assert got["joint"] == 40
    assert got["default"] >= 32 and got["thesis"] >= 32, got


def test_the_rest_term_keeps_the_true_markers_among_many_false_ones():
    """3 and 6 demos, 4 true segments and 8 false candidate segments each (true segments split at
    a dip, small bumps in the rests), 5 seeds, 45 demos: splitting the same segment matches
    equally well in every demo, so shape alone recovers 6 demos; with the penalty for markers
    where the motion does not rest, 20 (measured). The false markers at a dip lie where the
    speed is still 20 % of the peak."""
    got = {0.0: 0, 3.0: 0}
    for seed in range(5):
        for n_demos in (3, 6):
            demos, truth = synthetic_demos(np.random.default_rng(seed), n_demos, 4, [8] * n_demos)
            for w in got:
                got[w] += _recovered(select(demos, SelectParams(n_segments=4, rest_weight=w)), truth)
    assert got[0.0] <= 10 and got[3.0] >= 16, got


def test_many_demos_skip_the_joint_search_with_a_warning():
    """Past JOINT_MAX_DEMOS demos (the 358 real reach-to-grasp movements in one dataset) every
    branch-and-bound node costs O(demos x choices): the summed ranking chooses, and says so."""
    demos, truth = synthetic_demos(np.random.default_rng(0), S.JOINT_MAX_DEMOS + 1, 3, [1] * (S.JOINT_MAX_DEMOS + 1))
    sel = select(demos, SelectParams(joint=True, n_segments=3))
    assert [w for w in sel.warnings if "joint search" in w] == [f"{S.JOINT_MAX_DEMOS + 1} demos (> {S.JOINT_MAX_DEMOS}): the joint search would take too long, so the per-demo summed ranking chose instead"]
    assert _recovered(sel, truth) >= 0.9 * len(demos)


def test_ten_demos_eight_candidates_four_segments_is_fast():
    rng = np.random.default_rng(1)
    demos, _ = synthetic_demos(rng, 10, 4, [4] * 10)
    assert all(d.n_candidates == 8 for d in demos)
    p = SelectParams(n_segments=4)
    select(demos, p)
    sel = select(demos, p)
    assert sel.seconds < 1.0
    assert sel.stats["valid_choices"] > 1000


# ---------------------------------------------------------------------------------------------
# parameters and inputs


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"mode": "x"}, "the 'mode' parameter of select must be one of ['default', 'thesis']. Got 'x' instead."),
        ({"grid_dt": 0.0}, "the 'grid_dt' parameter of select must be a float in (0, 1] s. Got 0.0 instead."),
        ({"shape_samples": 2}, "the 'shape_samples' parameter of select must be an int in [4, 4096]. Got 2 instead."),
        ({"warp_weight": -1.0}, "the 'warp_weight' parameter of select must be a finite float >= 0. Got -1.0 instead."),
        ({"joint": 1}, "the 'joint' parameter of select must be a bool. Got 1 instead."),
        ({"n_segments": 0}, "the 'n_segments' parameter of select must be None (N_min), an int >= 1 or 'auto'. Got 0 instead."),
        ({"mode": "thesis", "joint": True}, "the 'joint' parameter of select must be False in 'thesis' mode"),
        ({"mode": "thesis", "n_segments": "auto"}, "the 'n_segments' parameter of select must be None or an int in 'thesis' mode"),
        ({"top_k": 0}, "the 'top_k' parameter of select must be an int >= 1. Got 0 instead."),
        ({"rest_weight": -1.0}, "the 'rest_weight' parameter of select must be a finite float >= 0. Got -1.0 instead."),
    ],
)
def test_parameter_errors(kwargs, message):
    with pytest.raises(InvalidParameter) as e:
        SelectParams(**kwargs)
    assert message in str(e.value)


def test_input_errors():
    rng = np.random.default_rng(8)
    demos, _ = synthetic_demos(rng, 2, 2, [0, 0])
    with pytest.raises(InvalidParameter, match="must be at most N_min = 2"):
        select(demos, SelectParams(n_segments=3))
    with pytest.raises(InvalidParameter, match="at least 2 demos"):
        select(demos[:1])
    with pytest.raises(InvalidParameter, match="'begins' must be sorted"):
        DemoCandidates(0, demos[0].t, demos[0].signal, [1.0, 0.5], [2.0])
    with pytest.raises(InvalidParameter, match=r"at least one candidate segment \(a begin before an end\). Demos \[1\] have none"):
        d = demos[0]
        select([d, DemoCandidates(1, d.t, d.signal, [2.0], [1.0])])
