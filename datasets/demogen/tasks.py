"""Scenes (one per robot) and task scripts (button press, slide, swat, ball lift).

A task script is a list of moves. Each move is one true segment: its target is either absolute
(robot base frame: leaving rest and coming back the same way every time) or relative to the
object point O (approach and contact), optionally through an absolute via point that the hand
passes without stopping. Offsets are in metres for Leonardo and multiplied by the scene's
`scale` for bigger robots.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Scene:
    """Where a robot works.

    rest_q: the rest posture [rad]; joint_weights: stiffness of each joint for the teacher's IK
    (large = moved less); object_low, object_high: the box that object points are drawn from
    [m, base frame]; via_out, via_back: absolute via points of leaving and returning to rest
    [m]; scale: multiplies every object-frame offset of a task.
    """

    robot_type: str
    rest_q: tuple[float, ...]
    joint_weights: tuple[float, ...]
    object_low: tuple[float, float, float]
    object_high: tuple[float, float, float]
    via_out: tuple[float, float, float]
    via_back: tuple[float, float, float]
    scale: float


SCENES = {
    "leonardo": Scene(
        robot_type="leonardo",
        rest_q=(0.32, -0.14, 0.27, -0.78, -0.61, -0.62, 0.67, 0.35, -0.13),
        joint_weights=(6.0, 6.0, 6.0, 1.0, 1.0, 1.0, 1.0, 1.5, 2.0),
        object_low=(-0.10, 0.125, 0.075),
        object_high=(-0.02, 0.165, 0.11),
        via_out=(-0.085, 0.11, 0.125),
        via_back=(-0.10, 0.10, 0.11),
        scale=1.0,
    ),
    "panda": Scene(
        robot_type="panda",
        rest_q=(0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        joint_weights=(2.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        object_low=(0.42, -0.18, 0.12),
        object_high=(0.60, 0.18, 0.26),
        via_out=(0.36, 0.0, 0.52),
        via_back=(0.34, 0.0, 0.45),
        scale=3.0,
    ),
}


@dataclass(frozen=True)
class Move:
    """One true segment of a task.

    name: the segment's name; frame: 'object' (target = O + offset * scale) or 'rest' (back to
    the rest position); offset: [m, Leonardo scale]; duration: mean [s]; dwell: the range of the
    still time after it [s]; via: 'out' or 'back' to pass the scene's absolute via point;
    contact: the contact that starts at this move's end ('press', 'grip', 'swat', None) and
    holds until a move with `release` begins; carries: the object moves with the hand.
    """

    name: str
    frame: str
    offset: tuple[float, float, float]
    duration: float
    dwell: tuple[float, float]
    via: str | None = None
    contact: str | None = None
    release: bool = False
    carries: bool = False


@dataclass(frozen=True)
class Task:
    """A task: its moves, the push depth range beyond the button [m] and a LeRobot task string."""

    name: str
    description: str
    moves: tuple[Move, ...]
    push_depth: tuple[float, float] = (0.0, 0.0)


TASKS = {
    "button_press": Task(
        "button_press",
        "press the button",
        (
            Move("reach", "object", (0.0, 0.0, 0.04), 0.95, (0.15, 0.45), via="out"),
            Move("press", "object", (0.0, 0.0, 0.0), 0.45, (0.30, 0.60), contact="press"),
            Move("release", "object", (0.0, 0.0, 0.04), 0.40, (0.12, 0.35), release=True),
            Move("retract", "rest", (0.0, 0.0, 0.0), 0.95, (0.0, 0.0), via="back"),
        ),
        push_depth=(0.012, 0.03),
    ),
    "slide": Task(
        "slide",
        "slide the object",
        (
            Move("reach", "object", (-0.025, 0.0, 0.03), 0.95, (0.15, 0.40), via="out"),
            Move("descend", "object", (0.0, 0.0, 0.0), 0.40, (0.20, 0.45), contact="grip"),
            Move("slide", "object", (0.055, 0.0, 0.0), 0.80, (0.20, 0.45), carries=True),
            Move("retract", "rest", (0.0, 0.0, 0.0), 1.00, (0.0, 0.0), via="back", release=True),
        ),
    ),
    "swat": Task(
        "swat",
        "swat the object",
        (
            Move("reach", "object", (-0.05, -0.02, 0.01), 0.90, (0.25, 0.55), via="out"),
            Move("swat", "object", (0.05, 0.02, -0.01), 0.30, (0.25, 0.50), contact="swat"),
            Move("retract", "rest", (0.0, 0.0, 0.0), 1.00, (0.0, 0.0), via="back"),
        ),
    ),
    "ball_lift": Task(
        "ball_lift",
        "lift the ball",
        (
            Move("reach", "object", (0.0, 0.0, 0.035), 0.95, (0.15, 0.40), via="out"),
            Move("descend", "object", (0.0, 0.0, 0.0), 0.40, (0.25, 0.50), contact="grip"),
            Move("lift", "object", (0.0, 0.0, 0.05), 0.60, (0.30, 0.60), carries=True),
            Move("lower", "object", (0.0, 0.0, 0.0), 0.60, (0.20, 0.45), carries=True),
            Move("retract", "rest", (0.0, 0.0, 0.0), 1.00, (0.0, 0.0), via="back", release=True),
        ),
    ),
}
