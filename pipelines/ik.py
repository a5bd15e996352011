"""Inverse kinematics along a path (SPEC.md section 7 step 6; thesis 6.5.5).

`solve_path` solves, frame by frame, for the joint vector nearest to the joint-RBF posture
q_ref[k] whose end effector (position only, 3-D) is at targets[k], within joint limits. Each
frame is warm-started from the previous frame's solution, carried along the reference: the
start of frame k is q[k-1] + (q_ref[k] - q_ref[k-1]), so a correction that varies smoothly
needs one or two iterations a frame and the motion stays smooth.

Two solvers, same problem, same stopping rule:

- "dls" (default): our own damped least squares with the posture pulled toward q_ref in the
  null space of the task,
      dq = J+ e + (I - J+ J) g (q_ref - q),   J+ = J^T (J J^T + lambda^2 I)^-1,
  joints that would leave their limits are clamped at the limit and taken out of J, and the
  step is solved again for the other joints (an active set, at most n passes); a step that
  would raise the residual is halved (so the residual never grows over the iterations), and
  no joint moves more than MAX_STEP in one iteration. At a solution e = 0 exactly (the damping
  slows the steps near singularities but leaves no bias) and q is the nearest point to q_ref
  on the constraint, to first order. The small linear algebra runs in one compiled kernel
  (numba, a dependency of tslearn) when available; without it the same code runs as Python.
- "pink": pin-pink's QP (FrameTask, position only; PostureTask; configuration limits; daqp).
  Soft priorities: the posture cost leaves a small bias in the residual, kept far below
  `tolerance` by the default weights.

The default was chosen by measurement (bench/ik.py, 1000-frame Leonardo button press with a
0.5-4 cm blended correction): both reach the tolerance on every frame, with the same joint
paths (within 1.4e-3 rad) and the same largest joint step, and "dls" is about 8 times faster
(17-26 ms against 150-210 ms per 1000 frames, in process); pink's soft posture also leaves a
bias of a few um in the residual, dls none.

`skew` is the thesis's own proof of concept, the baseline to beat: one IK solve at the
contact frame, every joint skewed toward it by Upsilon.

This module does not know which robot it runs on: everything comes from the `RobotModel`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from schemas.errors import InvalidParameter, bad_parameter

SOLVERS = ("dls", "pink")
MAX_STEP = 0.5  # rad, the largest move of any joint in one iteration (a trust region)
_MAX_HALVINGS = 8  # halvings of a step that raised the residual, before it is taken anyway
_PINK_POSTURE_COST = 1e-3  # 1/rad, PostureTask cost at posture_weight = 1 (frame task: 1 /m)


@dataclass(frozen=True)
class IKParams:
    """Parameters of the frame-by-frame inverse kinematics.

    tolerance: m, a frame is solved when |x(q) - target| <= tolerance.
    max_iterations: iterations (Jacobian evaluations that move q) per frame, at most.
    damping: m/rad, lambda of the damped least squares: J+ = J^T (J J^T + lambda^2 I)^-1;
        directions whose singular value (m/rad) is well below lambda are hardly pushed, which
        keeps steps bounded near singularities. For "pink", lambda^2 is solve_ik's damping.
    posture_weight: unitless, in (0, 1]: fraction of the null-space distance to q_ref removed
        per iteration ("dls"; 1: each iteration jumps to the joint vector nearest q_ref on the
        linearised constraint). For "pink", the PostureTask cost is posture_weight * 1e-3 /rad
        against the frame task's position cost 1 /m.
    posture_tolerance: rad, a solved frame still iterates while the pull toward q_ref would
        move some joint by more than this.
    unreachable: m, a frame whose residual exceeds this is flagged unreachable.
    solver: "dls" (our damped least squares) or "pink" (pin-pink QP with daqp).
    """

    tolerance: float = 1e-4
    max_iterations: int = 50
    damping: float = 1e-3
    posture_weight: float = 1.0
    posture_tolerance: float = 1e-3
    unreachable: float = 1e-3
    solver: str = "dls"

    def __post_init__(self) -> None:
        def positive(name: str, unit: str = "") -> None:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
                raise bad_parameter("ik", name, value, f"a float in (0, inf){unit}")

        positive("tolerance", " m")
        positive("damping", " m/rad")
        positive("posture_tolerance", " rad")
        positive("unreachable", " m")
        mi = self.max_iterations
        if isinstance(mi, bool) or not isinstance(mi, (int, np.integer)) or mi < 1:
            raise bad_parameter("ik", "max_iterations", mi, "an int >= 1")
        pw = self.posture_weight
        if isinstance(pw, bool) or not isinstance(pw, (int, float)) or not (0 < pw <= 1):
            raise bad_parameter("ik", "posture_weight", pw, "a float in (0, 1]")
        if self.unreachable < self.tolerance:
            raise bad_parameter("ik", "unreachable", self.unreachable, f">= tolerance ({self.tolerance!r} m)")
        if self.solver not in SOLVERS:
            raise bad_parameter("ik", "solver", self.solver, f"one of {list(SOLVERS)}")


@dataclass
class IKResult:
    """The joint path found and how well it hits the targets.

    q: (T, n) rad, within the joint limits; residual: (T,) m, |FK(q) - target| per frame;
    reachable: (T,) bool, residual <= params.unreachable; iterations: (T,) int, iterations
    taken per frame; seconds: wall time of the solve [s].
    """

    q: np.ndarray
    residual: np.ndarray
    reachable: np.ndarray
    iterations: np.ndarray
    seconds: float

    @property
    def all_reachable(self) -> bool:
        return bool(self.reachable.all())


# --------------------------------------------------------------------------------------------
# the step of the damped least squares, one compiled kernel


def _step_kernel(J, e, d, q, lo, hi, lam2, eps, gain, max_step):  # pragma: no cover - compiled
    """dq = J+ e + (I - J+ J) gain d for the joints left free, clamping at the limits.

    J (m, n) m/rad, e (m,) m, d = q_ref - q (n,) rad, q/lo/hi (n,) rad; lam2: lambda^2 of the
    task pseudo-inverse; eps: the (tiny) regularisation of the null-space projector.
    """
    m, n = J.shape
    free = np.ones(n, dtype=np.bool_)
    dq = np.zeros(n)
    M = np.empty((m, m))
    r = np.empty(m)
    Jv = np.empty(m)
    for _ in range(n + 1):
        for i in range(m):
            s = e[i]
            t = 0.0
            for j in range(n):
                if free[j]:
                    t += J[i, j] * d[j]
                else:
                    s -= J[i, j] * dq[j]
            r[i] = s
            Jv[i] = gain * t
            for k in range(i, m):
                s = 0.0
                for j in range(n):
                    if free[j]:
                        s += J[i, j] * J[k, j]
                M[i, k] = s
                M[k, i] = s
        A = M.copy()
        B = M.copy()
        for i in range(m):
            A[i, i] += lam2
            B[i, i] += eps
        y1 = np.linalg.solve(A, r)
        y2 = np.linalg.solve(B, Jv)
        clamped = False
        for j in range(n):
            if free[j]:
                s = gain * d[j]
                for i in range(m):
                    s += J[i, j] * (y1[i] - y2[i])
                dq[j] = s
        for j in range(n):
            if free[j]:
                qn = q[j] + dq[j]
                if qn > hi[j]:
                    dq[j] = hi[j] - q[j]
                    free[j] = False
                    clamped = True
                elif qn < lo[j]:
                    dq[j] = lo[j] - q[j]
                    free[j] = False
                    clamped = True
        if not clamped:
            break
    big = 0.0
    for j in range(n):
        big = max(big, abs(dq[j]))
    if big > max_step:
        dq *= max_step / big
    return dq


try:  # numba comes with tslearn; the same code runs as Python without it (slower)
    import numba

    _step = numba.njit(cache=True, nogil=True)(_step_kernel)
except ImportError:  # pragma: no cover
    _step = _step_kernel


def _dls_frame(robot, target, q_ref, q, p: IKParams, trace: list | None = None) -> tuple[np.ndarray, float, int]:
    """One frame by damped least squares from q. Returns q, its residual [m], iterations."""
    lo, hi = robot.lower, robot.upper
    lam2 = p.damping * p.damping
    eps = 1e-6 * lam2
    it = 0
    halvings = 0
    r_prev = math.inf
    q_prev = dq_prev = None
    while True:
        x, J = robot.fk_and_jacobian(q)
        e = target - x
        r = math.sqrt(e @ e)
        if r > r_prev and r_prev > p.tolerance and halvings < _MAX_HALVINGS and it < p.max_iterations:
            halvings += 1  # the step raised the residual: try half of it
            dq_prev = 0.5 * dq_prev
            q = q_prev + dq_prev
            it += 1
            continue
        halvings = 0
        if trace is not None:
            trace.append(r)
        if it >= p.max_iterations:
            return q, r, it
        dq = _step(J, e, q_ref - q, q, lo, hi, lam2, eps, p.posture_weight, MAX_STEP)
        if r <= p.tolerance and np.max(np.abs(dq)) <= p.posture_tolerance:
            return q, r, it
        q_prev, r_prev, dq_prev = q, r, dq
        q = np.minimum(np.maximum(q + dq, lo), hi)
        it += 1


class _PinkFrame:
    """pin-pink's QP IK for one robot, reused over the frames of a path."""

    def __init__(self, robot, p: IKParams):
        import pink
        from pink.limits import ConfigurationLimit
        from pink.tasks import FrameTask, PostureTask

        self.pink, self.pin = pink, __import__("pinocchio")
        self.robot, self.p = robot, p
        self.frame = robot.model.frames[robot.ee_frame_id].name
        self.frame_task = FrameTask(self.frame, position_cost=1.0, orientation_cost=0.0)
        self.posture_task = PostureTask(cost=_PINK_POSTURE_COST * p.posture_weight)
        self.limits = [ConfigurationLimit(robot.model, config_limit_gain=1.0)]
        self.config = pink.Configuration(robot.model, robot.model.createData(), (robot.lower + robot.upper) / 2)

    def __call__(self, target, q_ref, q, trace: list | None = None) -> tuple[np.ndarray, float, int]:
        p, robot, config, pin = self.p, self.robot, self.config, self.pin
        self.posture_task.set_target(q_ref)
        config.update(q)
        it = 0
        while True:
            pose = config.get_transform_frame_to_world(self.frame)
            r = float(np.linalg.norm(target - pose.translation))
            if trace is not None:
                trace.append(r)
            if it >= p.max_iterations:
                break
            # target rotation = current one: the orientation cost is 0 and the error stays pure translation
            self.frame_task.set_target(pin.SE3(pose.rotation, np.asarray(target, float)))
            v = self.pink.solve_ik(
                config, [self.frame_task, self.posture_task], 1.0, solver="daqp",
                damping=p.damping * p.damping, limits=self.limits, safety_break=False,
            )
            if r <= p.tolerance and np.max(np.abs(v)) <= p.posture_tolerance:
                break
            big = np.max(np.abs(v))
            if big > MAX_STEP:
                v = v * (MAX_STEP / big)
            config.update(robot.clip(config.q + v))
            it += 1
        return config.q.copy(), r, it


