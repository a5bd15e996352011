"""Robot models through Pinocchio: the Leonardo URDF equals its DH table; Jacobians; Panda."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.kinematics import RobotModel
from schemas.robot_models import INCH, LEONARDO_DH, LEONARDO_URDF, leonardo_urdf


def dh_product(q: np.ndarray) -> np.ndarray:
    """Hand position [m] by the standard DH product Rz(theta) Tz(d) Tx(a) Rx(alpha), directly."""
    T = np.eye(4)
    for joint, qi in zip(LEONARDO_DH, q):
        th = qi + joint.theta_offset
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(joint.alpha), np.sin(joint.alpha)
        A = np.array(
            [
                [ct, -st * ca, st * sa, joint.a * ct],
                [st, ct * ca, -ct * sa, joint.a * st],
                [0.0, sa, ca, joint.d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
    return T[:3, 3]


@pytest.fixture(scope="module")
def leonardo() -> RobotModel:
    return RobotModel.load("leonardo")


def test_leonardo_urdf_fk_equals_dh_product_for_1000_random_joint_vectors(leonardo):
    rng = np.random.default_rng(0)
    q = rng.uniform(leonardo.lower, leonardo.upper, (1000, leonardo.n_joints))
    ours = leonardo.fk(q)
    direct = np.array([dh_product(qk) for qk in q])
    assert np.max(np.linalg.norm(ours - direct, axis=1)) < 1e-9


def test_leonardo_zero_pose_points_the_arm_along_y(leonardo):
    hand = leonardo.fk(np.zeros(leonardo.n_joints)) / INCH
    np.testing.assert_allclose(hand, [-1.33, 8.16, 7.365], atol=1e-9)


def test_leonardo_joint_names_and_limits_come_from_the_table(leonardo):
    assert leonardo.joint_names == [j.name for j in LEONARDO_DH]
    np.testing.assert_allclose(leonardo.lower, [j.lower for j in LEONARDO_DH])
    np.testing.assert_allclose(leonardo.upper, [j.upper for j in LEONARDO_DH])


def test_shipped_urdf_is_the_one_generated_from_the_table():
    assert LEONARDO_URDF.read_text() == leonardo_urdf()


def test_theta_offsets_are_folded_into_the_urdf_exactly(tmp_path):
    from dataclasses import replace

    import schemas.robot_models as rm

    shifted = tuple(replace(j, theta_offset=0.1 * (i + 1)) for i, j in enumerate(LEONARDO_DH))
    path = tmp_path / "shifted.urdf"
    path.write_text(leonardo_urdf(shifted))
    model = RobotModel.load("custom", path, rm.LEONARDO_EE_FRAME)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-1, 1, (50, 9)):
        T = np.eye(4)
        for joint, qi in zip(shifted, q):
            th = qi + joint.theta_offset
            ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(joint.alpha), np.sin(joint.alpha)
            T = T @ np.array([[ct, -st * ca, st * sa, joint.a * ct], [st, ct * ca, -ct * sa, joint.a * st], [0, sa, ca, joint.d], [0, 0, 0, 1]])
        np.testing.assert_allclose(model.fk(q), T[:3, 3], atol=1e-9)


@pytest.mark.parametrize("robot_type", ["leonardo", "panda"])
def test_jacobians_equal_finite_differences(robot_type):
    robot = RobotModel.load(robot_type)
    rng = np.random.default_rng(1)
    lo, hi = np.maximum(robot.lower, -2.5), np.minimum(robot.upper, 2.5)
    qs = rng.uniform(lo, hi, (20, robot.n_joints))
    J = robot.jacobians(qs)
    eps = 1e-6
    for k, q in enumerate(qs):
        numeric = np.stack([(robot.fk(q + eps * e) - robot.fk(q - eps * e)) / (2 * eps) for e in np.eye(robot.n_joints)], axis=1)
        np.testing.assert_allclose(J[k], numeric, atol=1e-7)


def test_panda_comes_from_example_robot_data_with_the_fingers_locked():
    panda = RobotModel.load("panda")
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.ee_frame == "panda_hand"
    # ready pose: the hand is about 0.31 m in front of the base, 0.59 m up
    hand = panda.fk(np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785]))
    np.testing.assert_allclose(hand, [0.307, 0.0, 0.590], atol=2e-3)


def test_fk_of_a_trajectory_equals_fk_frame_by_frame(leonardo):
    rng = np.random.default_rng(2)
    q = rng.uniform(leonardo.lower, leonardo.upper, (30, 9))
    np.testing.assert_array_equal(leonardo.fk(q), np.array([leonardo.fk(qk) for qk in q]))


def test_unknown_robot_without_urdf_is_a_clear_error():
    from schemas.errors import InvalidDataset

    with pytest.raises(InvalidDataset, match="unknown robot_type 'r2d2' and no meta/robot.urdf given"):
        RobotModel.load("r2d2")
