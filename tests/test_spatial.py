"""The figures of spatial generalization (issue 4) against the generator's ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.evaluate_plans import contact_error, grid, plan_ee, teacher_on_canonical, trajectory_rms, truth_points
from pipelines.plan import Skill
from pipelines.runner import run
from pipelines.stages import default_stages

from conftest import DATASETS


@pytest.fixture(scope="module", params=["leonardo_button_press", "leonardo_button_press_3d", "panda_button_press"])
def case(request, tmp_path_factory):
    art = tmp_path_factory.mktemp(request.param)
    run(default_stages(), DATASETS / request.param, art)
    return request.param, Skill.load(art), truth_points(DATASETS / request.param)


def test_leave_one_out_contact_error_and_trajectory_error(case):
    name, skill, truth = case
    errs = {m: [] for m in ("joint_rbf", "blend_ik")}
    traj = {m: [] for m in errs}
    for d in skill.demos:
        teacher = teacher_on_canonical(skill, "button_press", truth[d])
        for m in errs:
            ee, _ = plan_ee(skill, truth[d], m, exclude=d)
            errs[m].append(contact_error(skill, ee, truth[d]))
            traj[m].append(trajectory_rms(skill, ee, teacher))
    # held-out points lie on or beyond the hull of the others: the outside bound applies
    assert max(errs["blend_ik"]) <= 0.005
    assert np.median(errs["blend_ik"]) < np.median(errs["joint_rbf"]) / 2
    assert np.mean(traj["blend_ik"]) <= 1.10 * np.mean(traj["joint_rbf"])


@pytest.mark.slow
def test_grid_contact_error_inside_and_outside_the_hull(case):
    name, skill, _ = case
    g = grid(skill, n_inside=100)
    assert g.inside.sum() >= 100 and (~g.inside).sum() >= 20
    errs = np.array([contact_error(skill, plan_ee(skill, O, "blend_ik")[0], O) for O in g.points])
    assert np.median(errs[g.inside]) <= 0.001
    assert np.quantile(errs[g.inside], 0.95) <= 0.003
    assert np.quantile(errs[~g.inside], 0.95) <= 0.005
