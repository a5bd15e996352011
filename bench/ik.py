"""python -m bench.ik: the frame-by-frame IK of a plan (pipelines/ik.py, SPEC section 7 step 6).

Leonardo (9 joints), the teacher's button press resampled to 1000 frames as the reference q_ref
(the joint RBF's role); targets FK(q_ref) shifted by a correction blended in with a smoothstep
(the blend x_final - x_abs) of 5 mm, 2 cm and 4 cm at the end. Both solvers, dls and pink, on
the same data: in-process time (best of 5, after a warm-up), residuals, the largest joint step
between frames beside the reference's own, and the thesis's skew baseline (one IK solve at the
last frame, every joint skewed by the same smoothstep as Upsilon).
"""

from __future__ import annotations

import time

import numpy as np

from demogen.generate import SCENES, teacher_motion
from pipelines.ik import IKParams, skew, solve_path
from pipelines.kinematics import RobotModel
from bench.table import print_table

T = 1000
SHIFTS = (0.005, 0.02, 0.04)  # m, the correction at the end of the path
DIRECTION = np.array([1.0, -0.6, 0.8]) / np.linalg.norm([1.0, -0.6, 0.8])
GOAL_S = 0.100  # a 1000-frame plan, IK included, in at most 100 ms


def case(robot: RobotModel, shift: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_ref (T, 9) [rad], targets (T, 3) [m] and the blend weight (T,) used as Upsilon."""
    scene = SCENES["leonardo"]
    demo = teacher_motion("button_press", "leonardo", (np.array(scene.object_low) + scene.object_high) / 2, robot)
    t = np.linspace(demo.t[0], demo.t[-1], T)
    q_ref = np.stack([np.interp(t, demo.t, demo.state[:, j]) for j in range(robot.n_joints)], axis=1)
    s = np.linspace(0.0, 1.0, T)
    w = s * s * (3 - 2 * s)
    return q_ref, robot.fk(q_ref) + w[:, None] * shift * DIRECTION, w


def _best(fn, repeats: int = 5):
    fn()  # warm-up: compiled kernel, imports
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _step(q: np.ndarray) -> float:
    return float(np.abs(np.diff(q, axis=0)).max())


def rows() -> list[tuple[str, str, str]]:
    robot = RobotModel.load("leonardo")
    out = []
    for shift in SHIFTS:
        q_ref, targets, w = case(robot, shift)
        ref_step = _step(q_ref)
        tag = f"{shift * 100:g} cm correction"
        times = {}
        for solver in ("dls", "pink"):
            seconds, res = _best(lambda: solve_path(robot, targets, q_ref, IKParams(solver=solver)))
            times[solver] = seconds
            if solver == "dls":
                dls_max = res.residual.max()
            default = " (default)" if solver == IKParams().solver else ""
            out.append((
                f"ik {solver}{default}, {tag}: time per 1000 frames",
                f"{seconds * 1e3:.1f} ms",
                f"goal <= {GOAL_S * 1e3:.0f} ms" if solver == "dls" else f"dls {times['dls'] * 1e3:.1f} ms",
            ))
            out.append((
                f"ik {solver}, {tag}: residual max / median; iterations mean / max",
                f"{res.residual.max() * 1e3:.3f} / {np.median(res.residual) * 1e3:.3f} mm; "
                f"{res.iterations.mean():.2f} / {res.iterations.max()}",
                f"tolerance {IKParams().tolerance * 1e3:g} mm; unreachable frames {int((~res.reachable).sum())}",
            ))
            out.append((
                f"ik {solver}, {tag}: max joint step; max |q - q_ref|",
                f"{_step(res.q) * 1e3:.2f} mrad; {np.abs(res.q - q_ref).max():.3f} rad",
                f"reference's own step {ref_step * 1e3:.2f} mrad",
            ))
        seconds, (q_skew, r_end) = _best(lambda: skew(robot, q_ref, w, targets[-1], T - 1))
        path_err = np.linalg.norm(robot.fk(q_skew) - targets, axis=1)
        out.append((
            f"thesis skew baseline, {tag}: time; residual at contact / max along path",
            f"{seconds * 1e3:.2f} ms; {r_end * 1e3:.3f} / {path_err.max() * 1e3:.2f} mm",
            f"frame-by-frame ik: max {dls_max * 1e3:.3f} mm along the path",
        ))
        out.append((f"thesis skew baseline, {tag}: max joint step", f"{_step(q_skew) * 1e3:.2f} mrad", f"reference's own step {ref_step * 1e3:.2f} mrad"))
    return out


if __name__ == "__main__":  # python -m bench.ik: this section alone (python -m bench runs them all)
    print_table(rows())
