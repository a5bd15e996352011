"""Stage `derivatives`: spline-smoothed velocities (thesis 3.3) and the MSV signals (SPEC 4)."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from demogen.sensors import quantize
from pipelines.derivatives import DerivativesParams, derivatives, finite_difference, velocities
from pipelines.ingest import ingest
from schemas.artifacts import DERIVATIVES, check_table
from schemas.dataset import GROUND_TRUTH
from schemas.errors import InvalidParameter

from conftest import DATASETS


def test_smoothed_velocity_of_a_quantized_sine_matches_the_analytic_derivative():
    t = np.arange(0, 4.0, 1 / 120)
    q = quantize(0.8 * np.sin(2 * np.pi * 0.5 * t))[:, None]  # 0.125 degree steps
    raw = finite_difference(t, q)[:, 0]
    smooth = velocities(t, q, 0.2)[:, 0]
    truth = 0.8 * np.pi * np.cos(np.pi * t)
    inner = (t > 0.3) & (t < 3.7)
    assert np.max(np.abs(smooth - truth)[inner]) < 0.02 * np.max(np.abs(truth))
    assert np.max(np.abs(raw - truth)[inner]) > 0.1  # the raw differences are useless (Fig 3-6)


def test_a_contact_edge_survives_the_0_2_s_spline():
    t = np.arange(0, 3.0, 1 / 120)
    w = np.where(t >= 1.5, 800.0, 14.0)[:, None]
    rate = velocities(t, w, 0.2)[:, 0]
    assert abs(t[np.argmax(rate)] - 1.5) < 0.1


def test_msv_signals_and_schema_on_the_button_press():
    result = ingest(DATASETS / "leonardo_button_press")
    table, meta = derivatives(result.table, result.joint_names)
    check_table(table, DERIVATIVES, result.joint_names, "derivatives.parquet")
    df = table.to_pandas()
    v = df[["v_ee_x", "v_ee_y", "v_ee_z"]].to_numpy()
    np.testing.assert_allclose(df.msv_ee, np.sum(v**2, axis=1))
    qv = df[[f"v.{j}" for j in result.joint_names]].to_numpy()
    np.testing.assert_allclose(df.msv_joint, np.sum(qv**2, axis=1))
    np.testing.assert_allclose(df.msv_tactile, df.msv_ee + meta["tactile_weight"] * df.tactile_rate**2)
    np.testing.assert_allclose(df.msv_tactile_thesis, df.msv_ee + df.tactile_rate / 10000)
    assert meta["tactile_weight"] > 0
    # the weighted contact term peaks as high as a typical motion peak (within a factor of 3)
    term = meta["tactile_weight"] * df.tactile_rate**2
    ratio = term.groupby(df.demo).max().median() / df.msv_ee.groupby(df.demo).max().median()
    assert 1 / 3 < ratio < 3
    # the MSV is low while the teacher is still and high while moving (ground truth)
    truth = pq.read_table(DATASETS / "leonardo_button_press" / GROUND_TRUTH).to_pandas()
    d0 = df[df.demo == 0]
    first = truth[(truth.demo == 0) & (truth.segment == 0)].iloc[0]
    still = d0.t < first.begin_t - 0.25
    moving = (d0.t > first.begin_t + 0.3) & (d0.t < first.end_t - 0.3)
    assert d0.msv_ee[still].max() < 0.05 * d0.msv_ee[moving].max()


def test_bad_knot_spacing_is_a_clear_error():
    with pytest.raises(InvalidParameter, match=r"the 'knot_spacing' parameter of derivatives must be a float in \(0, 2\] s. Got -1 instead."):
        DerivativesParams(knot_spacing=-1)
