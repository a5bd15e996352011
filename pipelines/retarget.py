"""Retargeting: motion-capture segment orientations -> robot joint angles (thesis 2.6.1).

The thesis turns the Gypsy suit's Euler angles into Leonardo's actuator angles in four steps,
done here for any serial robot Pinocchio loads:

1. Euler angles -> rotation matrices (`pipelines.rotations`; the BVH reader does this).
2. Each driving segment's rotation relative to its parent segment, R_rel = G_parent^T G_child
   from the segments' global orientations G. Segments the robot has no actuator for (the
   suit's collar, extra spine links) lie between two driving segments and so are folded into
   the child's rotation: for the shoulder, R_rel = L_collar L_arm with L the local rotations.
   The thesis writes this fold as R_shoulder = R_Gypsy,shoulder R_Gypsy,-collar without saying
   which way its collar matrix turns; what the fold must achieve, and what the tests check, is
   that the robot's shoulder reproduces the upper arm's orientation relative to the chest
   whatever the collar does.
3. R_rel expressed in the robot's frames: R_robot = A_parent^T R_rel A_child, where A_s is the
   constant orientation of the robot frame of segment s in the suit segment's frame. A of the
   root comes from the mapping file (`base_axes`); every other A follows from the calibration
   pose: the suit's rest pose (every channel zero) is the robot pose `rest` (zeros unless the
   mapping says otherwise), the thesis's "zero pose" calibration of section 2.3.
4. R_robot decomposed into the group's actuator axes, in order, read from the robot model:
   joint j of the group turns about w_j = (P_1 ... P_j) a_j, its axis a_j carried to the
   group's parent frame by the joint placements P, so R_robot = R_w1(q_1) ... R_wk(q_k) C with
   C = P_1 ... P_k. One to three axes have closed forms (`rotations.decompose`), the thesis's
   shoulder being three; where the rotation is not reachable (a human wrist has more freedom
   than Leonardo's one wrist joint) a least-squares fit gives the nearest reachable one and the
   residual angle is reported per frame.

A mapping file (TOML) names, per group of joints, the suit segment that drives it. Segment
names are lists of alternatives (the first present in the recording is used) so one file
serves the common BVH naming schemes. See `schemas/robots/leonardo.mocap.toml`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipelines.kinematics import RobotModel
from pipelines.rotations import chain_rotation, decompose
from schemas.errors import InvalidInput, Problem, read_text

MAPPINGS_DIR = Path(__file__).resolve().parents[1] / "schemas" / "robots"
_AXIS_WORDS = {"X": 0, "Y": 1, "Z": 2}


def default_mapping(robot_type: str) -> Path:
    """The shipped mapping file of a built-in robot."""
    return MAPPINGS_DIR / f"{robot_type}.mocap.toml"


@dataclass(frozen=True)
class GroupSpec:
    """One group of the mapping file: the segment names it accepts and the joints it drives."""

    segments: tuple[str, ...]
    joints: tuple[str, ...]


@dataclass(frozen=True)
class Mapping:
    """A mapping file: which suit segment drives which group of robot joints.

    robot: robot_type; base_segments: names accepted for the root segment (the robot base);
    base_axes: (3, 3), column i is the robot base's axis i in the root segment's frame;
    groups: in chain order from the base; rest: joint -> angle [rad] of the robot pose that
    matches the suit's rest pose (joints not named: 0); source: the file.
    """

    robot: str
    base_segments: tuple[str, ...]
    base_axes: np.ndarray
    groups: tuple[GroupSpec, ...]
    rest: dict[str, float]
    source: Path
    text: str = field(repr=False, default="")

    @classmethod
    def load(cls, path: Path) -> "Mapping":
        path = Path(path)
        text = read_text(path)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InvalidInput(Problem(str(path), f"is not valid TOML ({exc})")) from None

        def bad(message: str, key: str | None = None) -> InvalidInput:
            return InvalidInput(Problem(_where(path, text, key), message))

        for key in ("robot", "base_segment", "base_axes", "group"):
            if key not in raw:
                raise bad(f"has no '{key}' entry (see schemas/robots/leonardo.mocap.toml)")
        groups = []
        for k, g in enumerate(raw["group"]):
            if not isinstance(g, dict) or "segment" not in g or "joints" not in g:
                raise bad(f"group {k + 1} needs 'segment' and 'joints'", "[[group]]")
            joints = tuple(g["joints"])
            if not joints or not all(isinstance(j, str) for j in joints):
                raise bad(f"group {k + 1}: 'joints' must be a non-empty list of joint names", "joints")
            groups.append(GroupSpec(_names(g["segment"]), joints))
        rest = raw.get("rest", {})
        if not isinstance(rest, dict) or not all(isinstance(v, (int, float)) for v in rest.values()):
            raise bad("'rest' must map joint names to angles in radians", "rest")
        return cls(
            robot=str(raw["robot"]),
            base_segments=_names(raw["base_segment"]),
            base_axes=_axes_matrix(raw["base_axes"], lambda m: bad(m, "base_axes")),
            groups=tuple(groups),
            rest={str(k): float(v) for k, v in rest.items()},
            source=path,
            text=text,
        )

    def where(self, key: str) -> str:
        """'file:line' of the first line that mentions `key` (for messages)."""
        return _where(self.source, self.text, key)


def _names(value) -> tuple[str, ...]:
    return (value,) if isinstance(value, str) else tuple(str(v) for v in value)


def _where(path: Path, text: str, key: str | None) -> str:
    if key:
        for n, line in enumerate(text.splitlines(), start=1):
            if key in line:
                return f"{path}:{n}"
    return str(path)


def _axes_matrix(words, bad) -> np.ndarray:
    """base_axes = ["-Z", "-X", "Y"] -> the rotation whose columns are those suit axes."""
    if not isinstance(words, list) or len(words) != 3:
        raise bad("base_axes must list three signed axes, e.g. [\"-Z\", \"-X\", \"Y\"]")
    A = np.zeros((3, 3))
    for i, w in enumerate(words):
        w = str(w).strip().upper()
        sign = -1.0 if w.startswith("-") else 1.0
        axis = w.lstrip("+-")
        if axis not in _AXIS_WORDS:
            raise bad(f"base_axes entry {words[i]!r} is not one of X, Y, Z, -X, -Y, -Z")
        A[_AXIS_WORDS[axis], i] = sign
    if abs(np.linalg.det(A) - 1.0) > 1e-9:
        raise bad(f"base_axes {words} do not form a right-handed frame (determinant {np.linalg.det(A):+.0f})")
    return A


@dataclass(frozen=True)
class JointGroup:
    """Consecutive robot joints driven by one suit segment, with their axes read from the model.

    indices: positions in the robot's joint vector; axes: w_j in the group's parent frame at
    zero angles; fixed: C = P_1 ... P_k; so the group's rotation is chain(axes, q) @ fixed.
    """

    segment: str
    joints: tuple[str, ...]
    indices: tuple[int, ...]
    axes: tuple[np.ndarray, ...]
    fixed: np.ndarray

    def rotation(self, q: np.ndarray) -> np.ndarray:
        """(T, 3, 3): the rotation from the group's parent frame to its last joint's frame."""
        return chain_rotation(list(self.axes), q) @ self.fixed

    def angles(
        self, R: np.ndarray, start: np.ndarray, limits: tuple[np.ndarray, np.ndarray] | None = None, max_step: float = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (T, k) reproducing R (T, 3, 3) as nearly as the axes (and the joint
        limits) allow, and the residual rotation angle (T,) [rad]."""
        return decompose(R @ self.fixed.T, list(self.axes), start=start, limits=limits, max_step=max_step)


