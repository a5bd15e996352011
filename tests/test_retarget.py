"""Euler angles, the actuator-axis decomposition and retargeting (thesis 2.6.1), against analytic
cases, the thesis's own formulas, scipy's Davenport angles and round trips through BVH files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pipelines.bvh import read_bvh, write_bvh
from pipelines.export_capture import SKELETON, robot_to_bvh, skeleton_retargeting
from pipelines.kinematics import RobotModel
from pipelines.retarget import JointGroup, Mapping, default_mapping, retarget, segment_globals
from pipelines.rotations import (
    TAIT_BRYAN_ORDERS,
    axis_rotation,
    chain_rotation,
    decompose,
    euler_to_matrix,
    matrix_to_euler,
    rotation_angle,
)

X, Y, Z = np.eye(3)


def Rx(a):
    return axis_rotation(X, [a])[0]


def Ry(a):
    return axis_rotation(Y, [a])[0]


def Rz(a):
    return axis_rotation(Z, [a])[0]


def thesis_eq_2_1(phi: float, theta: float, psi: float) -> np.ndarray:
    """Thesis eq. 2.1 typed as printed: phi about z (roll), theta about y (pitch), psi about x."""
    s, c = np.sin, np.cos
    return np.array(
        [
            [c(theta) * c(phi), -c(theta) * s(phi), s(theta)],
            [c(psi) * s(phi) + s(psi) * s(theta) * c(phi), c(psi) * c(phi) - s(psi) * s(theta) * s(phi), -s(psi) * c(theta)],
            [s(psi) * s(phi) - c(psi) * s(theta) * c(phi), s(psi) * c(phi) + c(psi) * s(theta) * s(phi), c(psi) * c(theta)],
        ]
    )


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_nasa_zyx_is_thesis_eq_2_1(phi, theta, psi):
    R = euler_to_matrix([phi, theta, psi], "zyx")[0]
    assert np.allclose(R, thesis_eq_2_1(phi, theta, psi), atol=1e-12)
    assert np.allclose(R, Rx(psi) @ Ry(theta) @ Rz(phi), atol=1e-12)


@pytest.mark.parametrize("order", TAIT_BRYAN_ORDERS)
def test_bvh_channel_order_is_intrinsic_product(order):
    a = np.array([0.3, -0.7, 1.1])
    R = {"X": Rx, "Y": Ry, "Z": Rz}
    expected = R[order[0]](a[0]) @ R[order[1]](a[1]) @ R[order[2]](a[2])
    assert np.allclose(euler_to_matrix(a, order)[0], expected, atol=1e-12)


@pytest.mark.parametrize("order", TAIT_BRYAN_ORDERS + tuple(o.lower() for o in TAIT_BRYAN_ORDERS))
def test_euler_from_matrix_recomposes_and_stays_continuous(order):
    rng = np.random.default_rng(7)
    angles = np.cumsum(rng.normal(scale=0.05, size=(800, 3)), axis=0)  # wanders over several turns
    R = euler_to_matrix(angles, order)
    back = matrix_to_euler(R, order, start=angles[0])
    assert np.abs(euler_to_matrix(back, order) - R).max() < 1e-12
    assert np.abs(np.diff(back, axis=0)).max() < 0.5  # no 2 pi (or pi) jumps


def test_euler_at_gimbal_lock_recomposes():
    R = euler_to_matrix([[0.4, np.pi / 2, -0.3]], "ZXY")
    back = matrix_to_euler(R, "ZXY")
    assert np.abs(euler_to_matrix(back, "ZXY") - R).max() < 1e-12


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_three_axis_decomposition_equals_scipy_davenport(seed):
    """Consecutive axes perpendicular (Davenport's condition, scipy's as_davenport)."""
    rng = np.random.default_rng(seed)
    w1 = Rotation.random(random_state=seed).apply(X)
    w2 = np.cross(w1, rng.normal(size=3))
    w2 /= np.linalg.norm(w2)
    w3 = Rotation.from_rotvec(w2 * rng.uniform(0.2, 2.9)).apply(w1)
    q = np.array([rng.uniform(-3, 3), rng.uniform(-2.8, 2.8), rng.uniform(-3, 3)])
    N = chain_rotation([w1, w2, w3], q[None])
    ours, residual = decompose(N, [w1, w2, w3], start=q)
    reference = Rotation.from_matrix(N[0]).as_davenport(np.stack([w1, w2, w3]), "intrinsic")
    assert residual[0] < 1e-10
    assert np.allclose(ours[0], q, atol=1e-9)
    assert np.allclose(chain_rotation([w1, w2, w3], reference[None]), N, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 3))
def test_closed_form_for_oblique_axes(seed, k):
    """Arbitrary (not perpendicular) axes: the angles come back exactly along a smooth path."""
    rng = np.random.default_rng(seed)
    axes = [v / np.linalg.norm(v) for v in rng.normal(size=(k, 3))]
    q = np.cumsum(rng.normal(scale=0.02, size=(100, k)), axis=0) + rng.uniform(-1, 1, k)
    N = chain_rotation(axes, q)
    back, residual = decompose(N, axes, start=q[0])
    J_min = np.linalg.svd(np.stack([chain_rotation(axes[j + 1 :], q[:, j + 1 :]).transpose(0, 2, 1) @ axes[j] for j in range(k)], axis=2), compute_uv=False)[:, -1]
    assume(J_min.min() > 0.05)  # a path through a singularity may come back on the other branch
    assert residual.max() < 1e-9
    assert np.abs(back - q).max() < 1e-7


def test_unreachable_rotation_gets_least_squares_and_residual():
    """One axis z: a rotation with a tilt about x keeps its z part and reports the tilt."""
    N = (Rz(0.6) @ Rx(0.2))[None]
    q, residual = decompose(N, [Z])
    assert q[0, 0] == pytest.approx(0.6, abs=1e-12)
    assert residual[0] == pytest.approx(0.2, abs=1e-12)


def thesis_shoulder(R: np.ndarray) -> tuple[float, float, float]:
    """Thesis 2.6.1's right-shoulder formulas, step by step, atan read as atan2.

    The thesis's rotation matrices R_{a,axis} turn the frame, not the vector (R_{a,x} is our
    R_x(-a)); with that reading its first, second and third formulas are exact. Its
    R_{pi/2 - in/out, y} does not divide out the in/out rotation its second formula measured,
    so the division uses that rotation's own inverse.
    """
    theta_rotate = np.arctan2(R[1, 2], R[2, 2])
    minus_rotation = Rx(theta_rotate) @ R  # the reverse rotation about x
    beta = np.arctan2(minus_rotation[0, 2], minus_rotation[2, 2])
    theta_in_out = -np.pi / 2 + beta
    minus_everything = Ry(-beta) @ minus_rotation
    theta_upper_arm = np.arctan2(minus_everything[0, 1], minus_everything[1, 1])
    return theta_rotate, theta_in_out, theta_upper_arm


# the thesis's shoulder as a joint group: rotate about x, in/out about y from its pi/2 origin,
# the upper arm about z, each turning the frame (so the vector axes are -x, y, -z)
THESIS_SHOULDER = JointGroup(
    segment="rshldr",
    joints=("rShoulderRotate", "rShoulderInOut", "rUpperArmRotate"),
    indices=(0, 1, 2),
    axes=(-X, Y, Ry(np.pi / 2) @ -Z),
    fixed=Ry(np.pi / 2),
)


@pytest.mark.parametrize(
    "angles",
    [(0.3, -0.8, 0.5), (-1.0, -1.2, 0.2), (0.7, -0.3, -1.1), (0.0, -0.5, 0.0), (1.2, -2.9, -0.6), (-0.2, -1.5, 2.0)],
)
def test_shoulder_decomposition_reproduces_thesis_formulas(angles):
    """In/out in (-pi, 0), the range the thesis's atan covers (cos of the lift positive)."""
    theta = np.array(angles)
    R = THESIS_SHOULDER.rotation(theta[None])[0]
    assert np.allclose(R, Rx(-theta[0]) @ Ry(theta[1] + np.pi / 2) @ Rz(-theta[2]), atol=1e-12)
    assert np.allclose(thesis_shoulder(R), theta, atol=1e-12)
    ours, residual = THESIS_SHOULDER.angles(R[None], start=theta)
    assert residual[0] < 1e-12
    assert np.allclose(ours[0], thesis_shoulder(R), atol=1e-9)


