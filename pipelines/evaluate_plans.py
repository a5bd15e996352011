"""Evaluation of plans (SPEC section 8, issue 4): contact error and trajectory error against the
generator's ground truth, leave-one-out and on a grid of new object points.

The contact marker of a skill is the segment end where Upsilon is highest (for a button press,
the end of the press: the hand on the button); its canonical time is a knot of the skill's
timing. The contact error of a plan is the distance from its end effector at that time to the
true object point. The trajectory error compares the plan's end effector with the generator's
noiseless teacher for the same object point, both put on canonical time by their markers,
over the frames where Upsilon < 0.5 (the absolute-frame part of the motion).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from scipy.interpolate import PchipInterpolator

from pipelines.plan import PlanParams, Skill, Span, make_plan
from schemas.dataset import GROUND_TRUTH

METHODS = ("joint_rbf", "blend_skew", "blend_ik")
BLEND_VARIANTS = ("variance", "per_axis", "objective")  # beyond the thesis, each with the frame-by-frame IK


def contact_knot(skill: Skill) -> float:
    """Canonical time [s] of the contact marker: the segment end with the highest Upsilon."""
    per_segment = 3 if skill.meta.get("alignment", {}).get("peak_knots", True) and (len(skill.knots_tau) - 2) % 3 == 0 else 2
    ends = skill.knots_tau[per_segment : -1 : per_segment]
    ups = np.interp(ends, skill.tau, skill.objectivity["upsilon"])
    return float(ends[int(np.argmax(ups))])


BLEND_OF = {"joint_rbf": "absolute", "blend_skew": "sigma", "blend_ik": "sigma", **{v: v for v in BLEND_VARIANTS}}  # method -> PlanParams.blend


def plan_ee(skill: Skill, O: np.ndarray, method: str, exclude: int | None = None, plan=None) -> tuple[np.ndarray, dict]:
    """End-effector path (T, 3) [m] of a method's plan for O, and extra figures. `plan`: the
    plan of the method's blend (BLEND_OF) when the caller already made it (the skew baseline
    and our IK share one)."""
    from pipelines.ik import IKParams, skew

    plan = plan or make_plan(skill, O, PlanParams(blend=BLEND_OF[method]), exclude=exclude)
    df = plan.table.to_pandas()
    ee = df[["ee_x", "ee_y", "ee_z"]].to_numpy()
    if method == "blend_ik":
        q = df[skill.joint_names].to_numpy()
        return ee, {"max_step": float(np.max(np.abs(np.diff(q, axis=0)))), "residual": df.ik_residual.to_numpy()}
    if method != "blend_skew":
        return ee, {}
    k = int(np.argmin(np.abs(skill.tau - contact_knot(skill))))
    q_rbf = df[[f"rbf.{j}" for j in skill.joint_names]].to_numpy()
    x_final = df[["x_final_x", "x_final_y", "x_final_z"]].to_numpy()
    q, _ = skew(skill.robot, q_rbf, df.upsilon.to_numpy(), x_final[k], k, IKParams())
    return skill.robot.fk(q), {}


def contact_error(skill: Skill, ee: np.ndarray, O_true: np.ndarray) -> float:
    k = int(np.argmin(np.abs(skill.tau - contact_knot(skill))))
    return float(np.linalg.norm(ee[k] - O_true))


@dataclass
class Grid:
    points: np.ndarray  # (m, 3) m
    inside: np.ndarray  # (m,) bool: inside the convex hull of the demos' points (in their span)


def grid(skill: Skill, n_inside: int = 100, outside: float = 0.2, seed: int = 0) -> Grid:
    """Object points in the demos' span: at least n_inside inside their hull, and points up to
    `outside` (fraction) beyond it: the hull scaled by 1 + outside about its centroid."""
    from scipy.spatial import Delaunay

    span = Span.of(skill.points)
    z = span.coordinates(skill.points)
    centre = z.mean(axis=0)
    rng = np.random.default_rng(seed)
    hull = Delaunay(z) if span.rank >= 2 else None
    big = Delaunay(centre + (1 + outside) * (z - centre)) if span.rank >= 2 else None
    lo, hi = z.min(axis=0), z.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * (1 + outside)
    keep, flags = [], []
    while sum(flags) < n_inside:
        cand = mid + rng.uniform(-1, 1, (512, span.rank)) * half
        if hull is not None:
            in_big = big.find_simplex(cand) >= 0
            cand = cand[in_big]
            inside = hull.find_simplex(cand) >= 0
        else:
            inside = (cand >= lo).all(axis=1) & (cand <= hi).all(axis=1)
        keep.append(cand)
        flags += list(inside)
    zz = np.concatenate(keep)
    flags = np.asarray(flags)
    # at least n_inside inside, and as many outside as the sampling gave in that region (capped)
    idx_in = np.nonzero(flags)[0][:n_inside]
    idx_out = np.nonzero(~flags)[0][: max(20, n_inside // 2)]
    idx = np.concatenate([idx_in, idx_out])
    return Grid(span.mean + zz[idx] @ span.basis.T, flags[idx])


def teacher_on_canonical(skill: Skill, task: str, O: np.ndarray) -> np.ndarray:
    """The generator's noiseless teacher for O, its end effector on the skill's canonical time."""
    from demogen.generate import teacher_motion

    demo = teacher_motion(task, skill.robot.robot_type, O, skill.robot)
    t = demo.t
    x = skill.robot.fk(demo.state)
    from pipelines.derivatives import velocities

    speed = np.linalg.norm(velocities(t, x, 0.2), axis=1)
    knots = [0.0]
    with_peaks = (len(skill.knots_tau) - 2) == 3 * len(demo.segments)
    for seg in demo.segments:
        knots.append(seg.begin)
        if with_peaks:
            inside = (t > seg.begin) & (t < seg.end)
            knots.append(float(t[inside][np.argmax(speed[inside])]))
        knots.append(seg.end)
    knots.append(float(t[-1]))
    knots = np.asarray(knots)
    if len(knots) != len(skill.knots_tau):
        raise ValueError(f"the teacher has {len(knots)} knots and the skill {len(skill.knots_tau)}")
    t_of_tau = np.clip(PchipInterpolator(skill.knots_tau, knots)(skill.tau), t[0], t[-1])
    return PchipInterpolator(t, x, axis=0)(t_of_tau)


def trajectory_rms(skill: Skill, ee: np.ndarray, teacher: np.ndarray) -> float:
    """RMS distance [m] over the frames where Upsilon < 0.5."""
    mask = skill.objectivity["upsilon"] < 0.5
    return float(np.sqrt(np.mean(np.sum((ee[mask] - teacher[mask]) ** 2, axis=1))))


def truth_points(dataset) -> dict[int, np.ndarray]:
    gt = pq.read_table(Path(dataset) / GROUND_TRUTH).to_pandas()
    return {int(d): g[["O_x", "O_y", "O_z"]].to_numpy()[0] for d, g in gt.groupby("demo")}