def joint_groups(robot: RobotModel, mapping: Mapping, segment_of: dict[int, str]) -> list[JointGroup]:
    """The mapping's groups bound to the robot model; `segment_of[g]` is group g's segment."""
    names = robot.joint_names
    covered: list[str] = []
    out = []
    previous: str | None = None  # the base
    for g, spec in enumerate(mapping.groups):
        axes, fixed = [], np.eye(3)
        for j in spec.joints:
            if j not in names:
                raise InvalidInput(Problem(mapping.where(j), f"joint '{j}' is not a joint of the {robot.robot_type!r} model {names}"))
            if robot.parent_joint(j) != previous:
                raise InvalidInput(
                    Problem(
                        mapping.where(j),
                        f"joint '{j}' does not follow '{previous or 'the base'}' in the robot's chain; "
                        "list the groups, and the joints inside each, from the base outwards",
                    )
                )
            axis = robot.revolute_axis(j)
            if axis is None:
                raise InvalidInput(Problem(mapping.where(j), f"joint '{j}' is not a revolute joint; only rotations can be retargeted"))
            fixed = fixed @ robot.placement_rotation(j)
            axes.append(fixed @ axis)
            previous = j
        covered += spec.joints
        out.append(JointGroup(segment_of[g], spec.joints, tuple(names.index(j) for j in spec.joints), tuple(axes), fixed.copy()))
    missing = [j for j in names if j not in covered]
    if missing:
        raise InvalidInput(Problem(str(mapping.source), f"joints {missing} belong to no group; every joint needs one"))
    return out


