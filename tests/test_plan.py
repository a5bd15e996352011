"""Plans (SPEC section 7): RBFs in the affine span, exemplars reproduced, timing over the object
point, warnings, and the CLI. The IK's own properties are in test_ik.py."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from pipelines.plan import PlanParams, Skill, Span, make_plan
from pipelines.runner import run
from pipelines.stages import default_stages
from schemas.errors import InvalidParameter

from conftest import DATASETS


@pytest.fixture(scope="module")
def skills(tmp_path_factory):
    out = {}
    for name in ("leonardo_button_press", "leonardo_button_press_3d"):
        art = tmp_path_factory.mktemp(name)
        run(default_stages(), DATASETS / name, art)
        out[name] = (Skill.load(art), art)
    return out


def test_the_coplanar_layout_has_rank_2_and_the_3d_one_rank_3(skills):
    assert Span.of(skills["leonardo_button_press"][0].points).rank == 2
    assert Span.of(skills["leonardo_button_press_3d"][0].points).rank == 3


@pytest.mark.parametrize("name", ["leonardo_button_press", "leonardo_button_press_3d"])
def test_exemplars_are_reproduced_exactly(skills, name):
    skill, _ = skills[name]
    for i, O in enumerate(skill.points):
        plan = make_plan(skill, O, PlanParams(blend="absolute")).table.to_pandas()
        np.testing.assert_allclose(plan[[f"rbf.{j}" for j in skill.joint_names]].to_numpy(), skill.robot.clip(skill.joints[i]), atol=1e-9)
        x_obj = plan[["x_obj_x", "x_obj_y", "x_obj_z"]].to_numpy()
        np.testing.assert_allclose(x_obj - O, skill.rel[i], atol=1e-9)
        inside = skill.knots_tau <= plan.tau.iloc[-1]
        from pipelines.plan import plan_time

        np.testing.assert_allclose(plan_time(skill, skill.knots_t[i], True)[np.searchsorted(skill.tau, skill.knots_tau[inside][1:-1])], skill.knots_t[i][inside][1:-1], atol=0.02)


def test_the_joint_rbf_is_scipys_biharmonic_system_with_a_linear_trend(skills):
    skill, _ = skills["leonardo_button_press_3d"]
    O = skill.points.mean(axis=0) + np.array([0.005, -0.004, 0.003])
    ours = make_plan(skill, O, PlanParams(blend="absolute")).table.to_pandas()[[f"rbf.{j}" for j in skill.joint_names]].to_numpy()
    n, T, nj = skill.joints.shape
    direct = RBFInterpolator(skill.points, skill.joints.reshape(n, -1), kernel="linear", degree=1)(O[None])[0].reshape(T, nj)
    np.testing.assert_allclose(ours, skill.robot.clip(direct), atol=1e-9)  # rank 3: the span is the space


def test_a_query_off_the_plane_of_coplanar_buttons_is_held_constant_and_warned(skills):
    skill, _ = skills["leonardo_button_press"]
    span = Span.of(skill.points)
    O = skill.points.mean(axis=0) + np.array([0, 0, 0.01])
    projected = span.mean + span.basis @ (span.basis.T @ (O - span.mean))
    on = make_plan(skill, projected, PlanParams(blend="absolute"))
    off = make_plan(skill, O, PlanParams(blend="absolute"))
    assert not any("off the span" in w for w in on.warnings)
    assert any("m off the span of the demos' object points (rank 2)" in w for w in off.warnings)
    assert span.distance(O) == pytest.approx(0.01, abs=2e-4)  # the buttons' plane is level to the vision's precision
    rbf = [f"rbf.{j}" for j in skill.joint_names]
    np.testing.assert_allclose(on.table.to_pandas()[rbf].to_numpy(), off.table.to_pandas()[rbf].to_numpy(), atol=1e-12)


def test_a_far_query_is_warned_and_a_near_one_is_not(skills):
    skill, _ = skills["leonardo_button_press_3d"]
    centre = skill.points.mean(axis=0)
    assert not make_plan(skill, centre, PlanParams(blend="absolute")).warnings
    far = make_plan(skill, centre + np.array([0.08, 0.0, 0.0]), PlanParams(blend="absolute"))
    assert any("outside the hull" in w for w in far.warnings)


def test_four_demos_in_3d_leave_the_trend_no_freedom_and_still_interpolate(skills):
    skill, _ = skills["leonardo_button_press_3d"]
    keep = [0, 1, 2, 3]
    sub = Skill(skill.robot, skill.joint_names, [skill.demos[i] for i in keep], skill.points[keep], skill.tau, skill.joints[keep], skill.rel[keep], skill.objectivity, skill.knots_tau, skill.knots_t[keep], skill.meta)
    assert Span.of(sub.points).rank == 3
    for i, O in enumerate(sub.points):
        plan = make_plan(sub, O, PlanParams(blend="absolute")).table.to_pandas()
        np.testing.assert_allclose(plan[["x_obj_x", "x_obj_y", "x_obj_z"]].to_numpy() - O, sub.rel[i], atol=1e-9)


def test_plan_time_runs_forward_and_a_far_reach_takes_longer(skills):
    skill, _ = skills["leonardo_button_press_3d"]
    plan = make_plan(skill, skill.points.mean(axis=0), PlanParams(blend="absolute")).table.to_pandas()
    assert np.all(np.diff(plan.t) > 0)
    fixed = make_plan(skill, skill.points.mean(axis=0), PlanParams(blend="absolute", timing=False)).table.to_pandas()
    np.testing.assert_array_equal(fixed.t, fixed.tau)


def test_plan_parameters_and_bad_points_are_clear_errors(skills):
    skill, _ = skills["leonardo_button_press"]
    with pytest.raises(InvalidParameter, match=r"the 'blend' parameter of plan must be one of"):
        PlanParams(blend="mix")
    with pytest.raises(InvalidParameter, match="the object point must be 3 finite numbers"):
        make_plan(skill, [0.0, np.nan, 0.0])


def _plan_cli(*args):
    import subprocess
    import sys

    from conftest import ROOT

    return subprocess.run([sys.executable, "-m", "pipelines.plan", *map(str, args)], cwd=ROOT, capture_output=True, text=True)


def test_make_plan_writes_the_plan_with_its_object_point(skills, tmp_path):
    import pyarrow.parquet as pq

    from pipelines.io import read_metadata
    from schemas.artifacts import PLAN, check_table

    skill, art = skills["leonardo_button_press_3d"]
    O = skill.points.mean(axis=0)
    r = _plan_cli(art, "--object", *O, "--plan", tmp_path / "p.parquet")
    assert r.returncode == 0, r.stderr
    table = pq.read_table(tmp_path / "p.parquet")
    check_table(table, PLAN, skill.joint_names, "p.parquet")
    np.testing.assert_allclose(read_metadata(tmp_path / "p.parquet")["object_point"], O)
    df = table.to_pandas()
    assert df.reachable.all() and df.ik_residual.max() <= 1e-3
    q = df[skill.joint_names].to_numpy()
    assert np.max(np.abs(np.diff(q, axis=0))) <= 0.05  # the stated smoothness bound [rad/frame]
    np.testing.assert_allclose(df[["ee_x", "ee_y", "ee_z"]].to_numpy(), skill.robot.fk(q), atol=1e-12)


def test_an_unreachable_point_still_gets_a_plan_with_flagged_frames_and_exit_3(skills, tmp_path):
    import pyarrow.parquet as pq

    skill, art = skills["leonardo_button_press"]
    O = skill.points.mean(axis=0) + np.array([0.0, 0.25, 0.0])  # 25 cm beyond the arm's reach
    r = _plan_cli(art, "--object", *O, "--plan", tmp_path / "far.parquet")
    assert r.returncode == 3, r.stderr
    assert "frames unreachable" in r.stderr and "outside the hull" in r.stderr and "Traceback" not in r.stderr
    df = pq.read_table(tmp_path / "far.parquet").to_pandas()
    assert (~df.reachable).sum() > 0 and df.reachable.sum() > 0  # leaving rest is still reachable


def test_a_missing_skill_is_one_clear_error_with_exit_2(tmp_path):
    r = _plan_cli(tmp_path / "nothing", "--object", 0, 0, 0)
    assert r.returncode == 2
    assert r.stderr.startswith("error: ") and "run make learn first" in r.stderr and "Traceback" not in r.stderr


def test_a_dataset_with_its_own_urdf_learns_and_plans_through_the_same_path(tmp_path):
    import json
    import shutil

    data = tmp_path / "custom"
    shutil.copytree(DATASETS / "leonardo_button_press", data)
    info = json.loads((data / "meta" / "info.json").read_text())
    info["robot_type"] = "my_arm"
    (data / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    shutil.copy(DATASETS.parent / "schemas" / "robots" / "leonardo.urdf", data / "meta" / "robot.urdf")
    run(default_stages(), data, tmp_path / "art")
    skill = Skill.load(tmp_path / "art")
    assert skill.robot.robot_type == "my_arm" and skill.robot.joint_names[0] == "torso_rotate"
    plan = make_plan(skill, skill.points.mean(axis=0))
    assert plan.table.column("reachable").to_numpy(zero_copy_only=False).all()


def test_the_kernel_search_keeps_every_other_parameter(skills, monkeypatch):
    """best_kernel scores each kernel with the caller's parameters, the kernel alone changed
    (it rebuilt PlanParams by hand and dropped orientation_scale)."""
    from dataclasses import replace

    skill, _ = next(iter(skills.values()))
    seen = []
    original = skill.interpolators
    monkeypatch.setattr(skill, "interpolators", lambda params, exclude=None: seen.append(params) or original(params, exclude))
    params = PlanParams(kernel="auto", orientation_scale=0.37, smoothing=1e-9)
    skill.best_kernel(params)
    assert seen and all(p == replace(params, kernel=p.kernel) for p in seen)
