"""Rotations of the capture side (thesis 2.6.1), vectorised over frames.

- Euler angles to rotation matrices and back, in every order a BVH file can declare. `order`
  names the axes in the order the angles are given and applied as intrinsic (body-fixed)
  rotations: "ZXY" is R = R_Z(a0) R_X(a1) R_Y(a2), which is what BVH's channel line
  "Zrotation Xrotation Yrotation" means. Lower case ("zyx") names extrinsic (fixed-axis)
  rotations applied in that order: thesis eq. 2.1, the "ZYX-Euler" or NASA standard aeroplane
  matrix (rotate about z, then y, then x), is `euler_to_matrix([phi, theta, psi], "zyx")`,
  which equals R_x(psi) R_y(theta) R_z(phi).
- The decomposition of a rotation into rotations about given axes, one angle per axis (the
  thesis's "decomposing these relative rotation matrices into principal axes of rotation of the
  actuators"), in closed form for one, two or three axes, with a least-squares fit where the
  rotation is not exactly reachable. Angles stay continuous from frame to frame: of the two
  solutions of a three-axis decomposition the one nearest the previous frame is kept, and no
  angle jumps by 2 pi.

Matrices are active (v' = R v), shape (T, 3, 3); angles in radians.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

TAIT_BRYAN_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")  # the six a BVH channel line can take


def _check_order(order: str) -> None:
    if len(order) != 3 or order.upper() not in TAIT_BRYAN_ORDERS or not (order.isupper() or order.islower()):
        raise ValueError(
            f"Euler order must be three distinct axes, all upper case (intrinsic) or all lower case "
            f"(extrinsic), one of {list(TAIT_BRYAN_ORDERS)}; got {order!r}"
        )


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices (T, 3, 3) of Euler angles (T, 3) [rad] given in `order` (see module)."""
    _check_order(order)
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    return Rotation.from_euler(order, angles).as_matrix()


def matrix_to_euler(R: np.ndarray, order: str, start: np.ndarray | None = None) -> np.ndarray:
    """Euler angles (T, 3) [rad] of rotations R (T, 3, 3) in `order`, continuous over frames.

    The three-axis `decompose` about the order's axes: of the two solutions of each frame the
    one nearest the previous frame is kept, shifted by whole turns to follow it (the first frame
    follows `start`, default zeros). At gimbal lock (middle angle +-90 deg) only the sum or
    difference of the outer angles is defined; the outermost factor's angle keeps its previous
    value.
    """
    _check_order(order)
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    axes = [_AXIS[c.upper()] for c in order]
    start = np.zeros(3) if start is None else np.asarray(start, dtype=float)
    if order.isupper():  # intrinsic: R = R_a0 R_a1 R_a2
        return decompose(R, axes, start=start)[0]
    # extrinsic: the first angle turns about a fixed axis first, so R = R_a2 R_a1 R_a0
    return decompose(R, axes[::-1], start=start[::-1])[0][:, ::-1]


