"""The demonstration generator: ground truth, realism of the sensors, determinism of `make data`."""

from __future__ import annotations

import filecmp
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from demogen.generate import FPS, generate_demo, object_layout, teacher_motion
from demogen.sensors import POT_RESOLUTION
from demogen.tasks import SCENES, TASKS
from pipelines.kinematics import RobotModel
from schemas.dataset import GROUND_TRUTH

from conftest import DATASETS, ROOT


@pytest.fixture(scope="module")
def leonardo():
    return RobotModel.load("leonardo")


@pytest.fixture(scope="module")
def press_demo(leonardo):
    O = np.array([-0.05, 0.145, 0.0925])
    return generate_demo(TASKS["button_press"], SCENES["leonardo"], leonardo, O, np.random.default_rng(7))


def test_teacher_speed_is_zero_outside_segments_and_positive_inside(press_demo):
    d = press_demo
    moving = np.zeros(len(d.t), bool)
    for seg in d.segments:
        inside = (d.t > seg.begin + 1e-3) & (d.t < seg.end - 1e-3)
        assert np.all(d.teacher_speed[inside] > 0.0)
        moving |= (d.t >= seg.begin) & (d.t <= seg.end)
    assert np.all(d.teacher_speed[~moving] == 0.0)


def test_button_stops_the_hand_while_the_command_keeps_pushing(press_demo, leonardo):
    d = press_demo
    press = d.segments[1]
    k = int(np.searchsorted(d.t, press.end))
    hand = leonardo.fk(d.state[k])
    commanded = leonardo.fk(d.action[k])
    assert abs(hand[2] - d.object_point[2]) < 1e-3  # stopped at the button
    assert np.linalg.norm(hand - d.object_point) < 2e-3
    assert commanded[2] < d.object_point[2] - 0.01  # the suit pushes > 1 cm further


def test_joints_are_quantized_to_the_potentiometer_resolution(press_demo):
    for q in (press_demo.state, press_demo.action):
        steps = q / POT_RESOLUTION
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_measured_joints_lag_and_respect_the_velocity_limit(press_demo):
    speed = np.abs(np.diff(press_demo.state, axis=0)) * FPS
    assert speed.max() <= 3.0 + POT_RESOLUTION * FPS + 1e-9
    assert np.abs(press_demo.state - press_demo.action).max() > 0.01


def test_tactile_is_10_bit_at_about_60_hz_and_high_only_in_contact(press_demo):
    w = press_demo.tactile[:, 0]
    assert w.min() >= 0 and w.max() <= 1023
    np.testing.assert_array_equal(w, np.round(w))
    changes = np.count_nonzero(np.diff(w)) / press_demo.t[-1]
    assert 35.0 < changes <= 62.0
    press, release = press_demo.segments[1], press_demo.segments[2]
    before = press_demo.t < press.begin
    assert w[before].max() < 40 and w.max() > 400
    assert press_demo.t[np.argmax(w)] > press.begin and press_demo.t[np.argmax(w)] < release.end + 0.2


def test_vision_updates_at_about_10_hz_with_noise_up_to_half_an_inch(press_demo):
    env = press_demo.environment_state
    updates = np.count_nonzero(np.any(np.diff(env, axis=0) != 0, axis=1)) / press_demo.t[-1]
    assert 8.0 < updates < 11.0
    err = np.abs(env - press_demo.object_true)
    assert err.max() <= 0.0127 + 1e-12 and err.max() > 0.005


def test_timing_varies_between_demos_and_some_demos_hesitate():
    truth = pq.read_table(DATASETS / "leonardo_button_press_3d" / GROUND_TRUTH).to_pandas()
    durations = (truth.end_t - truth.begin_t).groupby(truth.segment_name).agg(["min", "max"])
    assert np.all(durations["max"] / durations["min"] > 1.15)
    assert truth.groupby("demo").hesitation.any().sum() >= 1
    assert truth.groupby("demo").wavering.any().sum() >= 1


def test_ground_truth_holds_markers_object_points_parameters_and_seed(shipped):
    for name in shipped:
        table = pq.read_table(DATASETS / name / GROUND_TRUTH)
        df = table.to_pandas()
        assert set(df.columns) >= {"demo", "segment", "begin_t", "end_t", "O_x", "O_y", "O_z", "seed"}
        assert np.all(df.begin_t < df.end_t)
        for _, g in df.groupby("demo"):
            assert np.all(np.diff(g.sort_values("segment").begin_t) > 0)
            assert np.all(g.end_t.values[:-1] < g.begin_t.values[1:])  # still between segments
        assert b"generator_parameters" in table.schema.metadata


