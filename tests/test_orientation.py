"""Object orientation (beyond the thesis): a quaternion in observation.environment_state turns
the object frame, and the skill follows an object that is turned."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from demogen.generate import DatasetRecipe, generate_dataset, yaw_matrix, yaw_quaternion
from demogen.tasks import SCENES, TASKS
from pipelines.ingest import ingest
from pipelines.plan import PlanParams, Skill, make_plan
from pipelines.runner import run
from pipelines.stages import default_stages
from schemas.dataset import GROUND_TRUTH

pytestmark = pytest.mark.slow  # writes two datasets through lerobot


@pytest.fixture(scope="module")
def slides(tmp_path_factory):
    root = tmp_path_factory.mktemp("oriented")
    out = {}
    for tracked in (True, False):
        recipe = DatasetRecipe(f"slide_{tracked}", "slide", "leonardo", 6, coplanar=True, seed=7, yaw_range=0.5, track_orientation=tracked)
        data = generate_dataset(recipe, root)
        art = root / f"art_{tracked}"
        run(default_stages(), data, art)
        out[tracked] = (data, art)
    return out


def test_ingest_reads_the_orientation_to_a_degree(slides):
    data, _ = slides[True]
    df = ingest(data).table.to_pandas().groupby("demo")[["O_qx", "O_qy", "O_qz", "O_qw"]].first()
    yaw = pq.read_table(data / GROUND_TRUTH).to_pandas().groupby("demo").yaw.first()
    est = 2 * np.arctan2(df.O_qz, df.O_qw)
    assert np.max(np.abs(est - yaw)) < np.deg2rad(1.0)
    untracked, _ = slides[False]
    assert ingest(untracked).table.to_pandas().O_qw.isna().all()


def _slide_end_error(skill: Skill, data, with_orientation: bool) -> list[float]:
    gt = pq.read_table(data / GROUND_TRUTH).to_pandas()
    scale = SCENES["leonardo"].scale
    slide = next(m for m in TASKS["slide"].moves if m.name == "slide")
    errs = []
    for d in skill.demos:
        g = gt[gt.demo == d]
        O, yaw = g[["O_x", "O_y", "O_z"]].to_numpy()[0], float(g.yaw.iloc[0])
        target = O + scale * (yaw_matrix(yaw) @ np.asarray(slide.offset))
        plan = make_plan(skill, O, PlanParams(), exclude=d, orientation=yaw_quaternion(yaw) if with_orientation else None).table.to_pandas()
        end_knot = skill.knots_tau[3 * 3]  # 0, then (b, peak, e) per segment: the slide is segment 3
        k = int(np.argmin(np.abs(plan.tau - end_knot)))
        errs.append(float(np.linalg.norm(plan[["ee_x", "ee_y", "ee_z"]].to_numpy()[k] - target)))
    return errs


def test_the_object_frame_turns_with_the_object_and_plans_follow_it(slides):
    skill_o = Skill.load(slides[True][1])
    skill_t = Skill.load(slides[False][1])
    assert skill_o.orientations is not None and skill_t.orientations is None
    turned = _slide_end_error(skill_o, slides[True][0], True)
    translated = _slide_end_error(skill_t, slides[False][0], False)
    assert np.median(turned) < 0.004
    assert np.median(turned) < 0.5 * np.median(translated)
    obj_o = pq.read_table(slides[True][1] / "objectivity.parquet").to_pandas()
    obj_t = pq.read_table(slides[False][1] / "objectivity.parquet").to_pandas()
    assert obj_o.sigma_obj.median() < obj_t.sigma_obj.median()  # the demos agree better in the turned frame
