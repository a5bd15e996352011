"""Objectivity (thesis 6.5.2): spreads in both frames and Upsilon, on analytic cases and the button press."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from pipelines.objectivity import UNDEFINED, objectivity, spreads
from pipelines.runner import run
from pipelines.stages import default_stages

from conftest import DATASETS


def _aligned(x: np.ndarray, O: np.ndarray) -> pa.Table:
    n, T, _ = x.shape
    cols = {"demo": np.repeat(np.arange(n), T).astype(np.int32), "tau": np.tile(np.arange(T) * 0.01, n)}
    for j, a in enumerate("xyz"):
        cols[f"ee_{a}"] = x[:, :, j].ravel()
        cols[f"rel_{a}"] = (x - O[:, None, :])[:, :, j].ravel()
    return pa.table(cols)


def test_absolute_then_object_oriented_motion_gives_upsilon_from_0_to_1():
    O = np.array([[0.0, 0.1, 0.0], [0.05, 0.1, 0.0], [0.0, 0.15, 0.02]])
    s = np.linspace(0, 1, 50)[None, :, None]
    rest = np.zeros((3, 1, 3))
    x = rest + s * (O[:, None, :] - rest)  # every demo leaves the same rest point and ends on its object
    df = objectivity(_aligned(x, O))[0].to_pandas()
    assert df.upsilon.iloc[0] == 0.0 and df.upsilon.iloc[-1] == 1.0
    assert np.all(np.diff(df.upsilon) >= -1e-12)
    assert np.all((df.upsilon >= 0) & (df.upsilon <= 1))
    mid = df.iloc[25]
    assert mid.upsilon_var == pytest.approx(mid.sigma_abs**2 / (mid.sigma_abs**2 + mid.sigma_obj**2))


def test_spreads_is_the_rms_distance_to_the_mean_and_0_over_0_is_defined():
    x = np.array([[[1.0, 0, 0]], [[-1.0, 0, 0]]])
    assert spreads(x)[0] == pytest.approx(1.0)
    same = np.zeros((2, 4, 3))
    df = objectivity(_aligned(same, np.zeros((2, 3))))[0].to_pandas()
    assert np.all(df.upsilon == UNDEFINED)


def test_on_the_button_press_upsilon_rises_from_rest_to_contact(tmp_path):
    run(default_stages(), DATASETS / "leonardo_button_press", tmp_path)
    import pyarrow.parquet as pq

    obj = pq.read_table(tmp_path / "objectivity.parquet").to_pandas()
    knots = pq.read_table(tmp_path / "alignment.parquet").to_pandas()
    tau_knots = knots[knots.demo == knots.demo.min()].tau.to_numpy()
    press_end = tau_knots[6]  # 0, b1 p1 e1, b2 p2 e2: the end of the press (peak knots on)
    assert obj.upsilon.iloc[0] < 0.2
    at_contact = obj.upsilon.iloc[int(np.argmin(np.abs(obj.tau - press_end)))]
    assert at_contact > 0.8
