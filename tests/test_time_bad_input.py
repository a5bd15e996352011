"""Bad input reaching the time analysis: a demo that never moves, a single demo, demos of
wildly different lengths, nothing that moves at all. A clear message, never a crash."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from demogen.generate import FPS, generate_demo, object_layout
from demogen.tasks import SCENES, TASKS
from pipelines.kinematics import RobotModel
from schemas.dataset import ACTION, ENVIRONMENT_STATE, STATE, TACTILE
from schemas.dataset_io import DemoArrays, write_dataset

from conftest import ROOT

pytestmark = pytest.mark.slow  # writes datasets through lerobot (its import costs seconds)


def _arrays(d) -> DemoArrays:
    return DemoArrays({STATE: d.state, ACTION: d.action, TACTILE: d.tactile, ENVIRONMENT_STATE: d.environment_state}, "press the button")


def _still(robot, seconds: float, O) -> DemoArrays:
    n = int(seconds * FPS)
    q = np.tile(np.asarray(SCENES["leonardo"].rest_q), (n, 1))
    return DemoArrays({STATE: q, ACTION: q, TACTILE: np.full((n, 1), 14.0), ENVIRONMENT_STATE: np.tile(O, (n, 1))}, "press the button")


@pytest.fixture(scope="module")
def parts():
    robot = RobotModel.load("leonardo")
    points = object_layout(SCENES["leonardo"], 4, True, np.random.default_rng(3))
    demos = [generate_demo(TASKS["button_press"], SCENES["leonardo"], robot, O, np.random.default_rng([5, i])) for i, O in enumerate(points)]
    return robot, points, demos


def _write(tmp_path, name, arrays, robot):
    names = {STATE: robot.joint_names, ACTION: robot.joint_names, TACTILE: ["fsr_0"], ENVIRONMENT_STATE: ["x", "y", "z"]}
    return write_dataset(tmp_path / name, f"local/{name}", FPS, "leonardo", names, arrays)


def _learn(root, out):
    return subprocess.run([sys.executable, "-m", "pipelines.learn", str(root), "--artifacts", str(out), "--reports", str(out.parent / "reports")], cwd=ROOT, capture_output=True, text=True)


def test_a_demo_that_never_moves_is_left_out_with_a_warning(tmp_path, parts):
    robot, points, demos = parts
    root = _write(tmp_path, "with_still", [_arrays(d) for d in demos[:3]] + [_still(robot, 4.0, points[3])], robot)
    r = _learn(root, tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "warning: demo 3 never moves" in r.stderr and "left out" in r.stderr
    markers = pq.read_table(tmp_path / "out" / "markers.parquet").to_pandas()
    assert sorted(markers.demo.unique()) == [0, 1, 2]
    assert "Traceback" not in r.stderr


def test_a_single_demo_learns_with_a_warning(tmp_path, parts):
    robot, _, demos = parts
    root = _write(tmp_path, "single", [_arrays(demos[0])], robot)
    r = _learn(root, tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "warning: only demo 0 has candidates" in r.stderr
    assert (tmp_path / "out" / "canonical.parquet").exists()


def test_demos_of_wildly_different_lengths_align(tmp_path, parts):
    robot, points, demos = parts
    long_demo = demos[1]
    pad = int(12.0 * FPS)  # 12 s of rest after the last segment
    padded = {k: np.concatenate([v, np.repeat(v[-1:], pad, axis=0)]) for k, v in _arrays(long_demo).features.items()}
    arrays = [_arrays(demos[0]), DemoArrays(padded, "press the button"), _arrays(demos[2])]
    root = _write(tmp_path, "lengths", arrays, robot)
    r = _learn(root, tmp_path / "out")
    assert r.returncode == 0, r.stderr
    markers = pq.read_table(tmp_path / "out" / "markers.parquet").to_pandas()
    assert markers.groupby("demo").segment.count().tolist() == [4, 4, 4]
    aligned = pq.read_table(tmp_path / "out" / "aligned.parquet").to_pandas()
    assert all(np.all(np.diff(g.t) >= 0) for _, g in aligned.groupby("demo"))


def test_nothing_that_moves_stops_with_exit_2_and_no_partial_artifact(tmp_path, parts):
    robot, points, _ = parts
    root = _write(tmp_path, "still", [_still(robot, 3.0, points[0]), _still(robot, 3.0, points[1])], robot)
    r = _learn(root, tmp_path / "out")
    assert r.returncode == 2
    assert "nothing to learn" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out" / "markers.parquet").exists()
    assert (tmp_path / "out" / "candidates.parquet").exists()  # completed artifacts stay
