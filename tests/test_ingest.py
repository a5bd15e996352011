"""Ingest: schema, forward kinematics, the robust object point, and a light import path."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.ingest import IngestParams, ingest
from pipelines.kinematics import RobotModel
from schemas.artifacts import DEMOS, check_table
from schemas.dataset import GROUND_TRUTH
from schemas.errors import InvalidParameter

from conftest import DATASETS, ROOT


@pytest.fixture(scope="module")
def press():
    return ingest(DATASETS / "leonardo_button_press")


def test_table_follows_the_demos_schema(press):
    check_table(press.table, DEMOS, press.joint_names, "demos.parquet")
    assert press.table.column_names[:2] == ["demo", "t"]
    assert press.table.column_names[2 : 2 + 9] == RobotModel.load("leonardo").joint_names


def test_end_effector_is_forward_kinematics_of_the_measured_joints(press):
    df = press.table.to_pandas()
    robot = RobotModel.load("leonardo")
    q = df[press.joint_names].to_numpy()
    np.testing.assert_allclose(df[["ee_x", "ee_y", "ee_z"]].to_numpy(), robot.fk(q), atol=1e-12)
    cmd = df[[f"action.{j}" for j in press.joint_names]].to_numpy()
    np.testing.assert_allclose(df[["cmd_ee_x", "cmd_ee_y", "cmd_ee_z"]].to_numpy(), robot.fk(cmd), atol=1e-12)


def test_time_starts_at_zero_and_runs_at_the_dataset_rate(press):
    df = press.table.to_pandas()
    for _, g in df.groupby("demo"):
        assert g.t.iloc[0] == 0.0
        np.testing.assert_allclose(np.diff(g.t), 1.0 / press.fps, atol=1e-5)


@pytest.mark.parametrize("name", ["leonardo_button_press", "leonardo_button_press_3d", "leonardo_slide", "leonardo_swat", "leonardo_ball_lift", "panda_button_press"])
def test_object_point_is_within_5_mm_of_the_truth_despite_vision_noise(name):
    result = ingest(DATASETS / name)
    df = result.table.to_pandas().groupby("demo")[["O_x", "O_y", "O_z"]].first()
    truth = pq.read_table(DATASETS / name / GROUND_TRUTH).to_pandas().groupby("demo")[["O_x", "O_y", "O_z"]].first()
    err = np.linalg.norm(df.to_numpy() - truth.to_numpy(), axis=1)
    assert err.max() < 0.005, err
    # a carried or knocked object moves; the raw per-frame median would be far off
    if name in ("leonardo_slide", "leonardo_swat", "leonardo_ball_lift"):
        raw = result.table.to_pandas().groupby("demo")[["obj_x", "obj_y", "obj_z"]].mean()
        assert np.linalg.norm(raw.to_numpy() - truth.to_numpy(), axis=1).max() > 0.005


def test_ingest_is_deterministic(press):
    import pandas as pd

    again = ingest(DATASETS / "leonardo_button_press")
    pd.testing.assert_frame_equal(again.table.to_pandas(), press.table.to_pandas(), check_exact=True)  # NaN == NaN here


def test_bad_parameter_names_the_parameter_and_the_interval():
    with pytest.raises(InvalidParameter, match=r"the 'approach_fraction' parameter of ingest must be a float in \(0, 1\]. Got 0 instead."):
        IngestParams(approach_fraction=0)


def test_ingest_imports_neither_lerobot_nor_torch_nor_pandas():
    code = (
        "import sys, json; from pipelines.ingest import ingest; ingest('datasets/leonardo_button_press');"
        "print(json.dumps([m for m in ('lerobot', 'torch', 'pandas', 'datasets') if m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


@pytest.mark.parametrize("name", ["leonardo_button_press", "leonardo_button_press_3d", "panda_button_press"])
def test_the_touch_point_locates_a_pressed_button_to_about_a_millimetre(name):
    result = ingest(DATASETS / name)
    assert set(result.object_sources.values()) == {"touch"}
    df = result.table.to_pandas().groupby("demo")[["O_x", "O_y", "O_z"]].first()
    truth = pq.read_table(DATASETS / name / GROUND_TRUTH).to_pandas().groupby("demo")[["O_x", "O_y", "O_z"]].first()
    err = np.linalg.norm(df.to_numpy() - truth.to_numpy(), axis=1)
    assert err.max() < 0.0015, err
    vision = ingest(DATASETS / name, IngestParams(touch=False)).table.to_pandas().groupby("demo")[["O_x", "O_y", "O_z"]].first()
    assert np.median(np.linalg.norm(vision.to_numpy() - truth.to_numpy(), axis=1)) > 2 * np.median(err)


def test_a_swat_has_no_still_touch_and_keeps_the_vision_estimate():
    result = ingest(DATASETS / "leonardo_swat")
    assert set(result.object_sources.values()) == {"vision"}
