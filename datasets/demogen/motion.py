"""The teacher's end-effector motion: sums of minimum-jerk submovements, and IK to joints.

A segment is one or more overlapping minimum-jerk submovements (Flash and Hogan). Its speed is
exactly zero before its first submovement starts and after its last one ends, so its true
begin and end markers are those two times; a late second submovement makes the speed dip
inside the segment without reaching zero: a hesitation, the source of false markers (Fig 5-1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipelines.kinematics import RobotModel


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0, 1], held outside."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


@dataclass(frozen=True)
class Submovement:
    """A minimum-jerk displacement `delta` [m] that starts at `start` [s] and lasts `duration` [s]."""

    start: float
    duration: float
    delta: np.ndarray

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass
class Segment:
    """One goal-directed stream of the teacher (reach, press, ...): its submovements.

    contact: the kind of contact that holds from this segment's end until the next segment
    that has `breaks_contact` begins ('press', 'grip', 'swat' or None).
    """

    name: str
    submovements: list[Submovement] = field(default_factory=list)
    contact: str | None = None

    @property
    def begin(self) -> float:
        return min(s.start for s in self.submovements)

    @property
    def end(self) -> float:
        return max(s.end for s in self.submovements)


def path(start: np.ndarray, segments: list[Segment], t: np.ndarray) -> np.ndarray:
    """End-effector positions (T, 3) [m] at times t [s] of the teacher who starts at `start`."""
    x = np.repeat(np.asarray(start, float)[None, :], len(t), axis=0)
    for seg in segments:
        for sub in seg.submovements:
            x += min_jerk((t - sub.start) / sub.duration)[:, None] * sub.delta[None, :]
    return x


def speed(segments: list[Segment], t: np.ndarray) -> np.ndarray:
    """The teacher's end-effector speed (T,) [m/s], analytic."""
    v = np.zeros((len(t), 3))
    for seg in segments:
        for sub in seg.submovements:
            u = np.clip((t - sub.start) / sub.duration, 0.0, 1.0)
            ds = 30.0 * u * u * (1.0 - u) ** 2 / sub.duration
            v += ds[:, None] * sub.delta[None, :]
    return np.linalg.norm(v, axis=1)


def inverse_kinematics_path(
    robot: RobotModel,
    x: np.ndarray,
    q_start: np.ndarray,
    q_posture: np.ndarray,
    joint_weights: np.ndarray,
    iterations: int = 4,
    damping: float = 1e-3,
    posture_gain: float = 0.05,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint path (T, n) [rad] whose end effector follows x (T, 3) [m], warm-started frame by frame.

    Weighted damped least squares (a human moves the arm more than the torso: a large weight
    makes a joint stiff), with a null-space pull of `posture_gain` per iteration toward
    `q_posture`. Returns the joints and the residual (T,) [m].
    """
    n = robot.n_joints
    w_inv = 1.0 / np.asarray(joint_weights, float)
    q = np.asarray(q_start, float).copy()
    out = np.empty((len(x), n))
    residual = np.empty(len(x))
    eye3 = np.eye(3)
    for k, target in enumerate(x):
        for _ in range(iterations):
            p, J = robot.fk_and_jacobian(q)
            e = target - p
            Jw = J * w_inv[None, :]
            A = Jw @ J.T + damping**2 * eye3
            dq = Jw.T @ np.linalg.solve(A, e)
            J_pinv = Jw.T @ np.linalg.solve(Jw @ J.T + 1e-9 * eye3, eye3)
            null = np.eye(n) - J_pinv @ J
            dq += null @ (posture_gain * (q_posture - q))
            q = robot.clip(q + dq)
        out[k] = q
        residual[k] = np.linalg.norm(target - robot.fk(q))
    return out, residual
