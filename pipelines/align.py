"""Stage `align`: canonical timing and motion (thesis 5.3, SPEC section 6).

Every chosen marker is averaged over all demos, and so is the demo length after the last end.
Each demo's warp maps canonical time tau to demo time t: the PCHIP through the knots
(0 -> 0), (average marker -> the demo's marker) and (average end -> the demo's end). PCHIP
keeps the warp monotone (time never runs backwards, Fig 3-5). Every demo is resampled (PCHIP
again) on the uniform canonical grid; demos at the same object point are averaged into one
canonical motion, and all demos together into the dataset's. The end-effector speed (from the
0.2 s spline of SPEC section 3) is aligned and averaged too: the canonical speed profile, whose peak
shows whether the averaging kept the extrema (an average of paths that go in different
directions would lose speed for a reason that has nothing to do with timing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from pipelines.derivatives import velocities
from pipelines.io import arrow_of
from schemas.artifacts import ALIGNED, ALIGNMENT, CANONICAL
from schemas.dataset import numpy_of
from schemas.errors import bad_parameter

POSITION_COLUMNS = ("ee_x", "ee_y", "ee_z")
SPEED_KNOTS = 0.2  # s: the thesis's velocity filter (SPEC section 3), so every path's speed is taken alike


@dataclass(frozen=True)
class AlignParams:
    """grid_dt: canonical sample spacing [s] (thesis 0.01 s); same_point: demos whose object
    points lie closer than this are at the same point and averaged together [m]; peak_knots
    (beyond the thesis): the time of each segment's peak speed is a knot too, so that the
    extrema of the demos coincide in canonical time and the average keeps them (the thesis
    aligns the markers only, and a segment's peak drifts inside it from demo to demo);
    closest_knots: the time the hand passes closest to the object inside a segment is a knot
    too (the strike of a swat), where every demo has one."""

    grid_dt: float = 0.01
    same_point: float = 0.005
    peak_knots: bool = True
    closest_knots: bool = False

    def __post_init__(self) -> None:
        if not 0.0 < self.grid_dt <= 0.1:
            raise bad_parameter("align", "grid_dt", self.grid_dt, "a float in (0, 0.1] s")


@dataclass
class Warp:
    """tau -> t of one demo: PCHIP through (tau_knots, t_knots) [s], tau_knots strictly
    increasing, t_knots non-decreasing (PCHIP keeps the warp monotone, flat where t repeats)."""

    tau_knots: np.ndarray
    t_knots: np.ndarray

    def __call__(self, tau: np.ndarray) -> np.ndarray:
        from scipy.interpolate import PchipInterpolator

        return np.clip(PchipInterpolator(self.tau_knots, self.t_knots)(tau), self.t_knots[0], self.t_knots[-1])


def average_knots(markers: dict[int, np.ndarray], lengths: dict[int, float]) -> np.ndarray:
    """Canonical knots [s]: 0, the average of each marker, the average end of the demos."""
    demos = sorted(markers)
    m = np.stack([markers[d] for d in demos])
    tail = np.mean([lengths[d] - markers[d][-1] for d in demos])
    avg = m.mean(axis=0)
    return np.concatenate([[0.0], avg, [avg[-1] + max(tail, 0.0)]])


def warps(markers: dict[int, np.ndarray], lengths: dict[int, float]) -> tuple[np.ndarray, dict[int, Warp]]:
    """The canonical knots and every demo's warp. markers: demo -> [b1, e1, ..., bN, eN] [s]."""
    tau = average_knots(markers, lengths)
    # One knot set for every demo (a skill interpolates each knot's time over the object point):
    # only a knot that coincides with the previous one in canonical time goes, in all demos. A
    # demo's own repeated time (a first begin at 0, a last end at its last sample) stays, as a
    # flat stretch of its warp.
    keep = np.concatenate([[True], np.diff(tau) > 1e-9])
    out = {}
    for d, m in markers.items():
        t = np.concatenate([[0.0], m, [lengths[d]]])
        out[d] = Warp(tau[keep], t[keep])
    return tau, out


def object_frame(x: np.ndarray, O: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Positions x (T, 3) [m] in the object's frame: R^T (x - O) when the orientation (a unit
    quaternion x, y, z, w) is tracked, x - O (translation only, the thesis) when it is NaN."""
    if np.all(np.isfinite(quat)):
        from scipy.spatial.transform import Rotation

        return (x - O) @ Rotation.from_quat(quat).as_matrix()  # rows: R^T (x - O)
    return x - O


def resample(t_demo: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """values (T, C) sampled at t_demo, evaluated at t by PCHIP (time-domain resampling)."""
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(t_demo, values, axis=0, extrapolate=False)(np.clip(t, t_demo[0], t_demo[-1]))


def align(demos: pa.Table, markers: pa.Table, joint_names: list[str], params: AlignParams = AlignParams()) -> dict[str, tuple[pa.Table, dict]]:
    """alignment, aligned and canonical tables of a dataset from its demos and chosen markers."""
    col = {n: numpy_of(demos.column(n)) for n in demos.column_names if demos.schema.field(n).type != pa.string()}
    mk = {n: numpy_of(markers.column(n)) for n in ("demo", "segment", "begin_t", "end_t")}
    chosen: dict[int, np.ndarray] = {}
    for d in np.unique(mk["demo"]):
        rows = np.argsort(mk["segment"][mk["demo"] == d])
        b, e = mk["begin_t"][mk["demo"] == d][rows], mk["end_t"][mk["demo"] == d][rows]
        chosen[int(d)] = np.stack([b, e], axis=1).ravel()
    lengths = {d: float(col["t"][col["demo"] == d].max()) for d in chosen}
    if params.peak_knots:
        inner = {d: _inner_knots(col, d, m, params.closest_knots) for d, m in chosen.items()}
        if len({len(v) for v in inner.values()}) == 1:  # the same knots in every demo, or none
            chosen = inner
    tau_knots, warp_of = warps(chosen, lengths)
    tau = np.arange(0.0, tau_knots[-1] + 1e-9, params.grid_dt)
    channels = list(joint_names) + list(POSITION_COLUMNS) + ["speed"]
    point_cols = ("O_x", "O_y", "O_z")
    aligned_parts: dict[str, list[np.ndarray]] = {k: [] for k in ["demo", "tau", "t", *channels, "rel_x", "rel_y", "rel_z"]}
    per_demo = {}
    for d in sorted(chosen):
        rows = col["demo"] == d
        t_demo = col["t"][rows]
        t_of_tau = warp_of[d](tau)
        ee_demo = np.stack([col[c][rows] for c in POSITION_COLUMNS], axis=1)
        speed = np.linalg.norm(velocities(t_demo, ee_demo, SPEED_KNOTS), axis=1)
        values = resample(t_demo, np.column_stack([col[c][rows] for c in channels[:-1]] + [speed]), t_of_tau)
        O = np.array([col[c][rows][0] for c in point_cols])
        quat = np.array([col[f"O_q{a}"][rows][0] for a in "xyzw"]) if "O_qw" in col else np.full(4, np.nan)
        per_demo[d] = (values, O, quat)
        aligned_parts["demo"].append(np.full(len(tau), d, np.int32))
        aligned_parts["tau"].append(tau)
        aligned_parts["t"].append(t_of_tau)
        for j, c in enumerate(channels):
            aligned_parts[c].append(values[:, j])
        ee = values[:, len(joint_names) : len(joint_names) + 3]
        rel = object_frame(ee, O, quat)
        for j, a in enumerate("xyz"):
            aligned_parts[f"rel_{a}"].append(rel[:, j])
    aligned_schema = ALIGNED.arrow_schema(joint_names)
    aligned = pa.Table.from_arrays([arrow_of(np.concatenate(aligned_parts[f.name]), f.type) for f in aligned_schema], schema=aligned_schema)

    knot_rows: dict[str, list] = {"demo": [], "knot": [], "tau": [], "t": []}
    for d, w in sorted(warp_of.items()):
        for k, (a, b) in enumerate(zip(w.tau_knots, w.t_knots)):
            knot_rows["demo"].append(d)
            knot_rows["knot"].append(k)
            knot_rows["tau"].append(float(a))
            knot_rows["t"].append(float(b))
    alignment_schema = ALIGNMENT.arrow_schema([])
    alignment = pa.Table.from_arrays(
        [arrow_of(np.asarray(knot_rows[f.name], np.int32 if f.type == pa.int32() else float), f.type) for f in alignment_schema],
        schema=alignment_schema,
    )

    groups = _groups({d: O for d, (_, O, _) in per_demo.items()}, params.same_point)
    canon_parts: dict[str, list] = {k: [] for k in ["group", "n_demos", "tau", *channels, "rel_x", "rel_y", "rel_z"]}
    for name, members in groups:
        stack = np.stack([per_demo[d][0] for d in members])
        mean = stack.mean(axis=0)
        rel = np.stack([object_frame(per_demo[d][0][:, len(joint_names) : len(joint_names) + 3], per_demo[d][1], per_demo[d][2]) for d in members]).mean(axis=0)
        canon_parts["group"] += [name] * len(tau)
        canon_parts["n_demos"].append(np.full(len(tau), len(members), np.int32))
        canon_parts["tau"].append(tau)
        for j, c in enumerate(channels):
            canon_parts[c].append(mean[:, j])
        for j, a in enumerate("xyz"):
            canon_parts[f"rel_{a}"].append(rel[:, j])
    canon_schema = CANONICAL.arrow_schema(joint_names)
    canon_cols = []
    for f in canon_schema:
        if f.name == "group":
            canon_cols.append(pa.array(canon_parts["group"], pa.string()))
        else:
            canon_cols.append(arrow_of(np.concatenate(canon_parts[f.name]), f.type))
    canonical = pa.Table.from_arrays(canon_cols, schema=canon_schema)
    meta = {"canonical_knots": tau_knots.tolist(), "grid_dt": params.grid_dt, "groups": {n: m for n, m in groups}}
    return {ALIGNMENT.file: (alignment, meta), ALIGNED.file: (aligned, meta), CANONICAL.file: (canonical, meta)}


def _inner_knots(col: dict, demo: int, markers: np.ndarray, closest: bool) -> np.ndarray:
    """Each segment's markers with knots inside it: the time of its peak speed and, when
    `closest`, the time the hand passes closest to the object point (a swat's strike) unless
    that is at the segment's edge (a press ends on the button: its marker is that knot)."""
    rows = col["demo"] == demo
    t = col["t"][rows]
    x = np.stack([col[c][rows] for c in POSITION_COLUMNS], axis=1)
    O = np.array([col[f"O_{a}"][rows][0] for a in "xyz"])
    speed = np.linalg.norm(velocities(t, x, SPEED_KNOTS), axis=1)
    out: list[float] = []
    for b, e in markers.reshape(-1, 2):
        inside = np.nonzero((t > b) & (t < e))[0]
        knots = [b]
        if len(inside):
            knots.append(float(t[inside[np.argmax(speed[inside])]]))
            if closest and np.all(np.isfinite(O)):
                k = inside[np.argmin(np.linalg.norm(x[inside] - O, axis=1))]
                margin = 0.15 * (e - b)
                if b + margin < t[k] < e - margin:
                    knots.append(float(t[k]))
        out += sorted(set(knots)) + [e]
    return np.asarray(out)


def _groups(points: dict[int, np.ndarray], same_point: float) -> list[tuple[str, list[int]]]:
    """'all', then one group per object point shared by two or more demos."""
    out = [("all", sorted(points))]
    left = sorted(points)
    k = 0
    while left:
        d = left.pop(0)
        members = [d] + [e for e in left if np.linalg.norm(points[e] - points[d]) < same_point]
        left = [e for e in left if e not in members]
        if len(members) >= 2:
            out.append((f"point_{k}", members))
            k += 1
    return out
