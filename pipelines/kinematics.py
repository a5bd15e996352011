"""Kinematics through Pinocchio. The only module that knows which robot it runs on.

`RobotModel.load(robot_type, urdf=None)` gives a model; a dataset's own `meta/robot.urdf` wins
over the built-in one. Everything is vectorised over a trajectory: `q` is (T, n_joints) [rad],
positions are (T, 3) [m] in the robot base frame, Jacobians (T, 3, n_joints) [m/rad].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from schemas.errors import InvalidDataset, Problem
from schemas.robot_models import builtin_robot

# Frames tried, in order, as end effector of a URDF that does not name one.
_EE_FRAME_GUESSES = ("ee", "end_effector", "tool0", "hand", "right_hand", "panda_hand", "tcp")


@dataclass
class RobotModel:
    """A fixed-base serial robot: Pinocchio model, end-effector frame, joint names and limits.

    joint_names: actuated joints in joint-vector order; lower, upper: limits [rad];
    ee_frame: the end-effector frame's name; source: the URDF it was built from.
    """

    model: pin.Model
    ee_frame: str
    source: Path
    robot_type: str

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.ee_frame_id = self.model.getFrameId(self.ee_frame)
        if self.ee_frame_id >= self.model.nframes:
            raise InvalidDataset(Problem(str(self.source), f"the URDF has no frame named '{self.ee_frame}'"))
        if self.model.nq != self.model.nv:
            raise InvalidDataset(
                Problem(str(self.source), "only revolute and prismatic joints are supported (nq != nv)")
            )
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def n_joints(self) -> int:
        return self.model.nq

    @classmethod
    def load(cls, robot_type: str, urdf: Path | None = None, ee_frame: str | None = None) -> "RobotModel":
        """The model of `robot_type`, or the one in `urdf` when given (a dataset's own URDF wins)."""
        spec = builtin_robot(robot_type)
        locked: tuple[str, ...] = ()
        if urdf is None:
            if spec is None:
                raise InvalidDataset(
                    Problem("robot_type", f"unknown robot_type '{robot_type}' and no meta/robot.urdf given")
                )
            urdf, locked = spec.urdf, spec.locked_joints
            ee_frame = ee_frame or spec.ee_frame
        urdf = Path(urdf)
        try:
            full = pin.buildModelFromUrdf(str(urdf))
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError on a bad file
            raise InvalidDataset(Problem(str(urdf), f"cannot be read as a URDF ({exc})")) from None
        if locked:
            ids = [full.getJointId(name) for name in locked]
            full = pin.buildReducedModel(full, ids, pin.neutral(full))
        if ee_frame is None:
            ee_frame = _guess_ee_frame(full, urdf)
        return cls(model=full, ee_frame=ee_frame, source=urdf, robot_type=robot_type)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """End-effector positions (T, 3) [m] for joint vectors q (T, n) [rad] (or (n,) -> (3,))."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        qs = np.atleast_2d(q)
        out = np.empty((len(qs), 3))
        model, data, fid = self.model, self.data, self.ee_frame_id
        for k, qk in enumerate(qs):
            pin.forwardKinematics(model, data, qk)
            out[k] = pin.updateFramePlacement(model, data, fid).translation
        return out[0] if single else out

    def jacobians(self, q: np.ndarray) -> np.ndarray:
        """Translational Jacobians (T, 3, n) [m/rad] of the end effector, in the base-frame axes."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        qs = np.atleast_2d(q)
        out = np.empty((len(qs), 3, self.n_joints))
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k, qk in enumerate(qs):
            out[k] = pin.computeFrameJacobian(self.model, self.data, qk, self.ee_frame_id, ref)[:3]
        return out[0] if single else out

    def fk_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) [m] and translational Jacobian (3, n) [m/rad] at one joint vector."""
        J = pin.computeFrameJacobian(
            self.model, self.data, np.asarray(q, float), self.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3]
        pin.updateFramePlacement(self.model, self.data, self.ee_frame_id)
        return self.data.oMf[self.ee_frame_id].translation.copy(), J

    def clip(self, q: np.ndarray) -> np.ndarray:
        """q held inside the joint limits."""
        return np.clip(q, self.lower, self.upper)

    def parent_joint(self, joint: str) -> str | None:
        """The joint `joint` hangs from, None when it hangs from the base."""
        parent = self.model.parents[self.model.getJointId(joint)]
        return None if parent == 0 else self.model.names[parent]

    def placement_rotation(self, joint: str) -> np.ndarray:
        """(3, 3): the joint's frame in its parent joint's frame (or the base's), at zero angle."""
        return self.model.jointPlacements[self.model.getJointId(joint)].rotation.copy()

    def revolute_axis(self, joint: str) -> np.ndarray | None:
        """The joint's unit rotation axis (3,) in its own frame; None unless it is revolute."""
        jmodel = self.model.joints[self.model.getJointId(joint)]
        jdata = jmodel.createData()
        jmodel.calc(jdata, np.zeros(jmodel.nq))
        S = np.asarray(jdata.S).reshape(6, -1)  # motion subspace: linear, angular
        if S.shape[1] != 1 or np.linalg.norm(S[:3, 0]) > 1e-12 or np.linalg.norm(S[3:, 0]) < 1e-12:
            return None
        return S[3:, 0] / np.linalg.norm(S[3:, 0])

    def joint_origins(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Each joint frame's origin (3,) [m] in the base frame at one joint vector q (n,)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return {name: self.data.oMi[self.model.getJointId(name)].translation.copy() for name in self.joint_names}


def _guess_ee_frame(model: pin.Model, urdf: Path) -> str:
    names = [f.name for f in model.frames]
    for guess in _EE_FRAME_GUESSES:
        if guess in names:
            return guess
    # the last body frame of the chain
    bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if not bodies:
        raise InvalidDataset(Problem(str(urdf), "the URDF has no link to use as end effector"))
    return bodies[-1]
