"""Stage `segment`: candidate markers from the MSV (thesis chapter 4, SPEC section 4).

Automatic thresholds: mu and sigma are the time mean and standard deviation of the demo's MSV;
c = mu - sigma/2 and c*k = mu + sigma/2. When mu - sigma/2 <= 0 the rule breaks; c is then
the `fallback_quantile` of the MSV (and a warning says so).

The detector (Mataric, as the thesis states it): a *begin* at t when MSV(t-1) <= c < MSV(t) and
the MSV exceeds c*k later before it falls below c again; an *end* at t when
MSV(t-1) >= c > MSV(t) and the MSV exceeded c*k since the last begin. A demo that starts
moving gets a begin at its first sample; one still moving at its last sample gets an end there.

Refinement (default mode): a threshold crossing lies inside the true segment (with a
minimum-jerk profile, about a tenth of the segment's duration late at a begin, early at an end).
Each candidate is moved to where the motion really starts or stops, by fitting a minimum-jerk
edge: to the normalised speed (16 u^2 (1 - u)^2 inverted per sample gives a line in t) and to
the positions projected on the direction of travel (b + A s((t - t0) / T), with T from the
speed peak; positions integrate the velocity's noise away) - `refine_fit` chooses either or
both.

Beyond the thesis, each an option measured against the plain detector: a fully dynamic c (the
previous local minimum of the MSV plus a fraction of the rise), and direction-change
candidates (peaks of the turning rate of the end-effector velocity while it moves).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import pyarrow as pa

from pipelines.derivatives import THESIS_TACTILE_FACTOR
from pipelines.io import arrow_of
from schemas.artifacts import CANDIDATES
from schemas.dataset import numpy_of
from schemas.errors import bad_parameter

STILL_SPEED = 0.005  # m/s: a demo whose end effector never moves faster never moves
STILL_FRACTION = 0.1  # a demo whose peak speed is below this fraction of the demos' median never moves
DIP_DEPTH = 0.25  # an MSV dip counts when below this fraction of its lower neighbouring peak
JOINT_PROMINENCE = 0.05  # rad: a joint extremum counts when this prominent
PEAK_PROMINENCE = 0.15  # a speed peak inside a segment counts when this prominent (fraction of its max)
NOISE_FACTOR = 2.0  # the still speed floor is this times the median speed below c
NOISE_PEAK = 25.0  # an extra scale's c*k must exceed this times the MSV of a still demo (speed: 5x)
NOISE_QUANTILE = 0.1  # the still MSV: this quantile of the demo's MSV
SCALE_STEP = 4.0  # each extra scale divides c and c*k by this (over-complete candidates)
EDGE_LOW, EDGE_HIGH = 0.08, 0.75  # the part of a speed edge that is fitted (fractions of its peak)
def find_peaks(x, **kwargs):
    """scipy.signal.find_peaks, imported on first use (a cached rerun never needs scipy)."""
    from scipy.signal import find_peaks as scipy_find_peaks

    return scipy_find_peaks(x, **kwargs)


SOURCES = ("auto", "ee", "cmd_ee", "joint", "ee+joint")
TACTILE_TERMS = ("none", "thesis", "weighted")
REFINE_FITS = ("speed", "position", "both")
MSV_COLUMN = {"ee": "msv_ee", "cmd_ee": "msv_cmd_ee", "joint": "msv_joint"}
MODES = ("default", "thesis")


@dataclass(frozen=True)
class SegmentParams:
    """Parameters of `segment`.

    mode: 'thesis' (SPEC section 4 exactly: one threshold, crossings unrefined, the literal
    tactile term) or 'default' (ours); source: the MSV's signal: 'ee' (measured end effector),
    'cmd_ee' (commanded: the suit's, the teacher's own motion), 'joint' (sum over joints), or
    'auto' (cmd_ee when the dataset has action, else ee); tactile: the tactile term ('none',
    'thesis': + dw/dt / 10000, 'weighted': + weight (dw/dt)^2, or None: 'thesis' in thesis
    mode, 'none' in default mode); fallback_quantile: c when mu - sigma/2 <= 0 (a fraction in
    (0, 1)); refine: move each candidate to the fitted onset (None: on in default mode);
    refine_knot_spacing: knots of the light spline whose speed the onset fit uses [s];
    refine_fit: 'speed' (invert the minimum-jerk speed edge), 'position' (fit the minimum-jerk
    position edge) or 'both' (each crossing yields both refined candidates: over-complete);
    dynamic_c: c from the previous local minimum (option); direction_change: add turning-rate
    candidates (option); joint_extrema: add the extrema of every joint angle while moving
    (option; the Robonaut work used one joint's extremum, thesis 4.2); speed_dips: add an end
    and a begin at every deep dip of the MSV that stays above c (a motion that slows without
    stopping, like a reach that turns into a grasp; None: on in default mode); 'ee+joint' as source is
    the weighted sum msv_ee + (mean msv_ee / mean msv_joint) msv_joint; scales: how many thresholds (c, c/4, c/16, ...) feed the union of
    candidates (None: 3 in default mode, 1 in thesis mode); merge_within: candidates of one
    kind closer than this are one [s]."""

    mode: str = "default"
    source: str = "auto"
    tactile: str | None = None
    fallback_quantile: float = 0.5
    refine: bool | None = None
    refine_knot_spacing: float = 0.05
    refine_fit: str = "both"
    dynamic_c: bool = False
    direction_change: bool = False
    joint_extrema: bool = False
    speed_dips: bool | None = None
    scales: int | None = None
    merge_within: float = 0.06

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise bad_parameter("segment", "mode", self.mode, f"one of {list(MODES)}")
        if self.source not in SOURCES:
            raise bad_parameter("segment", "source", self.source, f"one of {list(SOURCES)}")
        if self.tactile is not None and self.tactile not in TACTILE_TERMS:
            raise bad_parameter("segment", "tactile", self.tactile, f"one of {list(TACTILE_TERMS)}")
        if self.refine_fit not in REFINE_FITS:
            raise bad_parameter("segment", "refine_fit", self.refine_fit, f"one of {list(REFINE_FITS)}")
        if not 0.0 < self.fallback_quantile < 1.0:
            raise bad_parameter("segment", "fallback_quantile", self.fallback_quantile, "a float in (0, 1)")

    @property
    def dips(self) -> bool:
        return (self.mode == "default") if self.speed_dips is None else self.speed_dips

    @property
    def tactile_term(self) -> str:
        return ("thesis" if self.mode == "thesis" else "none") if self.tactile is None else self.tactile

    @property
    def n_scales(self) -> int:
        return (3 if self.mode == "default" else 1) if self.scales is None else self.scales

    @property
    def refining(self) -> bool:
        return (self.mode == "default") if self.refine is None else self.refine


@dataclass
class Thresholds:
    """c and c*k of one demo's MSV, and whether the thesis rule broke (mu - sigma/2 <= 0)."""

    c: float
    ck: float
    fallback: bool


@dataclass
class Candidates:
    """One demo's candidates, in time order per kind.

    begins, ends: times [s]; *_crossing: the threshold crossing each came from [s] (NaN for a
    direction change); *_scale: which threshold (0 = c, 1 = c/4, ...; -1 direction change).
    """

    begins: np.ndarray
    ends: np.ndarray
    begins_crossing: np.ndarray
    ends_crossing: np.ndarray
    begins_scale: np.ndarray
    ends_scale: np.ndarray
    thresholds: Thresholds
    warnings: list[str] = field(default_factory=list)


def thresholds(msv: np.ndarray, fallback_quantile: float) -> Thresholds:
    mu, sigma = float(np.mean(msv)), float(np.std(msv))
    c, ck = mu - 0.5 * sigma, mu + 0.5 * sigma
    if c <= 0.0:
        c = float(np.quantile(msv, fallback_quantile))
        return Thresholds(c=c, ck=max(ck, c), fallback=True)
    return Thresholds(c=c, ck=ck, fallback=False)


def mataric(msv: np.ndarray, c: float | np.ndarray, ck: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Begin and end sample indices of the Mataric detector (c, ck scalars or per-sample arrays)."""
    n = len(msv)
    c = np.broadcast_to(np.asarray(c, float), (n,))
    ck = np.broadcast_to(np.asarray(ck, float), (n,))
    above = msv > c
    begins, ends = [], []
    k = 0
    while k < n:
        if above[k] and (k == 0 or not above[k - 1]):
            # the excursion above c that starts at k: where does it fall below c again?
            stop = k + int(np.argmax(~above[k:])) if (~above[k:]).any() else n
            if np.any(msv[k:stop] > ck[k:stop]):
                begins.append(k)
                ends.append(stop if stop < n else n - 1)
            k = stop
        k += 1
    return np.asarray(begins, int), np.asarray(ends, int)


def dynamic_threshold(msv: np.ndarray, th: Thresholds, window: int) -> tuple[np.ndarray, np.ndarray]:
    """c(t) = the MSV's running minimum over the last `window` samples plus 10 % of the
    static c, with the static ratio ck / c kept (thesis 4.2's 'fully dynamic constant c')."""
    from scipy.ndimage import minimum_filter1d

    local_min = minimum_filter1d(msv, size=window, origin=(window - 1) // 2)
    c = local_min + 0.1 * th.c
    ratio = th.ck / th.c if th.c > 0 else 1.0
    return c, c * ratio


def _edge_fit(t: np.ndarray, ratio: np.ndarray, rising: bool, low: float = 0.08) -> float | None:
    """t0 (rising) or t1 (falling) of a minimum-jerk speed edge from normalised speeds.

    A minimum-jerk segment of duration T from t0 has speed / peak = 16 u^2 (1 - u)^2 with
    u = (t - t0) / T; inverting it on the edge gives u per sample, and t = t0 + T u is a line.
    """
    keep = (ratio > low) & (ratio < EDGE_HIGH)
    if keep.sum() < 3:
        return None
    root = np.sqrt(np.clip(1.0 - np.sqrt(ratio[keep]), 0.0, 1.0))
    u = 0.5 * (1.0 - root) if rising else 0.5 * (1.0 + root)
    slope, intercept = np.polyfit(u, t[keep], 1)
    if slope <= 0.0:
        return None
    return float(intercept) if rising else float(intercept + slope)


def _min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _position_edge_fit(t: np.ndarray, x: np.ndarray, t_peak: float, rising: bool) -> float | None:
    """t0 (rising) or t1 (falling) of a minimum-jerk position edge that peaks in speed at t_peak.

    x (T, 3) [m] over the edge and the still stretch beside it. A minimum-jerk submovement
    from t0 peaks in speed at t0 + T/2, so T = 2 (t_peak - t0) and only t0 is searched (on the
    sample grid); the positions, projected on the direction of travel, are fitted by
    b + A s((t - t0) / T) linearly. Positions integrate the velocity's noise away.
    """
    if len(t) < 8:
        return None
    direction = x[-1] - x[0]
    norm = float(np.linalg.norm(direction))
    if norm <= 0.0:
        return None
    p = (x - x[0]) @ (direction / norm)
    best, best_edge = np.inf, None
    candidates = t[t < t_peak - 0.02] if rising else t[t > t_peak + 0.02]
    for edge in candidates:
        half = (t_peak - edge) if rising else (edge - t_peak)
        T = 2.0 * half
        start = edge if rising else edge - T
        basis = _min_jerk((t - start) / T)
        A = np.stack([np.ones_like(basis), basis], axis=1)
        coef, *_ = np.linalg.lstsq(A, p, rcond=None)
        r = float(np.sum((A @ coef - p) ** 2))
        if r < best:
            best, best_edge = r, float(edge)
    return best_edge


def refine(t: np.ndarray, speed: np.ndarray, begins: np.ndarray, ends: np.ndarray, noise: float = 0.0, position: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Move each begin back (each end forward) to where the motion really starts (stops).

    Within each candidate segment the edge next to the marker is fitted by the minimum-jerk
    speed profile (`_edge_fit`), up to the first (from the last) local peak of the speed. A
    marker at the demo's first (last) sample, or an edge too short to fit, stays where it is.
    `noise` [same unit as speed] is the speed of a still demo (sensor noise, tremor): the fitted
    part of an edge starts above it.
    """
    new_b, new_e = t[begins].astype(float), t[ends].astype(float)
    n = len(t)
    for j, (b, e) in enumerate(zip(begins, ends)):
        lo = ends[j - 1] if j > 0 else 0
        hi = begins[j + 1] if j + 1 < len(begins) else n - 1
        inside = speed[b : e + 1]
        if len(inside) < 3:
            continue
        peaks, _ = find_peaks(inside, prominence=PEAK_PROMINENCE * inside.max())
        first = b + (int(peaks[0]) if len(peaks) else int(np.argmax(inside)))
        last = b + (int(peaks[-1]) if len(peaks) else int(np.argmax(inside)))
        if b > 0:
            low = max(EDGE_LOW, noise / speed[first])
            ratio = speed[lo : first + 1] / speed[first]
            quiet = np.nonzero(ratio < low)[0]
            start = lo + (int(quiet[-1]) if len(quiet) else 0)  # the contiguous edge only
            if position is not None:
                still = lo + int(np.argmin(speed[lo : b + 1]))
                fit = _position_edge_fit(t[still : first + 1], position[still : first + 1], float(t[first]), rising=True)
            else:
                fit = _edge_fit(t[start : first + 1], ratio[start - lo :], rising=True, low=low)
            if fit is not None and t[lo] <= fit <= t[first]:
                new_b[j] = fit
        if e < n - 1:
            low = max(EDGE_LOW, noise / speed[last])
            ratio = speed[last : hi + 1] / speed[last]
            quiet = np.nonzero(ratio < low)[0]
            stop = last + (int(quiet[0]) if len(quiet) else hi - last)
            if position is not None:
                still = e + int(np.argmin(speed[e : hi + 1]))
                fit = _position_edge_fit(t[last : still + 1], position[last : still + 1], float(t[last]), rising=False)
            else:
                fit = _edge_fit(t[last : stop + 1], ratio[: stop - last + 1], rising=False, low=low)
            if fit is not None and t[last] <= fit <= t[hi]:
                new_e[j] = fit
    return new_b, new_e


def direction_changes(t: np.ndarray, v: np.ndarray, msv: np.ndarray, c: float) -> np.ndarray:
    """Times [s] of sharp turns of the velocity while moving: local maxima of the turning
    rate |d(v/|v|)/dt| above its 90th percentile (candidates of both kinds)."""
    speed = np.linalg.norm(v, axis=1)
    moving = msv > c
    unit = v / np.maximum(speed, 1e-12)[:, None]
    turn = np.linalg.norm(np.gradient(unit, t, axis=0), axis=1)
    turn[~moving] = 0.0
    if not moving.any():
        return np.empty(0)
    level = np.quantile(turn[moving], 0.9)
    peaks = (turn[1:-1] > turn[:-2]) & (turn[1:-1] >= turn[2:]) & (turn[1:-1] > level)
    return t[1:-1][peaks]


def merge_close(times: np.ndarray, crossing: np.ndarray, scale: np.ndarray, within: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times sorted; a run of times each closer than `within` [s] to the previous one is one
    candidate at the run's mean (its crossing and scale: the run's lowest scale)."""
    order = np.lexsort((scale, times))
    out_t, out_c, out_s = [], [], []
    run: list[int] = []
    for k in list(order) + [None]:
        if k is not None and (not run or times[k] - times[run[-1]] <= within):
            run.append(int(k))
            continue
        if run:
            first = min(run, key=lambda r: (scale[r], times[r]))
            out_t.append(float(np.mean(times[run])))
            out_c.append(float(crossing[first]))
            out_s.append(int(scale[first]))
        run = [int(k)] if k is not None else []
    return np.asarray(out_t), np.asarray(out_c), np.asarray(out_s, int)


def speed_dips(t: np.ndarray, msv: np.ndarray, c: float, depth: float = DIP_DEPTH) -> np.ndarray:
    """Times [s] of local minima of the MSV above c that fall below `depth` times the lower of
    the two peaks around them (in MSV, a quarter is half the speed)."""
    peaks, _ = find_peaks(msv)
    out = []
    for left, right in zip(peaks[:-1], peaks[1:]):
        k = left + int(np.argmin(msv[left : right + 1]))
        if msv[k] > c and msv[k] < depth * min(msv[left], msv[right]):
            out.append(t[k])
    return np.asarray(out, float)


def joint_extrema(t: np.ndarray, q: np.ndarray, msv: np.ndarray, c: float, prominence: float = JOINT_PROMINENCE) -> np.ndarray:
    """Times [s] of the local extrema of each joint angle (T, n) [rad] while the MSV is above c."""
    times = []
    moving = msv > c
    for j in range(q.shape[1]):
        for sign in (1.0, -1.0):
            peaks, _ = find_peaks(sign * q[:, j], prominence=prominence)
            times += [t[k] for k in peaks if moving[k]]
    return np.sort(np.asarray(times, float))


def segment_demo(t: np.ndarray, msv: np.ndarray, position: np.ndarray, velocity: np.ndarray, params: SegmentParams, joints: np.ndarray | None = None) -> Candidates:
    """Candidates of one demo from its MSV (T,), positions (T, 3) [m], velocities (T, 3) [m/s]
    and, for the joint-extrema option, its joint angles (T, n) [rad]."""
    th = thresholds(msv, params.fallback_quantile)
    warnings = []
    if th.fallback:
        warnings.append(f"mu - sigma/2 <= 0: c is the {params.fallback_quantile:.0%} quantile of the MSV")
    dt = float(np.median(np.diff(t)))
    speed, noise = None, 0.0
    if params.refining:
        from pipelines.derivatives import velocities

        speed = np.linalg.norm(velocities(t, position, params.refine_knot_spacing), axis=1)
        still = msv < th.c
        noise = NOISE_FACTOR * float(np.median(speed[still])) if still.any() else 0.0
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("b", "e", "bc", "ec", "bs", "es")}
    peak_floor = NOISE_PEAK * float(np.quantile(msv, NOISE_QUANTILE))  # demos rest >= 10 % of the time
    for scale in range(params.n_scales):
        factor = SCALE_STEP**-scale
        if scale > 0 and th.ck * factor < peak_floor:
            break  # lower thresholds would only find the sensor's noise
        if params.dynamic_c:
            c, ck = dynamic_threshold(msv, th, max(3, int(round(1.0 / dt))))
            b_idx, e_idx = mataric(msv, c * factor, ck * factor)
        else:
            b_idx, e_idx = mataric(msv, th.c * factor, th.ck * factor)
        crossing_b, crossing_e = t[b_idx].astype(float), t[e_idx].astype(float)
        variants = [(crossing_b, crossing_e)]
        if speed is not None and len(b_idx):
            variants = []
            if params.refine_fit in ("speed", "both"):
                variants.append(refine(t, speed, b_idx, e_idx, noise))
            if params.refine_fit in ("position", "both"):
                variants.append(refine(t, speed, b_idx, e_idx, noise, position))
        for rb, re in variants:
            parts["b"].append(rb)
            parts["e"].append(re)
            parts["bc"].append(crossing_b)
            parts["ec"].append(crossing_e)
            parts["bs"].append(np.full(len(rb), scale))
            parts["es"].append(np.full(len(re), scale))
    extra = []
    if params.direction_change:
        extra.append(direction_changes(t, velocity, msv, th.c))
    if params.dips:
        extra.append(speed_dips(t, msv, th.c))
    if params.joint_extrema and joints is not None and joints.shape[1]:
        extra.append(joint_extrema(t, joints, msv, th.c))
    for turns in extra:
        for k in ("b", "e"):
            parts[k].append(turns)
        for k in ("bc", "ec"):
            parts[k].append(np.full(len(turns), np.nan))
        for k in ("bs", "es"):
            parts[k].append(np.full(len(turns), -1))
    cat = {k: np.concatenate(v) if v else np.empty(0) for k, v in parts.items()}
    begins = merge_close(cat["b"], cat["bc"], cat["bs"].astype(int), params.merge_within)
    ends = merge_close(cat["e"], cat["ec"], cat["es"].astype(int), params.merge_within)
    return Candidates(begins[0], ends[0], begins[1], ends[1], begins[2], ends[2], th, warnings)


def msv_signal(der: dict[str, np.ndarray], rows: np.ndarray, source: str, tactile: str, tactile_weight: float) -> np.ndarray:
    """The MSV of one demo: the source's squared speed plus the tactile term."""
    if source == "ee+joint":
        ee, joint = der["msv_ee"][rows], der["msv_joint"][rows]
        msv = ee + (ee.mean() / joint.mean() if joint.mean() > 0 else 0.0) * joint
    else:
        msv = der[MSV_COLUMN[source]][rows].copy()
    rate = der["tactile_rate"][rows]
    if tactile == "thesis":
        msv = msv + THESIS_TACTILE_FACTOR * rate
    elif tactile == "weighted":
        msv = msv + tactile_weight * rate**2
    return msv


def read_joint_names(demos: pa.Table) -> list[str]:
    """The joint columns of a demos table (those with an 'action.<joint>' twin)."""
    return [n for n in demos.column_names if f"action.{n}" in demos.column_names]


def resolve_source(params: SegmentParams, demos: dict[str, np.ndarray]) -> str:
    if params.source != "auto":
        return params.source
    has_command = np.all(np.isfinite(demos["cmd_ee_x"]))
    return "cmd_ee" if has_command else "ee"


def candidates(demos: pa.Table, derivatives_table: pa.Table, params: SegmentParams = SegmentParams()) -> tuple[pa.Table, dict]:
    """The candidates table of a dataset (schema CANDIDATES) and metadata: per-demo c, c*k,
    whether the thesis rule broke, the source and the warnings."""
    from pipelines.derivatives import tactile_weight

    d = {n: numpy_of(demos.column(n)) for n in ("demo", "t", "ee_x", "ee_y", "ee_z", "cmd_ee_x", "cmd_ee_y", "cmd_ee_z")}
    joint_names = [n for n in (read_joint_names(demos) if params.joint_extrema else [])]
    q_all = np.stack([numpy_of(demos.column(n)) for n in joint_names], axis=1) if joint_names else None
    der = {n: numpy_of(derivatives_table.column(n)) for n in derivatives_table.column_names if not n.startswith("v.")}
    source = resolve_source(params, d)
    prefix = "cmd_ee" if source == "cmd_ee" else "ee"
    position = np.stack([d[f"{prefix}_{a}"] for a in "xyz"], axis=1)
    velocity = np.stack([der[f"v_{prefix}_{a}"] for a in "xyz"], axis=1)
    ids = np.unique(d["demo"])
    base = MSV_COLUMN.get(source, "msv_ee")
    weight = tactile_weight(
        [float(der[base][d["demo"] == k].max()) for k in ids],
        [float((der["tactile_rate"][d["demo"] == k] ** 2).max()) for k in ids],
    )
    rows_out: dict[str, list] = {"demo": [], "kind": [], "t": [], "crossing_t": [], "scale": []}
    per_demo, warnings = {}, []
    peaks = {int(k): float(np.sqrt(np.max(der[base][d["demo"] == k]))) if source != "joint" else np.inf for k in ids}
    typical = float(np.median(list(peaks.values())))
    for k in ids:
        rows = d["demo"] == k
        if peaks[int(k)] < STILL_SPEED or peaks[int(k)] < STILL_FRACTION * typical:
            warnings.append(
                f"demo {int(k)} never moves (peak speed {peaks[int(k)]:.4f} m/s, the demos' median {typical:.4f} m/s): left out"
            )
            continue
        msv = msv_signal(der, rows, source, params.tactile_term, weight)
        c = segment_demo(d["t"][rows], msv, position[rows], velocity[rows], params, q_all[rows] if q_all is not None else None)
        per_demo[int(k)] = {"c": c.thresholds.c, "ck": c.thresholds.ck, "fallback": c.thresholds.fallback}
        warnings += [f"demo {int(k)}: {w}" for w in c.warnings]
        if len(c.begins) == 0:
            warnings.append(f"demo {int(k)}: no segment found (the demo never moves above c*k)")
        for kind, times, crossing, scale in (("begin", c.begins, c.begins_crossing, c.begins_scale), ("end", c.ends, c.ends_crossing, c.ends_scale)):
            for x, cr, sc in zip(times, crossing, scale):
                rows_out["demo"].append(int(k))
                rows_out["kind"].append(kind)
                rows_out["t"].append(float(x))
                rows_out["crossing_t"].append(float(cr))
                rows_out["scale"].append(int(sc))
    order = np.lexsort((np.asarray(rows_out["t"]), np.asarray([0 if k == "begin" else 1 for k in rows_out["kind"]]), np.asarray(rows_out["demo"])))
    schema = CANDIDATES.arrow_schema([])
    columns = {
        "demo": arrow_of(np.asarray(rows_out["demo"], np.int32)[order], pa.int32()),
        "kind": pa.array([rows_out["kind"][i] for i in order], pa.string()),
        "t": arrow_of(np.asarray(rows_out["t"], float)[order], pa.float64()),
        "crossing_t": arrow_of(np.asarray(rows_out["crossing_t"], float)[order], pa.float64()),
        "scale": arrow_of(np.asarray(rows_out["scale"], np.int32)[order], pa.int32()),
        "signal": pa.array([f"{base}+{params.tactile_term}"] * len(order), pa.string()),
    }
    table = pa.Table.from_arrays([columns[f.name] for f in schema], schema=schema)
    meta = {"source": source, "tactile_term": params.tactile_term, "tactile_weight": weight, "mode": params.mode, "thresholds": per_demo, "warnings": warnings}
    return table, meta
