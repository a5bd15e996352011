"""Robot models of the project (SPEC.md section 2).

Two built-in models, named by the `robot_type` of a dataset:

- `leonardo`: Leonardo's torso and right arm, thesis Table 3.1, standard Denavit-Hartenberg,
  shipped as the URDF `robots/leonardo.urdf` generated from `LEONARDO_DH` by `leonardo_urdf()`.
- `panda`: the Franka Panda of the `example-robot-data` package, hand frame `panda_hand` as end
  effector, fingers locked at 0.

A dataset may carry its own `meta/robot.urdf`; it then wins (see `pipelines.kinematics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

INCH = 0.0254  # m per inch

ROBOTS_DIR = Path(__file__).parent / "robots"
LEONARDO_URDF = ROBOTS_DIR / "leonardo.urdf"
LEONARDO_EE_FRAME = "right_hand"


@dataclass(frozen=True)
class DHJoint:
    """One revolute joint in standard DH: Rz(theta + theta_offset) Tz(d) Tx(a) Rx(alpha).

    alpha: link twist [rad]; a: link length [m]; theta_offset: joint angle at q = 0 [rad];
    d: link offset [m]; lower, upper: joint limits [rad].
    """

    name: str
    alpha: float
    a: float
    theta_offset: float
    d: float
    lower: float
    upper: float


_PI2 = math.pi / 2
# Thesis Table 3.1 (lengths in inches there, metres here); limits are this project's choice.
LEONARDO_DH: tuple[DHJoint, ...] = (
    DHJoint("torso_rotate", _PI2, 0.0, 0.0, 7.365 * INCH, -1.0, 1.0),
    DHJoint("hip_front_back", -_PI2, 0.0, 0.0, 0.0, -0.5, 0.5),
    DHJoint("hip_side_side", _PI2, -2.83 * INCH, 0.0, 0.0, -0.5, 0.5),
    DHJoint("right_shoulder_rotate", -_PI2, 0.0, 0.0, -1.36 * INCH, -2.5, 2.5),
    DHJoint("right_shoulder_in_out", _PI2, 0.0, 0.0, 0.0, -2.0, 2.0),
    DHJoint("right_upper_arm", _PI2, 0.0, 0.0, -3.99 * INCH, -2.5, 2.5),
    DHJoint("right_elbow", _PI2, 0.0, 0.0, 0.0, -2.4, 2.4),
    DHJoint("right_forearm", -_PI2, 0.0, 0.0, 2.81 * INCH, -2.5, 2.5),
    DHJoint("right_wrist", 0.0, 1.50 * INCH, 0.0, 0.0, -1.5, 1.5),
)

# Rough link masses for the URDF's inertial blocks [kg]; kinematics does not use them.
_LINK_MASS = 0.1  # kg
_VELOCITY_LIMIT = 3.0  # rad/s, Leonardo's actuators (thesis 4.2: "a limited velocity")
_EFFORT_LIMIT = 5.0  # N m


def _origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    fmt = " ".join(f"{v + 0.0:.12g}" for v in xyz), " ".join(f"{v + 0.0:.12g}" for v in rpy)
    return f'<origin xyz="{fmt[0]}" rpy="{fmt[1]}"/>'


def _fixed_part(previous: DHJoint | None, theta_offset: float) -> tuple[tuple, tuple]:
    """URDF origin (xyz [m], rpy [rad]) of Tz(d) Tx(a) Rx(alpha) of `previous`, then Rz(theta_offset)."""
    a, d, alpha = (previous.a, previous.d, previous.alpha) if previous else (0.0, 0.0, 0.0)
    ca, sa, co, so = math.cos(alpha), math.sin(alpha), math.cos(theta_offset), math.sin(theta_offset)
    # R = Rx(alpha) Rz(offset); URDF rpy means R = Rz(yaw) Ry(pitch) Rx(roll).
    r = ((co, -so, 0.0), (ca * so, ca * co, -sa), (sa * so, sa * co, ca))
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    roll = math.atan2(r[2][1], r[2][2])
    yaw = math.atan2(r[1][0], r[0][0])
    return (a, 0.0, d), (roll, pitch, yaw)


def leonardo_urdf(dh: tuple[DHJoint, ...] = LEONARDO_DH) -> str:
    """The URDF text of a serial arm given in standard DH.

    DH joint i rotates about z of frame i-1; the fixed part Tz(d_i) Tx(a_i) Rx(alpha_i) is the
    origin of joint i+1 (URDF: translation, then rotation), and the last one is a fixed joint to
    the end-effector link. A theta offset is folded into the origin before the joint, exact
    because Rz(offset) commutes with the joint's own Rz(q).
    """
    lines = ['<?xml version="1.0"?>', '<robot name="leonardo">']
    inertial = (
        f'<inertial><mass value="{_LINK_MASS}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
    )
    link_names = ["base"] + [f"link_{j.name}" for j in dh] + [LEONARDO_EE_FRAME]
    for name in link_names:
        lines.append(f'  <link name="{name}">{inertial}</link>')
    previous = None
    for i, joint in enumerate(dh):
        xyz, rpy = _fixed_part(previous, joint.theta_offset)
        lines += [
            f'  <joint name="{joint.name}" type="revolute">',
            f'    <parent link="{link_names[i]}"/><child link="{link_names[i + 1]}"/>',
            f"    {_origin(xyz, rpy)}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{joint.lower:.12g}" upper="{joint.upper:.12g}" '
            f'velocity="{_VELOCITY_LIMIT}" effort="{_EFFORT_LIMIT}"/>',
            "  </joint>",
        ]
        previous = joint
    xyz, rpy = _fixed_part(previous, 0.0)
    lines += [
        '  <joint name="right_hand_fixed" type="fixed">',
        f'    <parent link="{link_names[-2]}"/><child link="{LEONARDO_EE_FRAME}"/>',
        f"    {_origin(xyz, rpy)}",
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(lines)


@dataclass(frozen=True)
class RobotSpec:
    """Where a built-in robot model comes from.

    urdf: path of the URDF file; ee_frame: the end-effector frame's name;
    locked_joints: joints held at 0 (grippers), left out of the joint vector.
    """

    robot_type: str
    urdf: Path
    ee_frame: str
    locked_joints: tuple[str, ...] = ()


def panda_urdf_path() -> Path:
    """The Panda URDF shipped inside the example-robot-data wheel (no Python module there)."""
    from importlib.metadata import distribution

    dist = distribution("example-robot-data")
    for f in dist.files or ():
        if str(f).endswith("panda_description/urdf/panda.urdf"):
            return Path(dist.locate_file(f))
    raise FileNotFoundError("example-robot-data is installed but ships no panda_description/urdf/panda.urdf")


def builtin_robot(robot_type: str) -> RobotSpec | None:
    """The built-in model named `robot_type`, or None when there is none."""
    if robot_type == "leonardo":
        return RobotSpec("leonardo", LEONARDO_URDF, LEONARDO_EE_FRAME)
    if robot_type == "panda":
        return RobotSpec("panda", panda_urdf_path(), "panda_hand", ("panda_finger_joint1", "panda_finger_joint2"))
    return None


BUILTIN_ROBOT_TYPES = ("leonardo", "panda")

if __name__ == "__main__":  # regenerate the shipped URDF: python -m schemas.robot_models
    LEONARDO_URDF.write_text(leonardo_urdf())
    print(f"wrote {LEONARDO_URDF}")
