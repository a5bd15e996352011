"""Choosing the true markers among the candidates (thesis 5.2, SPEC section 5). Pure: no file I/O.

Words: a *demo* is one recording, a *segment* one goal-directed stream in it, *markers* its begin
and end times [s] (candidate before selection, chosen after). A *choice* of one demo is N begin
candidates and N end candidates whose merged time order reads b1 < e1 < b2 < e2 < ... < bN < eN
(the running-total test of thesis Fig 5-2; a true segment may contain a false end followed by a
false begin, Fig 5-1). Equivalently a choice is a chain of N candidate intervals (b_i, e_j),
each ending before the next begins.

Two modes (``SelectParams.mode``):

``"thesis"`` - exactly SPEC section 5. N = N_min (the smallest number of candidate segments in any
demo). For every pair of demos (a, b) and every pair of valid choices (s_a, s_b), both demos are
trimmed after their last chosen end, their marker vectors [b1, e1, ..., bN, eN] averaged, both
warped by PCHIP from demo time to common time (knots 0 -> 0 and marker_i -> average_i), resampled
on one uniform grid (``grid_dt``) over the common span [0, average eN] and scored by the Pearson
correlation of the warped signals (mean over channels, a constant channel contributes 0), see
:func:`thesis_pair_score`. The score of a choice is the SUM of the correlations of every
comparison it took part in; each demo keeps its best-scoring choice. Exponential in demos and
markers: for small cases only. ``select`` computes it batched (one vectorised PCHIP per batch of
comparisons); ``select_brute_force`` calls :func:`thesis_pair_score` (scipy's
``PchipInterpolator``) once per comparison; both give the same result.

``"default"`` - beyond the thesis: the same idea with a pair score that DECOMPOSES over segments,
so that an exact polynomial search exists:

* for every candidate interval I = (b_i, e_j), b_i < e_j, of every demo a *shape*: the signal on
  [b_i, e_j] resampled (PCHIP) at ``shape_samples`` uniform times, each channel centred, flattened
  over channels and scaled to unit norm (a constant interval gives zeros); so dot(shape_I,
  shape_J) is the correlation of the two multichannel intervals, each linearly time-warped onto
  the other - the thesis's comparison restricted to one segment. Unlike the thesis's mean of
  per-channel correlations, channels weigh by their variance: a channel that barely moves (its
  sign at the mercy of noise) cannot cancel the main motion;
* similarity sim(I, J) = dot(shape_I, shape_J) - warp_weight * |log(dur_I / dur_J)|: the warp cost
  favours small warps (so a sliver of a segment cannot match a whole one, and "all markers at
  time zero" cannot win); plus two per-demo terms folded into the pairs (see
  :func:`_similarity`): a reward for the share of the demo's motion the interval covers
  (``coverage_weight``) and a penalty for the motion at its begin and end (``rest_weight``: true
  markers lie where the motion leaves or returns to rest, the false pair at a dip does not);
* pair score of two choices = sum over segments k of sim(I_a,k, I_b,k).

With ``joint=False`` (default) the thesis's per-demo summed ranking on this score:
score(s_a) = sum_{b != a} sum_{valid s_b} pair(s_a, s_b) = sum_k U_a(k, I_a,k), where
U_a(k, I) = sum_b sum_J sim(I, J) count_b(k, J) and count_b(k, J) is the number of valid choices
of demo b whose k-th interval is J = (chains of k intervals ending before J) x (chains of N-k-1
intervals starting after J), computed by dynamic programming. The score is thus a sum of
per-position terms along the chain, and its exact maximum over all valid choices is a Viterbi
pass over the intervals (a k-best Viterbi gives the top ``top_k`` choices). Nothing is enumerated:
O(D^2 n^2 S C + D N n^2) for D demos and n candidate intervals per demo. Exact because
pair(s_a, s_b) is linear in the indicator of (k, I_a,k) and (k, I_b,k), so the sum over s_b only
needs the counts; the identity is checked against plain enumeration in the tests.

With ``joint=True``: one choice per demo maximising sum_{a<b} pair(s_a, s_b) (a MAP problem on a
complete graph, NP-hard in general), solved exactly by depth-first branch and bound over demos
with the bound cur + sum_{b unassigned} max_{s_b} [sum_{a assigned} pair(s_a, s_b) + 1/2 sum_{c
unassigned, c != b} max_{s_c} pair(s_b, s_c)], started from an iterated-best-response incumbent.
Its time is reported, not bounded.

Sizes: ``n_segments=None`` uses N_min (the thesis). An int uses that N (1 <= N <= N_min).
``"auto"`` tries every N in 1..N_min and keeps the one maximising the size score
J(N) = mean over comparisons of sum_k (sim_k - segment_cost): each segment must earn more than
``segment_cost`` of similarity on average. Without the cost N_min always wins (similarities are
mostly positive, more terms); with a plain mean per segment one marker would always win (the
single best-matching segment beats any average). The comparisons are those of the chosen
choices: J(N) = mean over demo pairs (a, b) of pair(s_a*, s_b*) - segment_cost * N (a mean over
all valid partner choices, as the summed ranking uses, would be dominated by the false choices).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from schemas.errors import InvalidParameter, bad_parameter

MODES = ["default", "thesis"]


def PchipInterpolator(*args, **kwargs):  # noqa: N802 (scipy's class, imported on first use)
    from scipy.interpolate import PchipInterpolator as scipy_pchip

    return scipy_pchip(*args, **kwargs)
REST_WINDOW = 0.1  # s: half the 0.2 s velocity filter (SPEC section 3); the rest term looks this far around a marker
JOINT_MAX_CHOICES = 20_000  # valid choices of one demo above which the joint search is not tried (memory)
JOINT_MAX_DEMOS = 50  # demos above which the joint search is not tried: each branch-and-bound node costs O(demos x choices)


# ----------------------------------------------------------------------------------------------
# data types


@dataclass(frozen=True)
class DemoCandidates:
    """The candidate markers of one demo and the signal compared between demos.

    demo: episode index. t: (T,) sample times [s], uniform, starting at 0. signal: (T, C) the
    channels compared (e.g. end-effector velocity [m/s]); a 1-D signal is one channel.
    begins, ends: sorted candidate begin / end times [s]. activity: (T,) >= 0, how much the demo
    moves at each sample (speed); the coverage of an interval is its share of the demo's total.
    """

    demo: int
    t: np.ndarray
    signal: np.ndarray
    begins: np.ndarray
    ends: np.ndarray
    activity: np.ndarray | None = None  # (T,) how much the demo moves (e.g. speed [m/s]); None: no coverage term

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        sig = np.asarray(self.signal, dtype=float)
        if sig.ndim == 1:
            sig = sig[:, None]
        b = np.asarray(self.begins, dtype=float).ravel()
        e = np.asarray(self.ends, dtype=float).ravel()
        if t.ndim != 1 or len(t) < 2 or sig.ndim != 2 or len(sig) != len(t):
            raise InvalidParameter(
                f"demo {self.demo}: 't' must be (T,) with T >= 2 and 'signal' (T, C). Got t {t.shape} and signal {sig.shape} instead."
            )
        if np.any(np.diff(t) <= 0) or abs(t[0]) > 1e-9:
            raise InvalidParameter(f"demo {self.demo}: 't' must increase strictly and start at 0 s. Got t[0] = {t[0]!r} instead.")
        for name, m in (("begins", b), ("ends", e)):
            if np.any(np.diff(m) < 0) or (len(m) and (m[0] < t[0] or m[-1] > t[-1])):
                raise InvalidParameter(
                    f"demo {self.demo}: '{name}' must be sorted times inside [0, {t[-1]:g}] s. Got {m.tolist()} instead."
                )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "signal", sig)
        object.__setattr__(self, "begins", b)
        object.__setattr__(self, "ends", e)

    @property
    def n_candidates(self) -> int:
        """Number of candidate segments = min(len(begins), len(ends))."""
        return int(min(len(self.begins), len(self.ends)))


@dataclass(frozen=True)
class SelectParams:
    """Parameters of :func:`select`.

    mode: "default" (decomposed exact search, beyond the thesis) or "thesis" (SPEC section 5).
    grid_dt: [s] step of the common uniform grid of the thesis comparison (thesis: 0.01 s).
    shape_samples: [samples] per candidate interval in the default score.
    warp_weight: [1, per unit of |log duration ratio|] weight of the warp cost (default mode).
    joint: default mode only: one choice per demo maximising the sum of pairwise scores of the
        chosen choices (exact branch and bound) instead of the thesis's per-demo summed ranking.
    n_segments: None = N_min (thesis); an int N (1 <= N <= N_min); "auto" (default mode only):
        the N in 1..N_min with the best size score (see the module docstring).
    segment_cost: [similarity per segment] the size penalty of n_segments="auto".
    top_k: [choices] default mode: how many top choices per demo are scored into
        ``Selection.choices`` (the chosen one included).
    max_nodes: [nodes] joint mode: give up (InvalidParameter) after this many branch-and-bound
        nodes rather than run for hours.
    coverage_weight: [similarity per unit of coverage] default mode: the reward for the share of
        the demo's motion (its `activity`) that the chosen segments cover, so that a choice
        cannot leave a whole motion out for a sliver of noise that happens to match.
    rest_weight: [similarity per unit of boundary motion] default mode: the penalty for chosen
        markers where the demo still moves: a segment begins when the motion leaves rest and
        ends when it returns there (SPEC section 1), so a begin or end inside a motion (the
        false pair at a dip, Fig 5-1) pays its `activity` there (the least within
        REST_WINDOW of it) relative to the demo's peak.
    """

    mode: str = "default"
    grid_dt: float = 0.01
    shape_samples: int = 32
    warp_weight: float = 0.5
    joint: bool = False
    n_segments: int | str | None = None
    segment_cost: float = 0.5
    top_k: int = 5
    max_nodes: int = 200_000
    coverage_weight: float = 2.0
    rest_weight: float = 3.0

    def __post_init__(self) -> None:
        def bad(name: str, what: str) -> InvalidParameter:
            return bad_parameter("select", name, getattr(self, name), what)

        if self.mode not in MODES:
            raise bad("mode", f"one of {MODES}")
        if not (_is_real(self.grid_dt) and 0.0 < self.grid_dt <= 1.0):
            raise bad("grid_dt", "a float in (0, 1] s")
        if not (_is_int(self.shape_samples) and 4 <= self.shape_samples <= 4096):
            raise bad("shape_samples", "an int in [4, 4096]")
        if not (_is_real(self.warp_weight) and 0.0 <= self.warp_weight < math.inf):
            raise bad("warp_weight", "a finite float >= 0")
        if not isinstance(self.joint, bool):
            raise bad("joint", "a bool")
        if self.joint and self.mode != "default":
            raise bad("joint", "False in 'thesis' mode (the thesis ranks each demo's choices by a sum)")
        if not (self.n_segments is None or self.n_segments == "auto" or (_is_int(self.n_segments) and self.n_segments >= 1)):
            raise bad("n_segments", "None (N_min), an int >= 1 or 'auto'")
        if self.n_segments == "auto" and self.mode != "default":
            raise bad("n_segments", "None or an int in 'thesis' mode (the thesis uses N_min)")
        if not (_is_real(self.segment_cost) and math.isfinite(self.segment_cost)):
            raise bad("segment_cost", "a finite float")
        if not (_is_int(self.top_k) and self.top_k >= 1):
            raise bad("top_k", "an int >= 1")
        if not (_is_int(self.max_nodes) and self.max_nodes >= 1):
            raise bad("max_nodes", "an int >= 1")
        if not (_is_real(self.coverage_weight) and 0.0 <= self.coverage_weight < math.inf):
            raise bad("coverage_weight", "a finite float >= 0")
        if not (_is_real(self.rest_weight) and 0.0 <= self.rest_weight < math.inf):
            raise bad("rest_weight", "a finite float >= 0")


@dataclass
class Choice:
    """One valid choice of one demo: its markers [s], its score (see the mode) and whether it won."""

    demo: int
    begins: tuple[float, ...]
    ends: tuple[float, ...]
    score: float
    chosen: bool


@dataclass
class Selection:
    """The result of :func:`select`.

    n_segments: N used. choices: the scored choices (the evidence), the chosen ones flagged; in
    thesis mode and in :func:`select_brute_force` every valid choice of every demo, in default
    mode the ``top_k`` best choices of each demo (per-demo: by summed score; joint: by the score
    given the other demos' chosen choices). markers: demo -> chosen (begin, end) per segment, in
    time order. warnings: what the caller should know. size_scores: N -> size score J(N) for
    every N tried (one entry unless n_segments="auto"). seconds: wall time of the search.
    """

    n_segments: int
    choices: list[Choice]
    markers: dict[int, list[tuple[float, float]]]
    warnings: list[str]
    size_scores: dict[int, float] = field(default_factory=dict)
    seconds: float = 0.0
    stats: dict[str, float] = field(default_factory=dict)


def _is_int(x: object) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def _is_real(x: object) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


# ----------------------------------------------------------------------------------------------
# valid choices


def _intervals(begins: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All candidate intervals (i, j) with begins[i] < ends[j], as index arrays, in (i, j) order."""
    b = np.asarray(begins, dtype=float)
    e = np.asarray(ends, dtype=float)
    ii, jj = np.nonzero(b[:, None] < e[None, :])
    return ii, jj


def _chain_matrix(begins: np.ndarray, ends: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """comp[p, q]: interval q may follow interval p in a choice (end of p < begin of q)."""
    return np.asarray(ends, dtype=float)[jj][:, None] < np.asarray(begins, dtype=float)[ii][None, :]


def valid_choices(begins, ends, n: int) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """Every choice of n begin indices and n end indices whose merged time order reads
    b1 < e1 < b2 < e2 < ... < bn < en (strictly; the running-total test of thesis Fig 5-2),
    as (begin indices, end indices), in lexicographic order of the merged index sequence."""
    b = np.asarray(begins, dtype=float).ravel()
    e = np.asarray(ends, dtype=float).ravel()
    if n < 1:
        return []
    out: list[tuple[tuple[int, ...], tuple[int, ...]]] = []

    def rec(k: int, after: float, bi: tuple[int, ...], ej: tuple[int, ...]) -> None:
        if k == n:
            out.append((bi, ej))
            return
        for i in range(len(b)):
            if b[i] <= after:
                continue
            for j in range(len(e)):
                if e[j] > b[i]:
                    rec(k + 1, e[j], bi + (i,), ej + (j,))

    rec(0, -math.inf, (), ())
    return out


def running_total_valid(begins, ends, bi: tuple[int, ...], ej: tuple[int, ...]) -> bool:
    """The thesis's running-total test (Fig 5-2) of one choice, literally: walk the merged time
    order of the chosen begins and ends (an end and a begin at the same time: invalid); the
    difference D = E - B of the running totals must alternate -1, 0, -1, 0, ... ."""
    b = np.asarray(begins, dtype=float)
    e = np.asarray(ends, dtype=float)
    events = sorted([(b[i], 0) for i in bi] + [(e[j], 1) for j in ej])
    times = [x for x, _ in events]
    if len(set(times)) != len(times):
        return False
    d = 0
    for _, kind in events:
        d += 1 if kind else -1
        if d not in (-1, 0) or (kind == 0 and d != -1):
            return False
    return d == 0 and len(bi) == len(ej)


# ----------------------------------------------------------------------------------------------
# thesis comparison


def _markers_vector(markers) -> np.ndarray:
    m = np.asarray(markers, dtype=float).ravel()
    if len(m) < 2 or len(m) % 2 or np.any(np.diff(m) <= 0):
        raise InvalidParameter(f"markers must be (begin, end) pairs in strictly increasing time order. Got {m.tolist()} instead.")
    return m


def _warp_knots(m: np.ndarray, avg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the warp demo time -> common time: 0 -> 0 and m_i -> avg_i. A marker at 0 s
    (a begin at the very first sample) is dropped: 0 -> 0 wins (SPEC: 0 maps to 0)."""
    if m[0] <= 0.0:
        return np.concatenate([[0.0], m[1:]]), np.concatenate([[0.0], avg[1:]])
    return np.concatenate([[0.0], m]), np.concatenate([[0.0], avg])


def _common_grid(span: float, grid_dt: float) -> np.ndarray:
    n = int(math.floor(span / grid_dt + 1e-9)) + 1
    return np.minimum(np.arange(n) * grid_dt, span)


def _trimmed(d: DemoCandidates, e_last: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples with t < e_last, then the point e_last itself (signal linearly interpolated)."""
    keep = d.t < e_last
    at_end = np.array([np.interp(e_last, d.t, d.signal[:, c]) for c in range(d.signal.shape[1])])
    return np.concatenate([d.t[keep], [e_last]]), np.vstack([d.signal[keep], at_end[None, :]])


def _pearson_mean(x: np.ndarray, y: np.ndarray) -> float:
    """Mean over channels of the Pearson correlation of x and y (G, C); a constant channel gives 0."""
    xc = x - x.mean(axis=0)
    yc = y - y.mean(axis=0)
    sx = np.sqrt((xc * xc).sum(axis=0))
    sy = np.sqrt((yc * yc).sum(axis=0))
    scale = np.maximum(np.abs(x).max(axis=0), np.abs(y).max(axis=0))
    ok = (sx > 1e-12 * np.sqrt(len(x)) * np.maximum(scale, 1e-300)) & (sy > 1e-12 * np.sqrt(len(y)) * np.maximum(scale, 1e-300))
    r = np.where(ok, (xc * yc).sum(axis=0) / np.where(ok, sx * sy, 1.0), 0.0)
    return float(r.mean())


def warp_function(m, avg) -> PchipInterpolator:
    """The PCHIP warp demo time -> common time through 0 -> 0 and m_i -> avg_i (thesis 5.2.2)."""
    x, y = _warp_knots(np.asarray(m, dtype=float), np.asarray(avg, dtype=float))
    return PchipInterpolator(x, y)


def thesis_pair_score(a: DemoCandidates, markers_a, b: DemoCandidates, markers_b, grid_dt: float = 0.01) -> float:
    """The thesis's comparison of two demos under one choice each (SPEC 5 step 3).

    markers_a, markers_b: the chosen [(b1, e1), ..., (bN, eN)] (or the flat [b1, e1, ...]) [s].
    Each demo is trimmed after its last chosen end, the two marker vectors are averaged, each demo
    is warped by PCHIP (0 -> 0, marker_i -> average_i) from its time to the common time, the
    warped signals are linearly interpolated on the uniform grid 0, grid_dt, ... over the common
    span [0, average eN], and the score is the mean over channels of their Pearson correlations
    (a constant channel contributes 0). In [-1, 1]; 1 for identical demos and markers.
    """
    ma, mb = _markers_vector(markers_a), _markers_vector(markers_b)
    if len(ma) != len(mb):
        raise InvalidParameter(f"both choices must have the same number of segments. Got {len(ma) // 2} and {len(mb) // 2} instead.")
    avg = 0.5 * (ma + mb)
    grid = _common_grid(float(avg[-1]), grid_dt)
    warped = []
    for d, m in ((a, ma), (b, mb)):
        tt, ss = _trimmed(d, float(m[-1]))
        w = warp_function(m, avg)(tt)
        warped.append(np.stack([np.interp(grid, w, ss[:, c]) for c in range(ss.shape[1])], axis=1))
    return _pearson_mean(warped[0], warped[1])


# batched PCHIP (same formulas as scipy's PchipInterpolator: Fritsch-Butland harmonic means at
# interior knots, the three-point one-sided shape-preserving estimate at the ends)


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Knot derivatives of PCHIP for K rows of knots (K, M), M >= 2, x strictly increasing."""
    h = np.diff(x, axis=1)
    m = np.diff(y, axis=1) / h
    K, M = x.shape
    d = np.zeros_like(x)
    if M == 2:
        d[:, 0] = d[:, 1] = m[:, 0]
        return d
    m0, m1 = m[:, :-1], m[:, 1:]
    h0, h1 = h[:, :-1], h[:, 1:]
    w1 = 2 * h1 + h0
    w2 = h1 + 2 * h0
    same = (np.sign(m0) == np.sign(m1)) & (m0 != 0) & (m1 != 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = (w1 / m0 + w2 / m1) / (w1 + w2)
        d[:, 1:-1] = np.where(same, 1.0 / inv, 0.0)

    def edge(h0, h1, m0, m1):
        dd = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        dd = np.where(np.sign(dd) != np.sign(m0), 0.0, dd)
        return np.where((np.sign(m0) != np.sign(m1)) & (np.abs(dd) > 3 * np.abs(m0)), 3 * m0, dd)

    d[:, 0] = edge(h[:, 0], h[:, 1], m[:, 0], m[:, 1])
    d[:, -1] = edge(h[:, -1], h[:, -2], m[:, -1], m[:, -2])
    return d


def _row_searchsorted(rows: np.ndarray, q: np.ndarray) -> np.ndarray:
    """For each row r: index i of rows[r] (increasing) with rows[r, i] <= q[r, .] < rows[r, i+1],
    clipped to [0, n - 2]. One flat searchsorted with row offsets (indices only; the caller
    interpolates with the un-offset values, so rounding at ties only picks an equal neighbour)."""
    K, n = rows.shape
    lo = np.minimum(rows.min(), q.min())
    width = max(rows.max(), q.max()) - lo + 1.0
    off = (np.arange(K) * width)[:, None]
    idx = np.searchsorted((rows - lo + off).ravel(), (q - lo + off).ravel(), side="right").reshape(q.shape)
    return np.clip(idx - 1 - np.arange(K)[:, None] * n, 0, n - 2)


def _pchip_eval(x: np.ndarray, y: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Evaluate K PCHIPs (knots (K, M)) at q (K, P), q inside each row's knot span."""
    d = _pchip_slopes(x, y)
    i = _row_searchsorted(x, q)
    x0 = np.take_along_axis(x, i, 1)
    h = np.take_along_axis(x, i + 1, 1) - x0
    s = (q - x0) / h
    y0, y1 = np.take_along_axis(y, i, 1), np.take_along_axis(y, i + 1, 1)
    d0, d1 = np.take_along_axis(d, i, 1), np.take_along_axis(d, i + 1, 1)
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1


def _warp_resample_batch(d: DemoCandidates, m: np.ndarray, avg: np.ndarray, grid_dt: float):
    """K comparisons of one demo at once: its markers m (K, 2N) warped onto avg (K, 2N).
    Returns the warped signal on the common grid (K, G, C) (rows padded after their own span)
    and the number of valid grid points per row (K,)."""
    K = len(m)
    t, sig = d.t, d.signal
    e = m[:, -1]
    span = avg[:, -1]
    drop = m[:, 0] <= 0.0
    if np.any(drop) and not np.all(drop):
        out = np.zeros((K, int(math.floor(span.max() / grid_dt + 1e-9)) + 1, sig.shape[1]))
        n = np.zeros(K, dtype=int)
        for sel in (drop, ~drop):
            r, nn = _warp_resample_batch(d, m[sel], avg[sel], grid_dt)
            out[sel, : r.shape[1]] = r
            n[sel] = nn
        return out, n
    xk = np.concatenate([np.zeros((K, 1)), m[:, 1:] if drop[0] else m], axis=1)
    yk = np.concatenate([np.zeros((K, 1)), avg[:, 1:] if drop[0] else avg], axis=1)
    tt = np.minimum(t[None, :], e[:, None])  # (K, T): samples after the last end collapse onto it
    w = _pchip_eval(xk, yk, tt)  # warped sample times (K, T), non-decreasing per row
    at_end = np.stack([np.interp(e, t, sig[:, c]) for c in range(sig.shape[1])], axis=1)  # (K, C)
    past = t[None, :] >= e[:, None]
    n = np.floor(span / grid_dt + 1e-9).astype(int) + 1
    G = int(n.max())
    q = np.minimum(np.arange(G)[None, :] * grid_dt, span[:, None])  # (K, G)
    i = _row_searchsorted(w, q)
    w0, w1 = np.take_along_axis(w, i, 1), np.take_along_axis(w, i + 1, 1)
    dw = w1 - w0
    frac = np.where(dw > 0, (q - w0) / np.where(dw > 0, dw, 1.0), 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    out = np.empty((K, G, sig.shape[1]))
    for c in range(sig.shape[1]):
        v = np.where(past, at_end[:, c : c + 1], sig[None, :, c])
        v0, v1 = np.take_along_axis(v, i, 1), np.take_along_axis(v, i + 1, 1)
        out[:, :, c] = v0 + frac * (v1 - v0)
    return out, n


def _pearson_batch(x: np.ndarray, y: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Row-wise _pearson_mean of x, y (K, G, C) over the first n[k] grid points of row k."""
    mask = (np.arange(x.shape[1])[None, :] < n[:, None])[:, :, None]
    cnt = n[:, None].astype(float)
    xm = np.where(mask, x, 0.0).sum(1) / cnt
    ym = np.where(mask, y, 0.0).sum(1) / cnt
    xc = np.where(mask, x - xm[:, None, :], 0.0)
    yc = np.where(mask, y - ym[:, None, :], 0.0)
    sx = np.sqrt((xc * xc).sum(1))
    sy = np.sqrt((yc * yc).sum(1))
    scale = np.maximum(np.where(mask, np.abs(x), 0).max(1), np.where(mask, np.abs(y), 0).max(1))
    tol = 1e-12 * np.sqrt(cnt) * np.maximum(scale, 1e-300)
    ok = (sx > tol) & (sy > tol)
    r = np.where(ok, (xc * yc).sum(1) / np.where(ok, sx * sy, 1.0), 0.0)
    return r.mean(axis=1)


# ----------------------------------------------------------------------------------------------
# shared helpers


def greedy_chain(begins: np.ndarray, ends: np.ndarray) -> list[tuple[float, float]]:
    """The longest run of segments b1 < e1 < b2 < ... < eN that a demo's candidates can form,
    as (begin, end) pairs [s]. Greedy (the earliest begin, then the earliest end after it, and
    so on) is optimal. For the Mataric detector's paired candidates it has min(len(begins),
    len(ends)) segments; refined or merged candidates can pair less."""
    out, now, begin = [], -math.inf, None
    b, e = np.sort(begins), np.sort(ends)
    while True:
        pool = b if begin is None else e
        later = pool[pool > now]
        if not len(later):
            return out
        now = float(later[0])
        if begin is None:
            begin = now
        else:
            out.append((begin, now))
            begin = None


def longest_chain(begins: np.ndarray, ends: np.ndarray) -> int:
    """The most segments a demo's candidates can form (the length of :func:`greedy_chain`)."""
    return len(greedy_chain(begins, ends))


def _n_min(demos: list[DemoCandidates]) -> int:
    """N_min: the smallest number of candidate segments of any demo (as `longest_chain`)."""
    return int(min(longest_chain(d.begins, d.ends) for d in demos))


def _check_demos(demos: list[DemoCandidates]) -> None:
    if len(demos) < 2:
        raise InvalidParameter(f"select needs at least 2 demos to compare. Got {len(demos)} instead.")
    ids = [d.demo for d in demos]
    if len(set(ids)) != len(ids):
        raise InvalidParameter(f"the demos given to select must have distinct episode indices. Got {ids} instead.")
    chans = {d.signal.shape[1] for d in demos}
    if len(chans) != 1:
        raise InvalidParameter(f"every demo's signal must have the same channels. Got channel counts {sorted(chans)} instead.")


def _sizes(demos: list[DemoCandidates], params: SelectParams) -> tuple[list[int], list[str]]:
    nmin = _n_min(demos)
    if nmin < 1:
        empty = [d.demo for d in demos if longest_chain(d.begins, d.ends) == 0]
        raise InvalidParameter(f"every demo needs at least one candidate segment (a begin before an end). Demos {empty} have none.")
    if params.n_segments is None:
        return [nmin], []
    if params.n_segments == "auto":
        return list(range(1, nmin + 1)), []
    if params.n_segments > nmin:
        raise InvalidParameter(
            f"the 'n_segments' parameter of select must be at most N_min = {nmin} (the fewest candidate segments of any demo). "
            f"Got {params.n_segments!r} instead."
        )
    return [int(params.n_segments)], []


def _choice_markers(d: DemoCandidates, bi, ej) -> list[tuple[float, float]]:
    return [(float(d.begins[i]), float(d.ends[j])) for i, j in zip(bi, ej)]


def _finish(demos, n, choices, best, warnings, size_scores, t0) -> Selection:
    markers = {d.demo: _choice_markers(d, *best[d.demo]) for d in demos}
    return Selection(n_segments=n, choices=choices, markers=markers, warnings=warnings, size_scores=size_scores, seconds=time.perf_counter() - t0)


def _no_choice_error(demos, n):
    empty = [d.demo for d in demos if not valid_choices(d.begins, d.ends, n)]
    return InvalidParameter(
        f"demos {empty} have no valid choice of {n} segments (no b1 < e1 < ... < b{n} < e{n} among their candidates); "
        "check their candidate markers or ask for fewer segments."
    )


# ----------------------------------------------------------------------------------------------
# thesis mode


def _thesis(demos: list[DemoCandidates], params: SelectParams, batched: bool) -> Selection:
    t0 = time.perf_counter()
    (n,), warnings = _sizes(demos, params)
    chs = [valid_choices(d.begins, d.ends, n) for d in demos]
    if any(not c for c in chs):
        raise _no_choice_error(demos, n)
    mk = [np.array([np.ravel(_choice_markers(d, bi, ej)) for bi, ej in c]) for d, c in zip(demos, chs)]
    scores = [np.zeros(len(c)) for c in chs]
    for a, b in itertools.combinations(range(len(demos)), 2):
        if batched:
            for ia in range(len(chs[a])):
                ma = np.broadcast_to(mk[a][ia], mk[b].shape)
                avg = 0.5 * (ma + mk[b])
                ra, na = _warp_resample_batch(demos[a], ma, avg, params.grid_dt)
                rb, nb = _warp_resample_batch(demos[b], mk[b], avg, params.grid_dt)
                r = _pearson_batch(ra, rb, na)
                scores[a][ia] += r.sum()
                scores[b] += r
        else:
            for ia in range(len(chs[a])):
                for ib in range(len(chs[b])):
                    r = thesis_pair_score(demos[a], mk[a][ia], demos[b], mk[b][ib], params.grid_dt)
                    scores[a][ia] += r
                    scores[b][ib] += r
    choices, best = [], {}
    for d, c, s in zip(demos, chs, scores):
        k = int(np.argmax(s))
        best[d.demo] = c[k]
        choices += [Choice(d.demo, tuple(d.begins[list(bi)].tolist()), tuple(d.ends[list(ej)].tolist()), float(v), i == k) for i, ((bi, ej), v) in enumerate(zip(c, s))]
    total = sum(len(c) for c in chs)
    size = {n: float(np.mean([s.max() / (total - len(chs[i])) for i, s in enumerate(scores)]))}
    return _finish(demos, n, choices, best, warnings, size, t0)


# ----------------------------------------------------------------------------------------------
# default mode: interval shapes and similarities


@dataclass
class _DemoIntervals:
    ii: np.ndarray  # (n,) begin index of each candidate interval
    jj: np.ndarray  # (n,) end index
    shape: np.ndarray  # (n, S*C) unit-ish shapes
    logdur: np.ndarray  # (n,) log of the duration [log s]
    comp: np.ndarray  # (n, n) bool: q may follow p
    coverage: np.ndarray  # (n,) share of the demo's activity inside the interval, in [0, 1]
    boundary_motion: np.ndarray  # (n,) mean activity at the interval's begin and end / the demo's peak, in [0, 1]


def _demo_intervals(d: DemoCandidates, samples: int) -> _DemoIntervals:
    ii, jj = _intervals(d.begins, d.ends)
    b, e = d.begins[ii], d.ends[jj]
    C = d.signal.shape[1]
    if len(ii):
        u = np.linspace(0.0, 1.0, samples)
        q = b[:, None] + (e - b)[:, None] * u[None, :]  # (n, S)
        x = PchipInterpolator(d.t, d.signal, axis=0, extrapolate=True)(np.clip(q, d.t[0], d.t[-1]))  # (n, S, C)
        x = x - x.mean(axis=1, keepdims=True)  # centre each channel
        shape = x.transpose(0, 2, 1).reshape(len(ii), samples * C)
        nrm = np.sqrt((shape * shape).sum(axis=1, keepdims=True))  # one norm over all channels
        ok = nrm > 1e-12 * math.sqrt(samples * C) * max(float(np.abs(d.signal).max()), 1e-300)
        shape = np.where(ok, shape / np.where(ok, nrm, 1.0), 0.0)
    else:
        shape = np.zeros((0, samples * C))
    coverage, boundary_motion = np.zeros(len(ii)), np.zeros(len(ii))
    if d.activity is not None and len(ii):
        a = np.clip(np.asarray(d.activity, float), 0.0, None)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(d.t))])  # trapezoid
        total = cum[-1]
        if total > 0:
            coverage = (np.interp(e, d.t, cum) - np.interp(b, d.t, cum)) / total
            # the least motion within REST_WINDOW of each marker: a smoothed speed has not reached
            # zero at the onset of a fast segment, but it has within the smoothing width
            from scipy.ndimage import minimum_filter1d

            dt = (d.t[-1] - d.t[0]) / max(len(d.t) - 1, 1)
            still = minimum_filter1d(a, size=2 * int(round(REST_WINDOW / dt)) + 1, mode="nearest") if dt > 0 else a
            boundary_motion = 0.5 * (np.interp(b, d.t, still) + np.interp(e, d.t, still)) / a.max()
    return _DemoIntervals(ii, jj, shape, np.log(e - b), _chain_matrix(d.begins, d.ends, ii, jj), coverage, boundary_motion)


def _similarity(p: _DemoIntervals, q: _DemoIntervals, warp_weight: float, coverage_term: float = 0.0, rest_term: float = 0.0) -> np.ndarray:
    """sim[I, J] = dot(shape_I, shape_J) - warp_weight |log(dur_I / dur_J)|
    + coverage_term (cov_I + cov_J) - rest_term (motion_I + motion_J).

    The coverage and rest terms are per-demo unary terms folded into the pairs: with
    coverage_term = coverage_weight / (D - 1), summing it over the D - 1 partners of a demo and
    over its segments gives exactly coverage_weight x (the share of its motion its choice
    covers), and likewise for the boundary motion, so the objective stays a sum of pair scores
    and every search stays exact.
    """
    sim = p.shape @ q.shape.T - warp_weight * np.abs(p.logdur[:, None] - q.logdur[None, :])
    if coverage_term:
        sim = sim + coverage_term * (p.coverage[:, None] + q.coverage[None, :])
    if rest_term:
        sim = sim - rest_term * (p.boundary_motion[:, None] + q.boundary_motion[None, :])
    return sim


def _counts(comp: np.ndarray, n: int) -> tuple[np.ndarray, float]:
    """count[k, I] = number of valid choices of n segments whose k-th interval is I; and |S|."""
    m = len(comp)
    cf = comp.astype(float)
    f = np.zeros((n, m))
    g = np.zeros((n, m))
    f[0] = 1.0
    for k in range(1, n):
        f[k] = cf.T @ f[k - 1]
    g[n - 1] = 1.0
    for k in range(n - 2, -1, -1):
        g[k] = cf @ g[k + 1]
    return f * g, float(f[n - 1].sum())


def _kbest_chains(U: np.ndarray, comp: np.ndarray, K: int) -> list[tuple[float, tuple[int, ...]]]:
    """The K best chains I_0, ..., I_{N-1} (comp[I_k, I_{k+1}]) by sum_k U[k, I_k]: exact list
    Viterbi. Returns (score, interval indices), best first."""
    N, m = U.shape
    val = np.full((m, K), -np.inf)
    val[:, 0] = U[0]
    back_state = []  # per step k >= 1: (m, K) previous interval
    back_rank = []
    for k in range(1, N):
        cand = np.where(comp[:, :, None], val[:, None, :], -np.inf)  # (m_prev, m, K)
        cand = cand.transpose(1, 0, 2).reshape(m, m * K)  # per next state, all (prev, rank)
        kk = min(K, m * K)
        top = np.argsort(-cand, axis=1, kind="stable")[:, :kk]
        tv = np.take_along_axis(cand, top, 1)
        nv = np.full((m, K), -np.inf)
        nv[:, :kk] = tv + U[k][:, None]
        bs = np.zeros((m, K), dtype=int)
        br = np.zeros((m, K), dtype=int)
        bs[:, :kk], br[:, :kk] = top // K, top % K
        back_state.append(bs)
        back_rank.append(br)
        val = nv
    flat = val.ravel()
    order = np.argsort(-flat, kind="stable")[:K]
    out = []
    for o in order:
        if not np.isfinite(flat[o]):
            break
        s, r = divmod(int(o), K)
        path = [s]
        for k in range(N - 1, 0, -1):
            s, r = int(back_state[k - 1][s, r]), int(back_rank[k - 1][s, r])
            path.append(s)
        out.append((float(flat[o]), tuple(reversed(path))))
    return out


def _all_chains(comp: np.ndarray, n: int) -> np.ndarray:
    """Every chain of n intervals, (|S|, n) interval indices (plain enumeration)."""
    cur = np.arange(len(comp))[:, None]
    for _ in range(1, n):
        p, q = np.nonzero(comp[cur[:, -1]])
        cur = np.concatenate([cur[p], q[:, None]], axis=1)
    return cur


def _to_choice(iv: _DemoIntervals, chain) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return tuple(int(iv.ii[c]) for c in chain), tuple(int(iv.jj[c]) for c in chain)


def _pair_matrix(sim: np.ndarray, ca: np.ndarray, cb: np.ndarray) -> np.ndarray:
    """P[s_a, s_b] = sum_k sim[ca[s_a, k], cb[s_b, k]] over all choice pairs."""
    P = np.zeros((len(ca), len(cb)))
    for k in range(ca.shape[1]):
        P += sim[ca[:, k]][:, cb[:, k]]
    return P


# ----------------------------------------------------------------------------------------------
# default mode: per-demo summed ranking


def _default_per_demo(demos, ivs, sims, n, params, brute: bool):
    D = len(demos)
    if brute:
        chains = [_all_chains(iv.comp, n) for iv in ivs]
        scores = [np.zeros(len(c)) for c in chains]
        for a, b in itertools.combinations(range(D), 2):
            P = _pair_matrix(sims[a][b], chains[a], chains[b])
            scores[a] += P.sum(axis=1)
            scores[b] += P.sum(axis=0)
        ranked = []
        for a in range(D):
            order = np.argsort(-scores[a], kind="stable")
            ranked.append([(float(scores[a][o]), tuple(int(x) for x in chains[a][o])) for o in order])
    else:
        cnt = [_counts(iv.comp, n) for iv in ivs]
        ranked = []
        for a in range(D):
            U = np.zeros((n, len(ivs[a].ii)))
            for b in range(D):
                if b != a:
                    U += (sims[a][b] @ cnt[b][0].T).T
            ranked.append(_kbest_chains(U, ivs[a].comp, params.top_k))
    return ranked, _size_score([r[0][1] for r in ranked], sims, params.segment_cost)


def _size_score(chosen: list[tuple[int, ...]], sims, segment_cost: float) -> float:
    """J(N) = mean over demo pairs of sum_k (sim(I_a,k, I_b,k) - segment_cost) of the chosen chains."""
    D = len(chosen)
    vals = [sum(sims[a][b][p, q] for p, q in zip(chosen[a], chosen[b])) for a, b in itertools.combinations(range(D), 2)]
    return float(np.mean(vals)) - segment_cost * len(chosen[0])


# ----------------------------------------------------------------------------------------------
# default mode: joint choice


def _joint_bnb(P: dict, sizes: list[int], max_nodes: int, start: list[int] | None = None):
    """Exact max of sum_{a<b} P[a,b][s_a, s_b] by depth-first branch and bound.
    P[(a, b)] for a < b, shape (sizes[a], sizes[b]). Returns (best value, assignment, nodes)."""
    D = len(sizes)

    def pm(a, b):
        return P[(a, b)] if a < b else P[(b, a)].T

    # incumbent: iterated best response from the start (or from each demo's best row sum)
    x = list(start) if start is not None else [int(np.argmax(sum(pm(a, b).max(axis=1) for b in range(D) if b != a))) for a in range(D)]
    for _ in range(50):
        changed = False
        for a in range(D):
            v = sum(pm(a, b)[:, x[b]] for b in range(D) if b != a)
            k = int(np.argmax(v))
            if v[k] > v[x[a]] + 1e-12:
                x[a], changed = k, True
        if not changed:
            break

    def value(x):
        return sum(float(P[(a, b)][x[a], x[b]]) for a, b in itertools.combinations(range(D), 2))

    best_val, best_x = value(x), list(x)
    # order demos: fewest choices first (cheap branching near the root)
    order = sorted(range(D), key=lambda a: sizes[a])
    M = {(a, b): pm(a, b).max(axis=1) for a in range(D) for b in range(D) if a != b}  # best partner value per s_a
    # H[depth][b] = 1/2 sum_{c unassigned at depth, c != b} M[b, c]
    H = []
    for depth in range(D + 1):
        un = order[depth:]
        H.append({b: 0.5 * sum((M[(b, c)] for c in un if c != b), np.zeros(sizes[b])) for b in un})
    nodes = 0
    eps = 1e-9

    def rec(depth: int, cur: float, L: dict, assign: dict):
        nonlocal best_val, best_x, nodes
        nodes += 1
        if nodes > max_nodes:
            raise InvalidParameter(
                f"the joint search stopped after max_nodes = {max_nodes} branch-and-bound nodes; raise 'max_nodes' or use joint=False."
            )
        if depth == D:
            if cur > best_val + 1e-12:
                best_val, best_x = cur, [assign[a] for a in range(D)]
            return
        a = order[depth]
        un = order[depth + 1 :]
        gain = L[a]  # value of each s_a against the assigned demos
        opt = gain + H[depth][a]
        rest = sum(float((L[b] + H[depth][b]).max()) for b in un)
        for s in np.argsort(-opt, kind="stable"):
            if cur + opt[s] + rest <= best_val + eps * (1 + abs(best_val)):
                break
            newL = {b: L[b] + pm(a, b)[s] for b in un}
            # tighter bound with a assigned
            bound = cur + gain[s] + sum(float((newL[b] + H[depth + 1][b]).max()) for b in un)
            if bound <= best_val + eps * (1 + abs(best_val)):
                continue
            assign[a] = int(s)
            rec(depth + 1, cur + float(gain[s]), newL, assign)
            del assign[a]

    rec(0, 0.0, {b: np.zeros(sizes[b]) for b in range(D)}, {})
    return best_val, best_x, nodes


def _default_joint(demos, ivs, sims, n, params, brute: bool):
    D = len(demos)
    chains = [_all_chains(iv.comp, n) for iv in ivs]
    sizes = [len(c) for c in chains]
    P = {(a, b): _pair_matrix(sims[a][b], chains[a], chains[b]) for a, b in itertools.combinations(range(D), 2)}
    nodes = None
    if brute:
        total = np.zeros(sizes)
        for (a, b), M in P.items():
            shp = [1] * D
            shp[a], shp[b] = sizes[a], sizes[b]
            total = total + M.reshape(shp)
        flat = int(np.argmax(total))
        x = [int(v) for v in np.unravel_index(flat, sizes)]
        val = float(total.ravel()[flat])
    else:
        val, x, nodes = _joint_bnb(P, sizes, params.max_nodes)
    ranked = []
    for a in range(D):
        v = sum((P[(a, b)][:, x[b]] if a < b else P[(b, a)][x[b], :]) for b in range(D) if b != a)
        order = np.argsort(-v, kind="stable")
        if not brute:
            order = order[: params.top_k]
        # chosen first even under exact ties
        order = [x[a]] + [int(o) for o in order if o != x[a]]
        if not brute:
            order = order[: params.top_k]
        ranked.append([(float(v[o]), tuple(int(c) for c in chains[a][o])) for o in order])
    return ranked, _size_score([r[0][1] for r in ranked], sims, params.segment_cost), nodes


def _default(demos: list[DemoCandidates], params: SelectParams, brute: bool) -> Selection:
    t0 = time.perf_counter()
    ns, warnings = _sizes(demos, params)
    ivs = [_demo_intervals(d, params.shape_samples) for d in demos]
    D = len(demos)
    coverage_term = params.coverage_weight / (D - 1) if D > 1 else 0.0
    rest_term = params.rest_weight / (D - 1) if D > 1 else 0.0
    sims = [[_similarity(ivs[a], ivs[b], params.warp_weight, coverage_term, rest_term) if a != b else None for b in range(D)] for a in range(D)]
    too_many_demos = params.joint and not brute and D > JOINT_MAX_DEMOS
    if too_many_demos:
        warnings.append(f"{D} demos (> {JOINT_MAX_DEMOS}): the joint search would take too long, so the per-demo summed ranking chose instead")
    results = {}
    for n in ns:
        if any(_counts(iv.comp, n)[1] == 0 for iv in ivs):
            if len(ns) == 1:
                raise _no_choice_error(demos, n)
            continue
        stats = {"valid_choices": float(sum(_counts(iv.comp, n)[1] for iv in ivs))}
        joint = params.joint and not too_many_demos
        largest = max(_counts(iv.comp, n)[1] for iv in ivs)
        if joint and not brute and largest > JOINT_MAX_CHOICES:
            warnings.append(
                f"N = {n}: a demo has {int(largest)} valid choices (> {JOINT_MAX_CHOICES}); the joint search would not fit in memory, "
                "so the per-demo summed ranking chose instead"
            )
            joint = False
        if joint:
            try:
                ranked, obj, nodes = _default_joint(demos, ivs, sims, n, params, brute)
            except InvalidParameter as exc:
                warnings.append(f"N = {n}: {exc}; the per-demo summed ranking chose instead")
                ranked, obj = _default_per_demo(demos, ivs, sims, n, params, brute)
            else:
                if nodes is not None:
                    stats["bnb_nodes"] = float(nodes)
        else:
            ranked, obj = _default_per_demo(demos, ivs, sims, n, params, brute)
        results[n] = (ranked, obj, stats)
    if not results:
        raise _no_choice_error(demos, 1)
    size_scores = {n: r[1] for n, r in results.items()}
    n = max(size_scores, key=lambda k: (size_scores[k], k))
    ranked, _, stats = results[n]
    choices, best = [], {}
    for d, iv, r in zip(demos, ivs, ranked):
        best[d.demo] = _to_choice(iv, r[0][1])
        for rank, (score, chain) in enumerate(r):
            bi, ej = _to_choice(iv, chain)
            choices.append(Choice(d.demo, tuple(d.begins[list(bi)].tolist()), tuple(d.ends[list(ej)].tolist()), score, rank == 0))
    sel = _finish(demos, n, choices, best, warnings, size_scores, t0)
    sel.stats = stats
    return sel


# ----------------------------------------------------------------------------------------------
# entry points


def select(demos: list[DemoCandidates], params: SelectParams = SelectParams()) -> Selection:
    """Choose the true markers of every demo (SPEC section 5); see the module docstring for the
    two modes. Default mode: exact and polynomial (per-demo ranking) or exact branch and bound
    (joint); ``choices`` holds the ``top_k`` best choices per demo. Thesis mode: the thesis's
    enumeration, batched; ``choices`` holds every valid choice with its summed correlation."""
    demos = list(demos)
    _check_demos(demos)
    if params.mode == "thesis":
        return _thesis(demos, params, batched=True)
    return _default(demos, params, brute=False)


def select_brute_force(demos: list[DemoCandidates], params: SelectParams = SelectParams()) -> Selection:
    """Plain enumeration of the same objective as :func:`select` (for proofs and the bench):
    thesis mode calls :func:`thesis_pair_score` once per comparison; default mode scores every
    pair of valid choices (per-demo ranking) or every combination of one choice per demo
    (joint). ``choices`` holds every valid choice of every demo, best first per demo."""
    demos = list(demos)
    _check_demos(demos)
    if params.mode == "thesis":
        return _thesis(demos, params, batched=False)
    return _default(demos, params, brute=True)


# ----------------------------------------------------------------------------------------------
# synthetic inputs (tests and bench)


def min_jerk_speed(s: np.ndarray) -> np.ndarray:
    """Speed profile of a minimum-jerk move of unit length over unit time, s in [0, 1] (peak 1.875)."""
    s = np.clip(s, 0.0, 1.0)
    return 30.0 * s**2 * (1.0 - s) ** 2


def synthetic_demos(
    rng: np.random.Generator,
    n_demos: int,
    n_true: int,
    n_false: int | list[int],
    dt: float = 0.01,
    channels: int = 3,
    noise: float = 0.002,
    jitter: float = 0.02,
) -> tuple[list[DemoCandidates], dict[int, list[tuple[float, float]]]]:
    """Demos made of n_true minimum-jerk velocity bumps with random timing (durations 0.6-1.4 s
    scaled by +-20 % per demo, rests 0.3-0.6 s) in fixed per-segment directions, plus n_false[d]
    false candidate segments: a true bump split by a dip (a false end and a false begin inside it,
    Fig 5-1) or a small spurious bump in a rest. Candidates = true markers + false ones, jittered
    by +-jitter [s]. The activity is the speed (the signal's norm), as in the pipeline. Returns
    the demos and their true markers."""
    nf = list(n_false) if isinstance(n_false, (list, tuple)) else [int(n_false)] * n_demos
    base_dur = rng.uniform(0.6, 1.4, n_true)
    amp = rng.uniform(0.1, 0.3, n_true)  # m / s scale
    dirs = rng.normal(size=(n_true, channels))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    demos, truth = [], {}
    for d in range(n_demos):
        stretch = rng.uniform(0.8, 1.2)
        t_cur = rng.uniform(0.3, 0.6)
        segs = []
        for k in range(n_true):
            dur = base_dur[k] * stretch * rng.uniform(0.9, 1.1)
            segs.append((t_cur, t_cur + dur))
            t_cur += dur + rng.uniform(0.3, 0.6)
        T = t_cur + 0.3
        t = np.arange(int(round(T / dt)) + 1) * dt
        sig = np.zeros((len(t), channels))
        n_dip = min(int(rng.binomial(nf[d], 0.5)), n_true)  # the rest are spurious bumps
        dip_segs = rng.choice(n_true, size=n_dip, replace=False)
        gap_slots = rng.choice(n_true, size=nf[d] - n_dip, replace=True)
        begins, ends = [], []
        for k, (b, e) in enumerate(segs):
            speed = amp[k] * min_jerk_speed((t - b) / (e - b))
            if k in dip_segs:
                c = b + (e - b) * rng.uniform(0.4, 0.6)
                speed = speed * (1.0 - 0.8 * np.exp(-0.5 * ((t - c) / (0.04 * (e - b))) ** 2))
                ends.append(c - 0.03)
                begins.append(c + 0.03)
            sig += speed[:, None] * (dirs[k] + rng.normal(scale=0.05, size=channels))[None, :]
            begins.append(b)
            ends.append(e)
        for k in gap_slots:  # a small bump in the rest after segment k (or before the first)
            lo = segs[k][1]
            hi = segs[k + 1][0] if k + 1 < n_true else T
            w = 0.4 * (hi - lo)
            c = 0.5 * (lo + hi)
            sb, se = c - 0.5 * w, c + 0.5 * w
            sig += (0.15 * amp[k] * min_jerk_speed((t - sb) / (se - sb)))[:, None] * rng.normal(size=channels)[None, :]
            begins.append(sb)
            ends.append(se)
        sig += rng.normal(scale=noise, size=sig.shape)
        begins = np.clip(np.sort(np.array(begins) + rng.uniform(-jitter, jitter, len(begins))), 0.0, t[-1])
        ends = np.clip(np.sort(np.array(ends) + rng.uniform(-jitter, jitter, len(ends))), 0.0, t[-1])
        demos.append(DemoCandidates(demo=d, t=t, signal=sig, begins=begins, ends=ends, activity=np.linalg.norm(sig, axis=1)))
        truth[d] = segs
    return demos, truth
