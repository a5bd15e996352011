"""python -m bench.spatial: spatial generalization (issue 4) against the generator's ground truth.

For each button-press dataset: leave one demo out (plan for the held-out demo's true object
point from the other demos), and a grid of at least 100 new object points inside the demos'
hull plus points up to 20 % outside it. Methods, same data, same scoring: the joint RBF alone
(the thesis's first attempt), the blend with the thesis's skew IK, the blend with our
frame-by-frame IK, and a ProMP (movement_primitives) of the end-effector path conditioned on
the object point at the contact time, its joints by the same frame-by-frame IK.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.table import print_table
from pipelines.evaluate_plans import BLEND_VARIANTS, METHODS, contact_error, contact_knot, grid, plan_ee, teacher_on_canonical, trajectory_rms, truth_points
from pipelines.plan import PlanParams, Skill, make_plan
from pipelines.runner import run
from pipelines.stages import default_stages

ROOT = Path(__file__).resolve().parents[1]
DATASETS = ("leonardo_button_press", "leonardo_button_press_3d", "panda_button_press")
PROMP_WEIGHTS = 20  # basis functions per dimension


def promp_ee(skill: Skill, O: np.ndarray, exclude: int | None = None) -> np.ndarray:
    """ProMP of the demos' end-effector paths on canonical time, conditioned to pass through O
    at the contact time (a via-point with a 0.1 mm standard deviation), then frame-by-frame IK
    from the joint RBF's posture, so the joints are judged alike."""
    from movement_primitives.promp import ProMP

    from pipelines.ik import IKParams, solve_path

    keep = [i for i, d in enumerate(skill.demos) if d != exclude]
    x = skill.rel[keep] + skill.points[keep][:, None, :]
    s = skill.tau / skill.tau[-1]
    promp = ProMP(n_dims=3, n_weights_per_dim=PROMP_WEIGHTS)
    promp.imitate(np.tile(s, (len(keep), 1)), x)
    k = int(np.argmin(np.abs(skill.tau - contact_knot(skill))))
    conditioned = promp.condition_position(np.asarray(O, float), y_cov=np.eye(3) * 1e-8, t=s[k], t_max=1.0)
    path = conditioned.mean_trajectory(s)
    q_rbf = make_plan(skill, O, PlanParams(blend="absolute"), exclude=exclude).table.to_pandas()[[f"rbf.{j}" for j in skill.joint_names]].to_numpy()
    result = solve_path(skill.robot, path, q_rbf, IKParams())
    return skill.robot.fk(result.q)


def _stats(values) -> str:
    v = np.asarray(values) * 1000
    return f"median {np.median(v):.2f} mm, p95 {np.quantile(v, 0.95):.2f} mm, max {v.max():.2f} mm"


def rows() -> list[tuple[str, str, str]]:
    out = []
    methods = (*METHODS, *BLEND_VARIANTS, "promp")
    with tempfile.TemporaryDirectory() as tmp:
        for name in DATASETS:
            art = Path(tmp) / name
            run(default_stages(), ROOT / "datasets" / name, art)
            skill = Skill.load(art)
            truth = truth_points(ROOT / "datasets" / name)
            ee_of = lambda method, O, exclude=None: promp_ee(skill, O, exclude) if method == "promp" else plan_ee(skill, O, method, exclude)[0]  # noqa: E731
            # leave one out
            for method in methods:
                errs, traj = [], []
                for d in skill.demos:
                    ee = ee_of(method, truth[d], d)
                    errs.append(contact_error(skill, ee, truth[d]))
                    traj.append(trajectory_rms(skill, ee, teacher_on_canonical(skill, "button_press", truth[d])))
                out.append((f"{name} leave-one-out, {method}", f"contact {_stats(errs)}", f"trajectory RMS (Upsilon < 0.5) {np.mean(traj) * 1000:.2f} mm"))
            # grid
            g = grid(skill)
            for method in methods:
                t0 = time.perf_counter()
                errs = np.array([contact_error(skill, ee_of(method, O), O) for O in g.points])
                seconds = time.perf_counter() - t0
                goal = "goal: median <= 1 mm, p95 <= 3 mm inside; <= 5 mm outside" if method == "blend_ik" else "-"
                out.append((f"{name} grid inside hull ({int(g.inside.sum())} points), {method}", f"contact {_stats(errs[g.inside])}", goal))
                out.append((f"{name} grid outside, <= 20 % ({int((~g.inside).sum())} points), {method}", f"contact {_stats(errs[~g.inside])}", f"{seconds / len(g.points) * 1000:.0f} ms a plan"))
            # smoothness and speed of ours
            steps, residuals = [], []
            for O in g.points[g.inside][:20]:
                _, extra = plan_ee(skill, O, "blend_ik")
                steps.append(extra["max_step"])
                residuals.append(float(np.max(extra["residual"])))
            out.append((f"{name} frame-by-frame IK, 20 grid plans", f"max joint step {max(steps):.4f} rad/frame, max IK residual {max(residuals) * 1000:.3f} mm", "bound: 0.05 rad/frame"))
    return out


def plan_speed() -> list[tuple[str, str, str]]:
    """A plan for a 1000-frame skill, IK included, inside the process; and the whole command."""
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        art = Path(tmp) / "skill"
        run(default_stages(), ROOT / "datasets" / "leonardo_button_press", art)
        skill = Skill.load(art)
        # resample the skill to exactly 1000 canonical frames
        T = len(skill.tau)
        idx = np.linspace(0, T - 1, 1000)
        lo = np.floor(idx).astype(int)
        hi = np.minimum(lo + 1, T - 1)
        w = (idx - lo)[None, :, None]
        skill.joints = skill.joints[:, lo] * (1 - w) + skill.joints[:, hi] * w
        skill.rel = skill.rel[:, lo] * (1 - w) + skill.rel[:, hi] * w
        skill.objectivity = {k: np.interp(idx, np.arange(T), v) for k, v in skill.objectivity.items()}
        skill.tau = np.interp(idx, np.arange(T), skill.tau)
        O = skill.points.mean(axis=0)
        make_plan(skill, O)  # warm up (compiled kernels, imports)
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            make_plan(skill, O)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pipelines.plan", str(art), "--object", *map(str, O), "--plan", str(Path(tmp) / "p.parquet")], check=True, capture_output=True, cwd=ROOT)
        whole = time.perf_counter() - t0
    return [
        ("plan for a 1000-frame skill, IK included, in process", f"{min(times) * 1000:.1f} ms (best of 5)", "goal <= 100 ms"),
        ("make plan, whole command (python -m pipelines.plan)", f"{whole:.2f} s", "-"),
    ]


if __name__ == "__main__":  # python -m bench.spatial: this section alone (python -m bench runs them all)
    print_table(plan_speed() + rows())
