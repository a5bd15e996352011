"""Inverse kinematics along a path (pipelines/ik.py, SPEC section 7 step 6) and the thesis's skew."""

from __future__ import annotations

import numpy as np
import pytest

from demogen.generate import SCENES, teacher_motion
from pipelines import ik
from pipelines.ik import IKParams, skew, solve_frame, solve_path
from pipelines.kinematics import RobotModel
from schemas.errors import InvalidParameter

SOLVERS = ("dls", "pink")


@pytest.fixture(scope="module")
def leonardo() -> RobotModel:
    return RobotModel.load("leonardo")


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.load("panda")


def smoothstep(T: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, T)
    return s * s * (3 - 2 * s)


def leonardo_path(robot: RobotModel, T: int) -> np.ndarray:
    """The teacher's button press on Leonardo, resampled to T frames (T, 9) [rad]."""
    scene = SCENES["leonardo"]
    demo = teacher_motion("button_press", "leonardo", (np.array(scene.object_low) + scene.object_high) / 2, robot)
    t = np.linspace(demo.t[0], demo.t[-1], T)
    return np.stack([np.interp(t, demo.t, demo.state[:, j]) for j in range(robot.n_joints)], axis=1)


def panda_path(robot: RobotModel, T: int) -> np.ndarray:
    """A smooth sweep well inside Panda's limits (T, 7) [rad]."""
    mid = (robot.lower + robot.upper) / 2
    span = (robot.upper - robot.lower) / 2
    phase = np.linspace(0, 2.5, T)[:, None]
    return mid + 0.25 * span * np.sin(phase + np.arange(robot.n_joints))