_AXIS = dict(zip("XYZ", np.eye(3)))


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (T, 3, 3) by `angle` (T,) about the unit `axis` (3,) (Rodrigues' formula)."""
    w = np.asarray(axis, dtype=float)
    w = w / np.linalg.norm(w)
    angle = np.atleast_1d(np.asarray(angle, dtype=float))
    K = skew(w)
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    return np.eye(3) * c + K * s + np.outer(w, w) * (1.0 - c)


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """The angle (T,) [rad] of each rotation (T, 3, 3): 0 for the identity, at most pi."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    return np.linalg.norm(Rotation.from_matrix(R).as_rotvec(), axis=1)


def chain_rotation(axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    """R_1(q_1) R_2(q_2) ... (T, 3, 3) for rotations about `axes` (each (3,)) by q (T, k)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.broadcast_to(np.eye(3), (len(q), 3, 3)).copy()
    for j, w in enumerate(axes):
        out = out @ axis_rotation(w, q[:, j])
    return out


def _vex2(N: np.ndarray) -> np.ndarray:
    """(N32 - N23, N13 - N31, N21 - N12) per frame: twice the sine-weighted rotation axis."""
    return np.stack([N[:, 2, 1] - N[:, 1, 2], N[:, 0, 2] - N[:, 2, 0], N[:, 1, 0] - N[:, 0, 1]], axis=1)


def single_axis_angle(N: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The angle q (T,) of the rotation about `w` nearest N (T, 3, 3) (least squares, exact when
    N is such a rotation): q = atan2(w . vex(N - N^T), trace N - w^T N w)."""
    w = np.asarray(w, dtype=float)
    wNw = np.einsum("i,tij,j->t", w, N, w)
    return np.arctan2(_vex2(N) @ w, np.trace(N, axis1=1, axis2=2) - wNw)


def angle_about(w: np.ndarray, p: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation angle about `w` that turns p (T, 3) toward target (T, 3) (Paden-Kahan's first
    subproblem), and the length of p's part across w (near 0: the angle is undefined)."""
    w = np.asarray(w, dtype=float)
    p_across = p - np.outer(p @ w, w)
    t_across = target - np.outer(target @ w, w)
    angle = np.arctan2(np.cross(p_across, t_across) @ w, np.sum(p_across * t_across, axis=1))
    return angle, np.linalg.norm(p_across, axis=1)


DEGENERATE = 1e-9  # below this, an axis-crossing part is taken as zero (gimbal lock)
DAMPING = 0.05  # [rad of residual per rad of joint motion] near a singularity (see decompose)
ILL_CONDITIONED = 0.05  # smallest singular value of the axes' Jacobian below which damping applies


def decompose(
    N: np.ndarray,
    axes: list[np.ndarray],
    start: np.ndarray | None = None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
    max_step: float = np.inf,
    iterations: int = 30,
) -> tuple[np.ndarray, np.ndarray]:
    """Angles q (T, k) with R_1(q_1) ... R_k(q_k) nearest N (T, 3, 3), and the residual (T,) [rad].

    The residual is the angle of the rotation left over, (R(q))^T N.

    - One axis: closed form, the least-squares angle.
    - Two axes: closed form where N is reachable.
    - Three axes: the closed form for arbitrary axes (the middle angle from
      w1^T N w3 = w1^T R_2(q_2) w3, then the outer ones by Paden-Kahan's first subproblem); of
      its two solutions the one nearest the previous frame is kept. At gimbal lock (the outer
      axes aligned) only their sum is defined: the first keeps its previous value.
    - Where N is not reachable (residual above 1e-9 rad), and for more than three axes:
      Gauss-Newton on the residual rotation, from the closed form.
    - Frames where the axes are ill-conditioned (the Jacobian's smallest singular value below
      0.05: near a gimbal lock, where the closed form turns a little measurement noise into
      large swings of the outer angles) and an angle moves more than `max_step` [rad] from
      the previous frame, and frames where an angle leaves `limits` (lower, upper), are solved
      one after another, damped toward the previous frame (Levenberg-Marquardt with DAMPING)
      and kept inside the limits. They trade a small residual for smooth, feasible angles (the
      residual says how much); a smooth exact solution is kept as it is.

    Angles are continuous over frames (no 2 pi jumps), starting near `start` (default zeros).
    """
    N = np.asarray(N, dtype=float).reshape(-1, 3, 3)
    axes = [np.asarray(w, dtype=float) / np.linalg.norm(w) for w in axes]
    k = len(axes)
    T = len(N)
    start = np.zeros(k) if start is None else np.asarray(start, dtype=float)
    if k == 1:
        q = single_axis_angle(N, axes[0])[:, None]
    elif k == 2:
        q = _two_axes(N, axes)
    elif k == 3:
        q = _three_axes(N, axes, start)
    else:
        q = np.tile(start, (T, 1))
    q = _continuous(q, start)
    residual = _residual(N, axes, q)
    refine = np.zeros(T, bool) if k == 1 else (residual > 1e-9 if k <= 3 else np.ones(T, bool))
    if refine.any():
        idx = np.flatnonzero(refine)
        q_fit = _least_squares(N[idx], axes, q[idx], iterations)
        r_fit = _residual(N[idx], axes, q_fit)
        better = r_fit < residual[idx]
        q[idx[better]], residual[idx[better]] = q_fit[better], r_fit[better]
    lower, upper = (np.full(k, -np.inf), np.full(k, np.inf)) if limits is None else (np.asarray(b, float) for b in limits)
    weak = np.any((q < lower - 1e-12) | (q > upper + 1e-12), axis=1)
    if k >= 2 and np.isfinite(max_step):
        step = np.abs(np.diff(q, axis=0, prepend=start[None])).max(axis=1)
        weak |= (_smallest_singular_value(axes, q) < ILL_CONDITIONED) & (step > max_step)
    if weak.any():
        q, residual = _damped_sequential(N, axes, q, residual, weak, start, (lower, upper), iterations)
        q = _continuous(q, start)
    return q, residual


def _residual(N: np.ndarray, axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    return rotation_angle(np.einsum("tji,tjk->tik", chain_rotation(axes, q), N))


def _jacobian(axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    """(T, 3, k): joint j's axis in the end frame, (R_{j+1} ... R_k)^T w_j."""
    k = len(axes)
    J = np.empty((len(q), 3, k))
    for j in range(k):
        tail = chain_rotation(axes[j + 1 :], q[:, j + 1 :]) if j + 1 < k else np.broadcast_to(np.eye(3), (len(q), 3, 3))
        J[:, :, j] = np.einsum("tji,j->ti", tail, axes[j])
    return J


def _smallest_singular_value(axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    return np.linalg.svd(_jacobian(axes, q), compute_uv=False)[:, -1]


def _error(N: np.ndarray, axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    """log((R(q))^T N) (T, 3), in the end frame."""
    return Rotation.from_matrix(np.einsum("tji,tjk->tik", chain_rotation(axes, q), N)).as_rotvec()


def _least_squares(N: np.ndarray, axes: list[np.ndarray], q0: np.ndarray, iterations: int) -> np.ndarray:
    """Gauss-Newton on the residual rotation, batched over frames."""
    q = q0.copy()
    k = len(axes)
    for _ in range(iterations):
        J = _jacobian(axes, q)
        JtJ = np.einsum("tai,taj->tij", J, J) + 1e-12 * np.eye(k)
        step = np.linalg.solve(JtJ, np.einsum("tai,ta->ti", J, _error(N, axes, q))[..., None])[..., 0]
        q = q + step
        if np.max(np.abs(step)) < 1e-13:
            break
    return q


def _damped_sequential(
    N: np.ndarray,
    axes: list[np.ndarray],
    q: np.ndarray,
    residual: np.ndarray,
    weak: np.ndarray,
    start: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    iterations: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Re-solve the `weak` frames in time order: min |log(R(q)^T N)|^2 + DAMPING^2 |q - q_prev|^2
    inside the limits (projected steps)."""
    q = q.copy()
    k = len(axes)
    lam2 = DAMPING**2
    for t in np.flatnonzero(weak):
        previous = q[t - 1] if t > 0 else np.clip(start, *limits)
        x = previous.copy()
        for _ in range(iterations):
            J = _jacobian(axes, x[None])[0]
            e = _error(N[t : t + 1], axes, x[None])[0]
            step = np.linalg.solve(J.T @ J + lam2 * np.eye(k), J.T @ e - lam2 * (x - previous))
            moved = np.clip(x + step, *limits) - x
            x = x + moved
            if np.max(np.abs(moved)) < 1e-12:
                break
        q[t] = x
        residual[t] = _residual(N[t : t + 1], axes, x[None])[0]
    return q, residual


def _two_axes(N: np.ndarray, axes: list[np.ndarray]) -> np.ndarray:
    w1, w2 = axes
    q1, across = angle_about(w1, np.tile(w2, (len(N), 1)), N @ w2)
    q1 = np.where(across < DEGENERATE, 0.0, q1)  # w2 parallel to w1: only the sum is defined
    rest = np.einsum("tji,tjk->tik", axis_rotation(w1, q1), N)
    return np.stack([q1, single_axis_angle(rest, w2)], axis=1)


def _three_axes(N: np.ndarray, axes: list[np.ndarray], start: np.ndarray) -> np.ndarray:
    w1, w2, w3 = axes
    T = len(N)
    d12, d23 = w1 @ w2, w2 @ w3
    a = w1 @ w3 - d12 * d23
    b = w1 @ np.cross(w2, w3)
    c = np.einsum("i,tij,j->t", w1, N, w3) - d12 * d23
    r = np.hypot(a, b)
    base = np.arctan2(b, a)
    spread = np.arccos(np.clip(c / r, -1.0, 1.0)) if r > DEGENERATE else np.zeros(T)
    candidates = []
    for q2 in (base + spread, base - spread):
        v = axis_rotation(w2, q2) @ w3
        q1, across1 = angle_about(w1, v, N @ w3)
        u = np.einsum("tij,j->ti", axis_rotation(w2, -q2), w1)
        minus_q3, across3 = angle_about(w3, u, np.einsum("tji,j->ti", N, w1))
        q = np.stack([q1, q2, -minus_q3], axis=1)
        locked = (across1 < DEGENERATE) | (across3 < DEGENERATE)
        candidates.append((q, locked))
    out = np.empty((T, 3))
    previous = start
    for t in range(T):
        options = []
        for q, locked in candidates:
            qt = q[t].copy()
            if locked[t]:  # gimbal lock: keep q1, put the rest into q3
                qt[0] = previous[0]
                rest = (axis_rotation(w1, [qt[0]])[0] @ axis_rotation(w2, [qt[1]])[0]).T @ N[t]
                qt[2] = single_axis_angle(rest[None], w3)[0]
            options.append(previous + wrap(qt - previous))
        out[t] = min(options, key=lambda o: float(np.sum((o - previous) ** 2)))
        previous = out[t]
    return out


def _continuous(q: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Shift whole turns so that no angle jumps by more than pi, the first frame near `start`."""
    q = q.copy()
    q[0] = start + wrap(q[0] - start)
    return np.unwrap(q, axis=0)