# --------------------------------------------------------------------------------------------
# public API


def _check_path(robot, targets, q_ref, q_start) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    n = robot.n_joints
    targets = np.asarray(targets, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) == 0:
        raise InvalidParameter(f"the 'targets' argument of ik must be a (T, 3) array [m]. Got shape {targets.shape} instead.")
    if q_ref.shape != (len(targets), n):
        raise InvalidParameter(
            f"the 'q_ref' argument of ik must be a ({len(targets)}, {n}) array [rad], one row per target. "
            f"Got shape {q_ref.shape} instead."
        )
    if not (np.isfinite(targets).all() and np.isfinite(q_ref).all()):
        raise InvalidParameter("the 'targets' and 'q_ref' arguments of ik must be finite. Got NaN or inf instead.")
    if q_start is not None:
        q_start = np.asarray(q_start, dtype=float)
        if q_start.shape != (n,) or not np.isfinite(q_start).all():
            raise InvalidParameter(f"the 'q_start' argument of ik must be a finite ({n},) array [rad]. Got {q_start!r} instead.")
    return targets, q_ref, q_start


def solve_frame(robot, target, q_ref, q0=None, params: IKParams = IKParams(), trace: list | None = None):
    """One frame: the joint vector nearest q_ref (n,) [rad] with the end effector at target (3,) [m].

    Starts from q0 (default q_ref). Returns (q, residual [m], iterations); `trace`, when given
    a list, receives the residual of every accepted iterate (the first one is q0's).
    """
    target = np.asarray(target, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    q0 = robot.clip(q_ref if q0 is None else np.asarray(q0, dtype=float))
    if params.solver == "pink":
        return _PinkFrame(robot, params)(target, q_ref, q0, trace)
    return _dls_frame(robot, target, q_ref, q0, params, trace)


def solve_path(robot, targets: np.ndarray, q_ref: np.ndarray, params: IKParams = IKParams(), q_start: np.ndarray | None = None) -> IKResult:
    """Frame by frame: the joint vector nearest to q_ref[k] (in joint space) whose end effector
    is at targets[k] (T,3) [m], within joint limits, warm-started from the previous frame's
    solution (frame 0 from q_start or q_ref[0]) so the motion stays smooth.

    The start of frame k is q[k-1] + (q_ref[k] - q_ref[k-1]): the previous solution moved along
    with the reference, so that a target path equal to FK(q_ref) gives back q_ref exactly.
    """
    targets, q_ref, q_start = _check_path(robot, targets, q_ref, q_start)
    t0 = time.perf_counter()
    T, n = q_ref.shape
    q_out = np.empty((T, n))
    residual = np.empty(T)
    iterations = np.empty(T, dtype=int)
    solve = _PinkFrame(robot, params) if params.solver == "pink" else None
    lo, hi = robot.lower, robot.upper
    q = np.minimum(np.maximum(q_ref[0] if q_start is None else q_start, lo), hi)
    for k in range(T):
        if k:
            q = np.minimum(np.maximum(q_out[k - 1] + (q_ref[k] - q_ref[k - 1]), lo), hi)
        if solve is None:
            qk, r, it = _dls_frame(robot, targets[k], q_ref[k], q, params)
        else:
            qk, r, it = solve(targets[k], q_ref[k], q)
        q_out[k], residual[k], iterations[k] = qk, r, it
    return IKResult(
        q=q_out,
        residual=residual,
        reachable=residual <= params.unreachable,
        iterations=iterations,
        seconds=time.perf_counter() - t0,
    )


def skew(robot, q_rbf: np.ndarray, upsilon: np.ndarray, target: np.ndarray, frame: int, params: IKParams = IKParams()) -> tuple[np.ndarray, float]:
    """The thesis's proof of concept (6.5.5): ONE IK solve at `frame` (the contact frame) for
    `target` [m], starting from q_rbf[frame]; then every joint skewed toward it by Upsilon:
    q(tau) = q_rbf(tau) + upsilon(tau) * (q_ik - q_rbf[frame]). Returns q (T,n) and the
    residual at `frame` [m].

    Frames where upsilon > 0 are held inside the joint limits; frames where upsilon == 0 are
    q_rbf unchanged.
    """
    q_rbf = np.asarray(q_rbf, dtype=float)
    upsilon = np.asarray(upsilon, dtype=float)
    target = np.asarray(target, dtype=float)
    T = len(q_rbf)
    if q_rbf.ndim != 2 or q_rbf.shape[1] != robot.n_joints or T == 0:
        raise InvalidParameter(f"the 'q_rbf' argument of skew must be a (T, {robot.n_joints}) array [rad]. Got shape {q_rbf.shape} instead.")
    if upsilon.shape != (T,) or not np.all((upsilon >= 0) & (upsilon <= 1)):
        raise InvalidParameter(f"the 'upsilon' argument of skew must be a ({T},) array in [0, 1]. Got shape {upsilon.shape} instead.")
    if target.shape != (3,) or not np.isfinite(target).all():
        raise InvalidParameter(f"the 'target' argument of skew must be a finite (3,) array [m]. Got {target!r} instead.")
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not -T <= frame < T:
        raise InvalidParameter(f"the 'frame' argument of skew must be an int in [0, {T}). Got {frame!r} instead.")
    q_ik, _, _ = solve_frame(robot, target, q_rbf[frame], q_rbf[frame], params)
    q = q_rbf + upsilon[:, None] * (q_ik - q_rbf[frame])
    moved = upsilon > 0
    q[moved] = robot.clip(q[moved])
    residual = float(np.linalg.norm(robot.fk(q[frame]) - target))
    return q, residual