def path_case(robot: RobotModel, T: int, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """q_ref and targets: FK(q_ref) blended toward an offset of |shift| m (the blend correction)."""
    q_ref = leonardo_path(robot, T) if robot.robot_type == "leonardo" else panda_path(robot, T)
    direction = np.array([1.0, -0.6, 0.8]) / np.linalg.norm([1.0, -0.6, 0.8])
    return q_ref, robot.fk(q_ref) + smoothstep(T)[:, None] * shift * direction


def max_step(q: np.ndarray) -> float:
    return float(np.abs(np.diff(q, axis=0)).max())


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", ["leonardo", "panda"])
def test_reachable_targets_are_solved_to_tolerance_on_every_frame(request, name, solver):
    robot = request.getfixturevalue(name)
    q_ref, targets = path_case(robot, 300, 0.03)
    params = IKParams(solver=solver)
    res = solve_path(robot, targets, q_ref, params)
    assert res.q.shape == q_ref.shape and res.iterations.shape == (300,)
    np.testing.assert_allclose(res.residual, np.linalg.norm(robot.fk(res.q) - targets, axis=1), atol=1e-12)
    assert res.residual.max() <= params.tolerance
    assert res.reachable.all() and res.all_reachable
    assert res.seconds > 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_joint_limits_are_respected_exactly_while_the_target_is_still_reached(leonardo, solver):
    # the reference sits on the limits of joints 0 and 3, and the correction pushes the hand
    # further that way: those joints stay clamped and the other joints make up for them
    q_ref, _ = path_case(leonardo, 200, 0.0)
    q_ref[:, 0] = leonardo.upper[0]
    q_ref[:, 3] = leonardo.lower[3]
    q_ref = leonardo.clip(q_ref)
    base = leonardo.fk(q_ref)
    x_push = leonardo.fk(np.where(np.arange(9) == 0, leonardo.upper + 0.3, q_ref[0])[None])[0] - base[0]
    targets = base + smoothstep(200)[:, None] * 0.5 * x_push
    res = solve_path(leonardo, targets, q_ref, IKParams(solver=solver))
    assert np.all(res.q >= leonardo.lower) and np.all(res.q <= leonardo.upper)
    assert np.any(res.q[:, 0] == leonardo.upper[0])  # the limit is active, not avoided by luck
    assert res.residual.max() <= 1e-4


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", ["leonardo", "panda"])
def test_targets_on_the_reference_path_give_the_reference_back(request, name, solver):
    robot = request.getfixturevalue(name)
    q_ref, _ = path_case(robot, 200, 0.0)
    res = solve_path(robot, robot.fk(q_ref), q_ref, IKParams(solver=solver))
    np.testing.assert_allclose(res.q, q_ref, atol=1e-6)
    assert res.residual.max() < 1e-9


@pytest.mark.parametrize("name", ["leonardo", "panda"])
def test_a_smooth_target_path_gives_a_smooth_joint_path(request, name):
    """Bound: max_k |q[k+1] - q[k]|_inf <= 3 * max_k |q_ref[k+1] - q_ref[k]|_inf + 2e-3 rad.

    Here with a 4 cm correction blended in over 1000 frames (the measured ratio is about 1 on
    Leonardo and 1.7 on Panda); a jump between solution branches would break it by far.
    """
    robot = request.getfixturevalue(name)
    q_ref, targets = path_case(robot, 1000, 0.04)
    res = solve_path(robot, targets, q_ref)
    assert res.residual.max() <= 1e-4
    assert max_step(res.q) <= 3 * max_step(q_ref) + 2e-3


@pytest.mark.parametrize("solver", SOLVERS)
def test_an_unreachable_target_is_flagged_and_the_other_frames_stay_solved(leonardo, solver):
    q_ref, targets = path_case(leonardo, 200, 0.02)
    far = slice(80, 85)
    targets[far] = targets[far] + [3.0, 0.0, 0.0]  # 3 m: Leonardo's arm is about 0.3 m long
    params = IKParams(solver=solver)
    res = solve_path(leonardo, targets, q_ref, params)
    flagged = np.zeros(200, bool)
    flagged[far] = True
    assert np.array_equal(~res.reachable, flagged)
    assert res.residual[far].min() > 2.0
    assert res.residual[~flagged].max() <= params.tolerance
    assert np.all(res.q >= leonardo.lower) and np.all(res.q <= leonardo.upper)


@pytest.mark.parametrize("solver", SOLVERS)
def test_the_residual_decreases_monotonically_over_the_iterations_of_one_frame(leonardo, solver):
    q_ref, _ = path_case(leonardo, 50, 0.0)
    q0 = q_ref[25]
    target = leonardo.fk(q0) + [0.03, -0.02, 0.025]
    trace: list[float] = []
    q, r, iterations = solve_frame(leonardo, target, q0, q0, IKParams(solver=solver), trace)
    assert len(trace) >= 3 and iterations >= 2
    if solver == "dls":  # every accepted step lowers the residual (a step that would not is halved)
        assert all(b <= a for a, b in zip(trace, trace[1:])), trace
    else:  # pink's posture is a soft cost: once within tolerance it may trade a few um back
        above = [x for x in trace if x > 1e-4]
        assert all(b < a for a, b in zip(trace[: len(above) + 1], trace[1 : len(above) + 1])), trace
        assert max(trace[len(above) :]) <= 1e-4
    assert trace[-1] == r <= 1e-4
    assert np.linalg.norm(leonardo.fk(q) - target) == pytest.approx(r, abs=1e-12)


def test_dls_and_pink_find_the_same_joint_path(leonardo):
    q_ref, targets = path_case(leonardo, 200, 0.03)
    a = solve_path(leonardo, targets, q_ref, IKParams(solver="dls"))
    b = solve_path(leonardo, targets, q_ref, IKParams(solver="pink"))
    assert np.abs(a.q - b.q).max() < 5e-3


def test_the_solution_is_the_joint_vector_nearest_the_reference(leonardo):
    # one frame, converged tightly: moving along the constraint manifold only adds distance
    q_ref, _ = path_case(leonardo, 50, 0.0)
    qr = q_ref[30]
    target = leonardo.fk(qr) + [0.02, 0.01, -0.015]
    tight = IKParams(tolerance=1e-10, posture_tolerance=1e-10)
    q, r, _ = solve_frame(leonardo, target, qr, params=tight)
    assert r <= 1e-10
    rng = np.random.default_rng(1)
    for _ in range(20):  # other solutions: start elsewhere, solve with a pull toward a random posture
        other, r2, _ = solve_frame(leonardo, target, qr + rng.normal(0, 0.3, 9), params=tight)
        assert r2 <= 1e-8
        assert np.linalg.norm(q - qr) <= np.linalg.norm(other - qr) + 1e-9


def test_the_compiled_step_equals_the_python_step(leonardo):
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(leonardo.lower, leonardo.upper)
        x, J = leonardo.fk_and_jacobian(q)
        e, d = rng.normal(0, 0.05, 3), rng.normal(0, 0.5, 9)
        args = (J, e, d, q, leonardo.lower, leonardo.upper, 1e-6, 1e-12, 1.0, ik.MAX_STEP)
        np.testing.assert_allclose(ik._step(*args), ik._step_kernel(*args), atol=1e-12)


def test_skew_reaches_the_target_at_the_contact_frame_and_leaves_upsilon_zero_frames_alone(leonardo):
    q_rbf, _ = path_case(leonardo, 300, 0.0)
    upsilon = np.clip((np.arange(300) - 100) / 150, 0, 1)
    frame = 280
    target = leonardo.fk(q_rbf[frame]) + [0.02, -0.015, 0.01]
    q, residual = skew(leonardo, q_rbf, upsilon, target, frame)
    assert residual <= 1e-4
    assert np.linalg.norm(leonardo.fk(q[frame]) - target) == pytest.approx(residual, abs=1e-12)
    assert np.array_equal(q[upsilon == 0], q_rbf[upsilon == 0])
    # in between, each joint is moved by upsilon times the one correction
    delta = q[frame] - q_rbf[frame]
    np.testing.assert_allclose(q[150] - q_rbf[150], upsilon[150] * delta, atol=1e-12)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("damping", -1, "the 'damping' parameter of ik must be a float in (0, inf) m/rad. Got -1 instead."),
        ("tolerance", 0.0, "the 'tolerance' parameter of ik must be a float in (0, inf) m. Got 0.0 instead."),
        ("unreachable", float("nan"), "the 'unreachable' parameter of ik must be a float in (0, inf) m. Got nan instead."),
        ("max_iterations", 0, "the 'max_iterations' parameter of ik must be an int >= 1. Got 0 instead."),
        ("posture_weight", 1.5, "the 'posture_weight' parameter of ik must be a float in (0, 1]. Got 1.5 instead."),
        ("solver", "ccd", "the 'solver' parameter of ik must be one of ['dls', 'pink']. Got 'ccd' instead."),
    ],
)
def test_bad_parameters_are_refused_with_their_message(field, value, message):
    with pytest.raises(InvalidParameter) as err:
        IKParams(**{field: value})
    assert str(err.value).endswith(message)


def test_unreachable_below_tolerance_is_refused():
    with pytest.raises(InvalidParameter, match="'unreachable' parameter of ik must be >= tolerance"):
        IKParams(tolerance=1e-3, unreachable=1e-4)


def test_bad_shapes_are_refused(leonardo):
    q_ref = np.zeros((10, 9))
    with pytest.raises(InvalidParameter, match=r"'targets' argument of ik must be a \(T, 3\) array"):
        solve_path(leonardo, np.zeros((10, 2)), q_ref)
    with pytest.raises(InvalidParameter, match=r"'q_ref' argument of ik must be a \(10, 9\) array"):
        solve_path(leonardo, np.zeros((10, 3)), np.zeros((9, 9)))
    with pytest.raises(InvalidParameter, match="'frame' argument of skew"):
        skew(leonardo, q_ref, np.zeros(10), np.zeros(3), 10)
    with pytest.raises(InvalidParameter, match="'upsilon' argument of skew"):
        skew(leonardo, q_ref, np.full(10, 2.0), np.zeros(3), 3)
