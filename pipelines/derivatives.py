"""Stage `derivatives`: demos.parquet -> derivatives.parquet (smoothed velocities and MSV signals).

Thesis 3.3 and SPEC section 3: velocities are finite differences, then smoothed by a
least-squares cubic spline with knots every `knot_spacing` seconds (the thesis's low-pass, 0.2 s),
evaluated at the original samples. Then the mean squared velocity (MSV) signals of SPEC
section 4:

- `msv_joint` = sum_i (dq_i/dt)^2 [rad^2/s^2];
- `msv_ee` = |dx_EE/dt|^2 [m^2/s^2] (the thesis's default, of the measured end effector);
- `msv_cmd_ee`, the same of the commanded end effector (FK of `action`);
- `msv_tactile_thesis` = msv_ee + dw/dt / 10000, the thesis's literal formula (w in counts);
- `msv_tactile` = msv_ee + weight * (dw/dt)^2, sign-safe and unit-safe. The weight [m^2/counts^2]
  is chosen from the data so that a clean contact edge is as large as a typical motion peak:
  weight = median over demos of max(msv_ee) / median over demos of max((dw/dt)^2). It is 0
  for a dataset without tactile data or whose tactile signal never changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from pipelines.io import arrow_of
from schemas.artifacts import DERIVATIVES
from schemas.dataset import numpy_of
from schemas.errors import bad_parameter

THESIS_TACTILE_FACTOR = 1.0 / 10000.0  # thesis 4.1.3, (1/10000) dw/dt, w in counts


@dataclass(frozen=True)
class DerivativesParams:
    """knot_spacing: interior knot spacing of the smoothing spline [s], thesis value 0.2 s; it
    must stay short enough that contact events survive (thesis footnote 2)."""

    knot_spacing: float = 0.2

    def __post_init__(self) -> None:
        if not (isinstance(self.knot_spacing, (int, float)) and 0.0 < self.knot_spacing <= 2.0):
            raise bad_parameter("derivatives", "knot_spacing", self.knot_spacing, "a float in (0, 2] s")


def finite_difference(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Backward differences (x_j - x_{j-1}) / (t_j - t_{j-1}) (thesis 3.3); sample 0 copies sample 1."""
    v = np.empty_like(x, dtype=float)
    v[1:] = np.diff(x, axis=0) / np.diff(t)[:, None]
    v[0] = v[1] if len(x) > 1 else 0.0
    return v


def smooth(t: np.ndarray, v: np.ndarray, knot_spacing: float) -> np.ndarray:
    """Least-squares cubic spline through v (T, w) with knots every knot_spacing [s], at t."""
    from scipy.interpolate import make_lsq_spline  # imported here: a cached rerun never needs scipy

    t0, t1 = float(t[0]), float(t[-1])
    interior = np.arange(t0 + knot_spacing, t1 - 0.5 * knot_spacing, knot_spacing)
    knots = np.concatenate([[t0] * 4, interior, [t1] * 4])
    finite = np.all(np.isfinite(v), axis=1)
    if finite.sum() < len(knots):  # too short (or too sparse) for this spacing: no smoothing
        return v.copy()
    spline = make_lsq_spline(t[finite], v[finite], knots, k=3)
    return spline(t)


def velocities(t: np.ndarray, x: np.ndarray, knot_spacing: float) -> np.ndarray:
    """Smoothed velocity (T, w) of x (T, w) sampled at t [s]."""
    if x.shape[1] == 0:
        return np.empty_like(x, dtype=float)
    return smooth(t, finite_difference(t, x), knot_spacing)


def tactile_weight(msv_ee_peaks: list[float], tactile_rate_peaks: list[float]) -> float:
    """The weight that makes a typical contact edge as large as a typical motion peak."""
    motion = float(np.median(msv_ee_peaks)) if msv_ee_peaks else 0.0
    edge = float(np.median(tactile_rate_peaks)) if tactile_rate_peaks else 0.0
    return motion / edge if edge > 0.0 and np.isfinite(edge) else 0.0


def derivatives(demos: pa.Table, joint_names: list[str], params: DerivativesParams = DerivativesParams()) -> tuple[pa.Table, dict]:
    """The derivatives table of a demos table, and metadata (the tactile weight and the spacing)."""
    col = {name: numpy_of(demos.column(name)) for name in demos.column_names}
    demo_ids = col["demo"]
    n = len(demo_ids)
    out: dict[str, np.ndarray] = {"demo": demo_ids.astype(np.int32), "t": col["t"].astype(float)}
    q_v = np.empty((n, len(joint_names)))
    ee_v, cmd_v, w_v = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    q_all = np.stack([col[j] for j in joint_names], axis=1) if joint_names else np.empty((n, 0))
    ee_all = np.stack([col[f"ee_{a}"] for a in "xyz"], axis=1)
    cmd_all = np.stack([col[f"cmd_ee_{a}"] for a in "xyz"], axis=1)
    w_all = col["tactile"].astype(float)
    for d in np.unique(demo_ids):
        rows = demo_ids == d
        t = col["t"][rows]
        q_v[rows] = velocities(t, q_all[rows], params.knot_spacing)
        ee_v[rows] = velocities(t, ee_all[rows], params.knot_spacing)
        cmd = cmd_all[rows]
        cmd_v[rows] = velocities(t, cmd, params.knot_spacing) if np.all(np.isfinite(cmd)) else np.nan
        w = w_all[rows]
        w_v[rows] = velocities(t, w[:, None], params.knot_spacing)[:, 0] if np.all(np.isfinite(w)) else 0.0
    msv_ee = np.sum(ee_v**2, axis=1)
    peaks_ee = [float(msv_ee[demo_ids == d].max()) for d in np.unique(demo_ids)]
    peaks_w = [float((w_v[demo_ids == d] ** 2).max()) for d in np.unique(demo_ids)]
    weight = tactile_weight(peaks_ee, peaks_w)
    for j, name in enumerate(joint_names):
        out[f"v.{name}"] = q_v[:, j]
    for j, a in enumerate("xyz"):
        out[f"v_ee_{a}"] = ee_v[:, j]
    for j, a in enumerate("xyz"):
        out[f"v_cmd_ee_{a}"] = cmd_v[:, j]
    out["tactile_rate"] = w_v
    out["msv_joint"] = np.sum(q_v**2, axis=1) if joint_names else np.full(n, np.nan)
    out["msv_ee"] = msv_ee
    out["msv_cmd_ee"] = np.sum(cmd_v**2, axis=1)
    out["msv_tactile_thesis"] = msv_ee + THESIS_TACTILE_FACTOR * w_v
    out["msv_tactile"] = msv_ee + weight * w_v**2
    schema = DERIVATIVES.arrow_schema(joint_names)
    table = pa.Table.from_arrays([arrow_of(out[f.name], f.type) for f in schema], schema=schema)
    return table, {"knot_spacing": params.knot_spacing, "tactile_weight": weight}

