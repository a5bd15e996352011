"""Stage `objectivity`: how object-oriented the motion is at each canonical time (thesis 6.5.2).

sigma_abs(tau) = sqrt(mean_i |x_i(tau) - mean_j x_j(tau)|^2) over the aligned demos, in the robot
base frame; sigma_obj(tau) the same on x'_i = x_i - O_i (the object frame, translation only);
Upsilon = sigma_abs / (sigma_abs + sigma_obj) in [0, 1]: 0 where every demo is at the same
place in the base frame (leaving rest), 1 where every demo is at the same place relative to its
object (contact). 0/0 (all demos identical in both frames) is defined as 0.5: nothing tells the
frames apart. Beyond the thesis, `upsilon_var` uses variances (sigma^2), as the product of
Gaussians of TP-GMM does, so the object frame wins more decisively at contact; and
`upsilon_x`, `upsilon_y`, `upsilon_z` weigh each axis by its own spreads.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from pipelines.io import arrow_of
from schemas.artifacts import OBJECTIVITY
from schemas.dataset import numpy_of

UNDEFINED = 0.5  # Upsilon where sigma_abs = sigma_obj = 0


def spreads(x: np.ndarray) -> np.ndarray:
    """sqrt(mean_i |x_i - mean x|^2) per frame for x (n_demos, T, 3) [m] -> (T,)."""
    return np.sqrt(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=2), axis=0))


def ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    total = a + b
    return np.where(total > 0, a / np.where(total > 0, total, 1.0), UNDEFINED)


def objectivity(aligned: pa.Table) -> tuple[pa.Table, dict]:
    demo = numpy_of(aligned.column("demo"))
    tau_all = numpy_of(aligned.column("tau"))
    ids = np.unique(demo)
    first = demo == ids[0]
    tau = tau_all[first]
    x = np.stack([np.stack([numpy_of(aligned.column(f"ee_{a}"))[demo == d] for a in "xyz"], axis=1) for d in ids])
    rel = np.stack([np.stack([numpy_of(aligned.column(f"rel_{a}"))[demo == d] for a in "xyz"], axis=1) for d in ids])
    s_abs, s_obj = spreads(x), spreads(rel)
    columns = {
        "tau": tau,
        "sigma_abs": s_abs,
        "sigma_obj": s_obj,
        "upsilon": ratio(s_abs, s_obj),
        "upsilon_var": ratio(s_abs**2, s_obj**2),
    }
    for j, a in enumerate("xyz"):  # a weight per axis: each axis's own spreads
        columns[f"upsilon_{a}"] = ratio(spreads(x[:, :, j : j + 1]), spreads(rel[:, :, j : j + 1]))
    schema = OBJECTIVITY.arrow_schema([])
    table = pa.Table.from_arrays([arrow_of(columns[f.name], f.type) for f in schema], schema=schema)
    return table, {"n_demos": int(len(ids)), "undefined_value": UNDEFINED}