def test_thesis_shoulder_thought_experiment():
    """'the amount by which a vector pointed in the x direction would be moved into z': with
    every angle zero the frame is turned by the pi/2 origin of in/out, x (straight to the
    right) into z (straight forward); in/out = -pi/2 undoes it."""
    R = THESIS_SHOULDER.rotation(np.zeros((1, 3)))[0]
    assert np.allclose(R.T @ X, Z, atol=1e-12)
    assert np.allclose(THESIS_SHOULDER.angles(R[None], start=np.zeros(3))[0][0], 0.0, atol=1e-12)
    assert np.allclose(THESIS_SHOULDER.rotation(np.array([[0.0, -np.pi / 2, 0.0]]))[0], np.eye(3), atol=1e-12)


# ------------------------------------------------------------------ retargeting Leonardo


@pytest.fixture(scope="module")
def leonardo():
    robot = RobotModel.load("leonardo")
    return robot, skeleton_retargeting(robot, Mapping.load(default_mapping("leonardo")))


def smooth_trajectory(robot: RobotModel, seed: int, T: int = 360) -> np.ndarray:
    """Random smooth joint paths inside 60 % of the limits, away from Leonardo's two
    singularities (hip_front_back = 0: torso rotation and hip side-side turn about one vertical
    axis; shoulder in/out = 0: shoulder rotate and upper-arm rotation share the arm's axis),
    where only the sum of two angles is defined."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T / 120.0, T)[:, None]
    n = robot.n_joints
    centre = rng.uniform(-0.3, 0.3, n) * robot.upper
    q = centre + rng.uniform(0.05, 0.3, n) * robot.upper * np.sin(2 * np.pi * rng.uniform(0.2, 1.0, n) * t + rng.uniform(0, 6, n))
    names = robot.joint_names
    q[:, names.index("hip_front_back")] = rng.choice([-1, 1]) * (0.25 + 0.15 * np.sin(1.3 * t[:, 0]))
    q[:, names.index("right_shoulder_in_out")] = rng.choice([-1, 1]) * (1.0 + 0.5 * np.sin(0.9 * t[:, 0]))
    return np.clip(q, 0.6 * robot.lower, 0.6 * robot.upper)


def random_rotations(rng, T: int, scale: float) -> np.ndarray:
    """A smooth random rotation path (T, 3, 3)."""
    rv = np.cumsum(rng.normal(scale=scale, size=(T, 3)), axis=0)
    return Rotation.from_rotvec(rv).as_matrix()


ORDER_SETS = [{name: order for name, _ in SKELETON} for order in TAIT_BRYAN_ORDERS] + [
    {name: TAIT_BRYAN_ORDERS[k % 6] for k, (name, _) in enumerate(SKELETON)}  # a different order per joint
]


@pytest.mark.parametrize("orders", ORDER_SETS, ids=[o["Hips"] for o in ORDER_SETS[:-1]] + ["mixed"])
def test_bvh_round_trip_gives_the_joint_angles_back(tmp_path, leonardo, orders):
    """joints -> segment orientations (collar and spine turning, the actor walking around) ->
    BVH file -> import -> the same angles to 1e-6 rad."""
    robot, rt = leonardo
    rng = np.random.default_rng(len(tmp_path.name))
    q = smooth_trajectory(robot, seed=int(rng.integers(1000)))
    T = len(q)
    folded = {"Spine": random_rotations(rng, T, 0.02), "RightShoulder": random_rotations(rng, T, 0.02)}
    bvh = robot_to_bvh(rt, q, 1 / 120, orders=orders, folded=folded, root=random_rotations(rng, T, 0.03))
    path = tmp_path / "walk.bvh"
    write_bvh(path, bvh)
    back = read_bvh(path)
    assert [j.rotation_order for j in back.joints] == [orders[name] for name, _ in SKELETON]
    out = retarget(rt, back.global_rotations(), back.frame_time)
    assert np.abs(out.q - q).max() < 1e-6
    assert max(r.max() for r in out.residual.values()) < 1e-6


def test_collar_is_folded_into_the_shoulder(leonardo):
    """The collar's motion changes nothing when the upper arm keeps its orientation relative to
    the chest (only the split between the collar's and the arm's local rotations changes)."""
    robot, rt = leonardo
    q = smooth_trajectory(robot, seed=3, T=120)
    still = robot_to_bvh(rt, q, 1 / 120)
    turning = robot_to_bvh(rt, q, 1 / 120, folded={"RightShoulder": random_rotations(np.random.default_rng(0), 120, 0.05)})
    L = turning.local_rotations()
    G = turning.global_rotations()
    assert np.allclose(np.einsum("tji,tjk->tik", G["Chest"], G["RightArm"]), L["RightShoulder"] @ L["RightArm"], atol=1e-9)
    assert not np.allclose(still.local_rotations()["RightArm"], L["RightArm"], atol=1e-3)
    a = retarget(rt, still.global_rotations(), 1 / 120).q
    b = retarget(rt, turning.global_rotations(), 1 / 120).q
    assert np.abs(a - b).max() < 1e-9


def test_angles_stay_continuous_past_pi(leonardo):
    """The upper arm turning 0 -> 5 rad (limits off): no 2 pi jump, the same angles back."""
    robot, rt = leonardo
    q = smooth_trajectory(robot, seed=5, T=240)
    q[:, robot.joint_names.index("right_upper_arm")] = np.linspace(0.0, 5.0, len(q))
    out = retarget(rt, segment_globals(rt, q), 1 / 120, limits=False)
    assert np.abs(np.diff(out.q, axis=0)).max() < 0.1
    assert np.abs(out.q - q).max() < 1e-6


def test_joint_limits_hold_and_the_residual_says_what_was_lost(leonardo):
    robot, rt = leonardo
    q = smooth_trajectory(robot, seed=6, T=240)
    j = robot.joint_names.index("right_elbow")
    q[:, j] = np.linspace(0.0, 3.0, len(q))  # the limit is 2.4
    out = retarget(rt, segment_globals(rt, q), 1 / 120)
    assert out.q[:, j].max() <= robot.upper[j] + 1e-9
    beyond = q[:, j] > robot.upper[j]
    assert out.residual["right_elbow+right_forearm"][beyond].max() > 0.3
    assert out.residual["right_elbow+right_forearm"][~beyond].max() < 1e-6


def test_noise_near_a_singularity_is_damped(leonardo):
    """Upright torso (hip_front_back = 0, where torso rotation and hip side-side share an axis)
    with 0.5 deg of suit noise: the closed form alone would swing both angles by whole radians;
    the damped fit keeps them smooth and reports a small residual."""
    robot, rt = leonardo
    rng = np.random.default_rng(2)
    q = smooth_trajectory(robot, seed=8, T=240)
    q[:, robot.joint_names.index("hip_front_back")] = 0.0
    G = segment_globals(rt, q)
    noisy = {k: Rotation.from_rotvec(rng.normal(scale=np.radians(0.5), size=(len(q), 3))).as_matrix() @ v for k, v in G.items()}
    out = retarget(rt, noisy, 1 / 120)
    torso = [robot.joint_names.index(n) for n in ("torso_rotate", "hip_front_back", "hip_side_side")]
    assert np.abs(np.diff(out.q[1:, torso], axis=0)).max() < 10.0 / 120 + 0.05  # frame 0 leaves the rest pose
    assert np.median(out.residual["torso_rotate+hip_front_back+hip_side_side"]) < np.radians(1.0)
    sum_error = (out.q[:, torso[0]] + out.q[:, torso[2]]) - (q[:, torso[0]] + q[:, torso[2]])
    assert np.median(np.abs(sum_error)) < np.radians(2.0)


def test_residual_is_a_rotation_angle():
    assert rotation_angle(Rz(0.25)[None])[0] == pytest.approx(0.25)