def test_coplanar_layout_is_coplanar_and_3d_is_not():
    rng = np.random.default_rng(0)
    flat = object_layout(SCENES["leonardo"], 6, True, rng)
    solid = object_layout(SCENES["leonardo"], 8, False, rng)
    assert np.ptp(flat[:, 2]) == 0.0 and np.ptp(solid[:, 2]) > 0.01
    assert np.linalg.matrix_rank(flat - flat.mean(0), tol=1e-9) == 2
    assert np.linalg.matrix_rank(solid - solid.mean(0), tol=1e-9) == 3


@pytest.mark.parametrize("task", sorted(TASKS))
@pytest.mark.parametrize("robot_type", ["leonardo", "panda"])
def test_noiseless_teacher_reaches_its_targets_for_any_object_point(task, robot_type):
    scene = SCENES[robot_type]
    O = 0.5 * (np.asarray(scene.object_low) + np.asarray(scene.object_high))
    d = teacher_motion(task, robot_type, O)
    robot = RobotModel.load(robot_type)
    # the contact segment ends on its object-frame target (the button surface for a press)
    move_index = next(i for i, m in enumerate(TASKS[task].moves) if m.contact is not None)
    k = int(np.searchsorted(d.t, d.segments[move_index].end))
    target = O + scene.scale * np.asarray(TASKS[task].moves[move_index].offset)
    push = np.array([0.0, 0.0, np.mean(TASKS[task].push_depth) * scene.scale])
    assert np.linalg.norm(robot.fk(d.q_cmd[k]) - (target - push)) < 1e-4  # the teacher's IK is exact
    if task != "swat":  # a swat outruns the velocity limit: the robot lags behind it
        assert np.linalg.norm(robot.fk(d.state[k]) - target) < 3e-3 * scene.scale
    assert teacher_motion(task, robot_type, O).state.tobytes() == d.state.tobytes()


@pytest.mark.slow
def test_make_data_rebuilds_the_shipped_datasets_bit_for_bit(tmp_path, shipped):
    subprocess.run([sys.executable, "-m", "demogen.build", "--out", str(tmp_path)], check=True, cwd=ROOT, capture_output=True)
    for name in shipped:
        cmp = filecmp.dircmp(DATASETS / name, tmp_path / name)
        files = sorted(p.relative_to(DATASETS / name) for p in (DATASETS / name).rglob("*") if p.is_file())
        assert files == sorted(p.relative_to(tmp_path / name) for p in (tmp_path / name).rglob("*") if p.is_file())
        match, mismatch, errors = filecmp.cmpfiles(DATASETS / name, tmp_path / name, [str(f) for f in files], shallow=False)
        assert not mismatch and not errors, (name, mismatch, errors, cmp.diff_files)


def test_shipped_datasets_are_under_10_mb_together(shipped):
    total = sum(p.stat().st_size for name in shipped for p in (DATASETS / name).rglob("*") if p.is_file())
    assert total < 10 * 2**20


def test_teacher_leaves_rest_in_the_absolute_frame_and_contacts_in_the_object_frame(leonardo):
    """Across object points: paths agree in the base frame early in the reach, in the object frame at contact."""
    scene = SCENES["leonardo"]
    points = object_layout(scene, 6, False, np.random.default_rng(11))
    demos = [teacher_motion("button_press", "leonardo", O, leonardo) for O in points]

    def spreads(phase_of):
        xs = np.array([leonardo.fk(d.state[int(np.searchsorted(d.t, phase_of(d)))]) for d in demos])
        rel = xs - points
        sigma_abs = np.sqrt(np.mean(np.sum((xs - xs.mean(0)) ** 2, axis=1)))
        sigma_obj = np.sqrt(np.mean(np.sum((rel - rel.mean(0)) ** 2, axis=1)))
        return sigma_abs, sigma_obj

    early_abs, early_obj = spreads(lambda d: d.segments[0].begin + 0.25 * (d.segments[0].end - d.segments[0].begin))
    contact_abs, contact_obj = spreads(lambda d: d.segments[1].end)
    assert early_abs < 0.5 * early_obj  # leaving rest: the same way every time
    assert contact_obj < 0.05 * contact_abs  # at the button: the same place relative to it


def test_a_hesitation_dips_the_speed_inside_its_segment_without_stopping(leonardo):
    scene, task = SCENES["leonardo"], TASKS["button_press"]
    O = np.array([-0.05, 0.145, 0.0925])
    for seed in range(40):
        d = generate_demo(task, scene, leonardo, O, np.random.default_rng([99, seed]))
        if d.hesitation:
            break
    else:
        pytest.fail("no hesitation in 40 demos")
    seg = next(s for s in d.segments if s.name == d.hesitation)
    inside = (d.t > seg.begin + 0.15 * (seg.end - seg.begin)) & (d.t < seg.end - 0.15 * (seg.end - seg.begin))
    v = d.teacher_speed[inside]
    assert v.min() > 0.0  # still one true segment
    assert v.min() < 0.15 * v.max()  # but a dip deep enough to look like an end and a begin