@dataclass
class Retargeting:
    """A mapping bound to a robot and to a recording's segment names, with its calibration.

    alignment[s]: A_s (3, 3), the robot frame of segment s in the suit segment's frame.
    parents[g]: the segment group g's rotation is measured against (the base for g = 0).
    """

    robot: RobotModel
    mapping: Mapping
    base: str
    groups: list[JointGroup]
    rest_q: np.ndarray
    alignment: dict[str, np.ndarray]

    @property
    def parents(self) -> list[str]:
        return [self.base] + [g.segment for g in self.groups[:-1]]

    @property
    def segments(self) -> list[str]:
        return [self.base] + [g.segment for g in self.groups]


def bind(robot: RobotModel, mapping: Mapping, available: list[str], source: str, rest_globals: dict[str, np.ndarray] | None = None) -> Retargeting:
    """Resolve the mapping's segment names against a recording's (`available`) and calibrate.

    rest_globals: each segment's global orientation (3, 3) in the suit's rest pose; None: the
    identity for all (a BVH file's rest pose, every channel zero).
    """
    if mapping.robot != robot.robot_type:
        raise InvalidInput(Problem(mapping.where("robot"), f"is a mapping for robot '{mapping.robot}', not '{robot.robot_type}'"))

    def resolve(options: tuple[str, ...], what: str) -> str:
        for name in options:
            if name in available:
                return name
        shown = ", ".join(available[:40]) + (" ..." if len(available) > 40 else "")
        raise InvalidInput(
            Problem(mapping.where(options[0]), f"{what}: none of the segments {list(options)} is in {source} (it has: {shown})")
        )

    base = resolve(mapping.base_segments, "base_segment")
    segment_of = {g: resolve(spec.segments, f"group {list(spec.joints)}") for g, spec in enumerate(mapping.groups)}
    groups = joint_groups(robot, mapping, segment_of)
    unknown = [j for j in mapping.rest if j not in robot.joint_names]
    if unknown:
        raise InvalidInput(Problem(mapping.where("rest"), f"rest names joints {unknown} the robot does not have"))
    rest_q = np.array([mapping.rest.get(j, 0.0) for j in robot.joint_names])
    identity = np.eye(3)
    G = rest_globals or {}
    alignment = {base: mapping.base_axes}
    parent = base
    for g in groups:
        R_suit0 = G.get(parent, identity).T @ G.get(g.segment, identity)
        R_robot0 = g.rotation(rest_q[list(g.indices)][None])[0]
        alignment[g.segment] = R_suit0.T @ alignment[parent] @ R_robot0
        parent = g.segment
    return Retargeting(robot, mapping, base, groups, rest_q, alignment)


@dataclass
class Retargeted:
    """Joint angles (T, n) [rad] and, per group (joint names joined by '+'), the residual
    rotation (T,) [rad] the robot could not reproduce."""

    q: np.ndarray
    residual: dict[str, np.ndarray]


MAX_JOINT_SPEED = 10.0  # rad/s: faster than an arm joint moves; near a singularity it means noise


def retarget(rt: Retargeting, globals_: dict[str, np.ndarray], frame_time: float, limits: bool = True) -> Retargeted:
    """Robot joint angles from the segments' global orientations (each (T, 3, 3)) sampled every
    `frame_time` [s], inside the robot's joint limits unless `limits` is False. Near a
    singularity, a joint faster than MAX_JOINT_SPEED is taken for amplified noise and damped
    (`rotations.decompose`)."""
    T = len(globals_[rt.base])
    q = np.tile(rt.rest_q, (T, 1))
    residual = {}
    for parent, g in zip(rt.parents, rt.groups):
        R_rel = np.einsum("tji,tjk->tik", globals_[parent], globals_[g.segment])
        R_robot = rt.alignment[parent].T @ R_rel @ rt.alignment[g.segment]
        idx = list(g.indices)
        q_g, r = g.angles(
            R_robot,
            start=rt.rest_q[idx],
            limits=(rt.robot.lower[idx], rt.robot.upper[idx]) if limits else None,
            max_step=MAX_JOINT_SPEED * frame_time,
        )
        q[:, list(g.indices)] = q_g
        residual["+".join(g.joints)] = r
    return Retargeted(q, residual)


def segment_globals(rt: Retargeting, q: np.ndarray, base: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The inverse of `retarget`: the driving segments' global orientations (T, 3, 3) that the
    robot pose q (T, n) stands for, the base segment turned by `base` (T, 3, 3; default none)."""
    q = np.atleast_2d(q)
    T = len(q)
    out = {rt.base: np.broadcast_to(np.eye(3), (T, 3, 3)).copy() if base is None else np.asarray(base, float)}
    for parent, g in zip(rt.parents, rt.groups):
        R_rel = rt.alignment[parent] @ g.rotation(q[:, list(g.indices)]) @ rt.alignment[g.segment].T
        out[g.segment] = out[parent] @ R_rel
    return out
