"""Demos of a task: timing, the teacher's path, the suit, the robot, tactile and vision.

`generate_demo` makes one demo from a seed; `teacher_motion` is the same teacher without noise,
hesitation or timing variability, for any object point (for scoring plans); `generate_dataset`
writes a LeRobot dataset and its `meta/ground_truth.parquet`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from demogen.motion import Segment, Submovement, inverse_kinematics_path, path, speed
from demogen.sensors import (
    TACTILE_MAX,
    follow,
    jittered_times,
    quantize,
    sample_and_hold,
    tremor,
)
from demogen.tasks import SCENES, TASKS, Move, Scene, Task
from pipelines.kinematics import RobotModel
from schemas.dataset import ACTION, ENVIRONMENT_STATE, GROUND_TRUTH, STATE, TACTILE
from schemas.dataset_io import DemoArrays, write_dataset

FPS = 120  # Hz, the suit's rate (thesis 2.2)


@dataclass(frozen=True)
class Sensing:
    """Parameters of the suit, the robot and the sensors (thesis chapter 2).

    Each field's unit is in its name's comment.
    """

    lag: float = 0.03  # s, time constant of the joints following the suit
    velocity_limit: float = 3.0  # rad/s, per joint
    suit_noise: float = 0.0015  # rad, low-pass tremor of the suit's angles
    tactile_rate: float = 60.0  # Hz
    tactile_baseline: float = 14.0  # counts, unloaded FSR
    tactile_noise: float = 2.5  # counts
    press_stiffness: float = 0.012  # m of command below the button for 63 % of full scale
    grip_level: float = 620.0  # counts while gripping or sliding
    vision_rate: float = 10.0  # Hz
    vision_noise: float = 0.005  # m, std; clipped at 0.5 in per axis
    vision_noise_max: float = 0.0127  # m (0.5 in)
    button_radius: float = 0.03  # m (x scene scale), footprint where the button stops the hand


@dataclass(frozen=True)
class Variability:
    """The teacher's variability between demos.

    duration_sigma: log-normal sigma of each segment's duration; rest: range of the still time
    before the first and after the last segment [s]; hesitation_probability: the chance that a
    demo holds a hesitation (a speed dip inside a segment, Fig 5-1); wavering_probability: the
    chance of an unsure contact that makes the tactile signal waver (Fig 4-4).
    """

    duration_sigma: float = 0.12
    rest: tuple[float, float] = (0.35, 0.8)
    hesitation_probability: float = 0.35
    wavering_probability: float = 0.35


@dataclass
class Demo:
    """One generated demo: its features at FPS and its ground truth."""

    t: np.ndarray  # (T,) s
    q_cmd: np.ndarray  # (T, n) rad, the teacher's intended joints (noiseless)
    action: np.ndarray  # (T, n) rad, the suit's output (quantised)
    state: np.ndarray  # (T, n) rad, the robot's measured joints (quantised)
    tactile: np.ndarray  # (T, 1) counts
    environment_state: np.ndarray  # (T, 3) m
    object_true: np.ndarray  # (T, 3) m, where the object really is
    segments: list[Segment]
    object_point: np.ndarray  # (3,) m
    hesitation: str | None
    wavering: bool
    teacher_speed: np.ndarray  # (T,) m/s


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about the base frame's z axis by `yaw` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_quaternion(yaw: float) -> np.ndarray:
    """The unit quaternion (qx, qy, qz, qw) of `yaw_matrix(yaw)`."""
    return np.array([0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw)])


def _targets(task: Task, scene: Scene, O: np.ndarray, rest_x: np.ndarray, push: float, yaw: float = 0.0) -> list[np.ndarray]:
    out = []
    for move in task.moves:
        if move.frame == "rest":
            out.append(rest_x.copy())
        else:
            target = O + scene.scale * (yaw_matrix(yaw) @ np.asarray(move.offset))
            if move.contact == "press":
                target = target - np.array([0.0, 0.0, push * scene.scale])
            out.append(target)
    return out


def _segment(move: Move, start_x: np.ndarray, target: np.ndarray, t0: float, duration: float, via: np.ndarray | None, hesitate: bool) -> Segment:
    """A segment as submovements; a hesitation delays the second one so the speed dips."""
    second_start = 0.52 if hesitate else 0.40
    if via is not None:
        subs = [
            Submovement(t0, 0.55 * duration, via - start_x),
            Submovement(t0 + second_start * duration, 0.60 * duration, target - via),
        ]
    elif hesitate:
        middle = start_x + 0.6 * (target - start_x)
        subs = [
            Submovement(t0, 0.55 * duration, middle - start_x),
            Submovement(t0 + 0.50 * duration, 0.55 * duration, target - middle),
        ]
    else:
        subs = [Submovement(t0, duration, target - start_x)]
    return Segment(move.name, subs, move.contact)


def plan_segments(
    task: Task,
    scene: Scene,
    O: np.ndarray,
    rest_x: np.ndarray,
    rng: np.random.Generator | None,
    variability: Variability,
    yaw: float = 0.0,
) -> tuple[list[Segment], float, str | None]:
    """The teacher's segments for object point O, and the demo's total duration [s].

    rng None gives the nominal teacher: mean durations and dwells, no hesitation.
    """
    nominal = rng is None
    push = float(np.mean(task.push_depth)) if nominal else float(rng.uniform(*task.push_depth))
    rest_before = float(np.mean(variability.rest)) if nominal else float(rng.uniform(*variability.rest))
    hesitate_in = None
    if not nominal and rng.random() < variability.hesitation_probability:
        candidates = [m.name for m in task.moves if m.via is not None or m.duration >= 0.6]
        hesitate_in = candidates[int(rng.integers(len(candidates)))]
    targets = _targets(task, scene, O, rest_x, push, yaw)
    segments, x, t = [], rest_x.copy(), rest_before
    for move, target in zip(task.moves, targets):
        duration = move.duration if nominal else move.duration * float(np.exp(rng.normal(0.0, variability.duration_sigma)))
        via = {"out": np.asarray(scene.via_out), "back": np.asarray(scene.via_back)}.get(move.via)
        seg = _segment(move, x, target, t, duration, via, hesitate=(move.name == hesitate_in))
        segments.append(seg)
        dwell = float(np.mean(move.dwell)) if nominal else float(rng.uniform(*move.dwell))
        x, t = target, seg.end + dwell
    rest_after = float(np.mean(variability.rest)) if nominal else float(rng.uniform(*variability.rest))
    return segments, t + rest_after, hesitate_in


def _contact_intervals(task: Task, segments: list[Segment], lag: float) -> list[tuple[str, float, float]]:
    """(kind, start, end) [s] of each contact, from the teacher's timing plus the robot's lag."""
    out = []
    for i, (move, seg) in enumerate(zip(task.moves, segments)):
        if move.contact is None:
            continue
        if move.contact == "swat":
            mid = seg.begin + 0.5 * (seg.end - seg.begin)
            out.append(("swat", mid + lag, mid + lag + 0.05))
            continue
        end = segments[-1].end
        for later_move, later in zip(task.moves[i + 1 :], segments[i + 1 :]):
            if later_move.release:
                end = later.begin + 0.5 * lag + (0.08 if move.contact == "press" else 0.05)
                break
        start = seg.end - (0.35 * (seg.end - seg.begin) if move.contact == "press" else 0.0) + lag
        out.append((move.contact, start, end))
    return out


def _object_path(task: Task, scene: Scene, segments: list[Segment], O: np.ndarray, t: np.ndarray, hand: np.ndarray, contacts) -> np.ndarray:
    """Where the object really is (T, 3) [m]: still, carried by the hand, or knocked away."""
    obj = np.repeat(O[None, :], len(t), axis=0)
    for kind, start, end in contacts:
        if kind == "grip":
            k0 = int(np.searchsorted(t, start))
            k1 = int(np.searchsorted(t, end))
            carried = hand[k0:k1] - hand[k0]
            obj[k0:k1] = O + carried
            obj[k1:] = obj[k1 - 1] if k1 > k0 else O
        elif kind == "swat":
            swat = next(s for m, s in zip(task.moves, segments) if m.contact == "swat")
            direction = sum(s.delta for s in swat.submovements)
            direction = direction / np.linalg.norm(direction)
            after = np.clip(t - start, 0.0, None)
            obj += (0.10 * scene.scale) * (1.0 - np.exp(-after / 0.15))[:, None] * direction[None, :]
    return obj


def generate_demo(
    task: Task,
    scene: Scene,
    robot: RobotModel,
    O: np.ndarray,
    rng: np.random.Generator | None,
    sensing: Sensing = Sensing(),
    variability: Variability = Variability(),
    yaw: float | None = None,
) -> Demo:
    """One demo for object point O [m]; rng None gives the nominal, noiseless teacher.

    yaw [rad]: the object's orientation about z; given, the object-frame offsets of the task
    turn with it and vision reports the orientation too (environment_state [7]: x, y, z, qx,
    qy, qz, qw, with about 2 degrees of noise)."""
    rest_q = np.asarray(scene.rest_q, float)
    rest_x = robot.fk(rest_q)
    segments, duration, hesitation = plan_segments(task, scene, O, rest_x, rng, variability, yaw or 0.0)
    dt = 1.0 / FPS
    t = np.arange(int(round(duration * FPS)) + 1) * dt
    x_cmd = path(rest_x, segments, t)
    q_cmd, _ = inverse_kinematics_path(robot, x_cmd, rest_q, rest_q, np.asarray(scene.joint_weights))
    noiseless = rng is None
    action = q_cmd if noiseless else quantize(robot.clip(q_cmd + tremor(rng, q_cmd.shape, sensing.suit_noise, 12)))
    press = next(((m, s) for m, s in zip(task.moves, segments) if m.contact == "press"), None)
    surface = window = None
    if press is not None:
        release = next(s for m, s in zip(task.moves, segments) if m.release)
        surface = (O, sensing.button_radius * scene.scale)
        window = (press[1].begin, release.end)
    state_true = follow(robot, action, dt, sensing.lag, sensing.velocity_limit, surface, window)
    state = state_true if noiseless else quantize(state_true)
    hand = robot.fk(state_true)
    contacts = _contact_intervals(task, segments, sensing.lag)
    object_true = _object_path(task, scene, segments, O, t, hand, contacts)
    wavering = bool(not noiseless and rng.random() < variability.wavering_probability)
    tactile = _tactile(t, contacts, robot.fk(action)[:, 2] if press is not None else None, O, scene, sensing, rng, wavering)
    env = _vision(t, object_true, sensing, rng)
    if yaw is not None:
        noise = np.zeros(len(t)) if rng is None else sample_and_hold(t, jittered_times(rng, sensing.vision_rate, 0.2, float(t[-1])), rng.normal(0.0, np.deg2rad(2.0), (int(t[-1] * sensing.vision_rate * 1.5) + 3, 1)))[:, 0]
        env = np.column_stack([env, np.stack([yaw_quaternion(yaw + n) for n in noise])])
    return Demo(
        t=t,
        q_cmd=q_cmd,
        action=action,
        state=state,
        tactile=tactile,
        environment_state=env,
        object_true=object_true,
        segments=segments,
        object_point=O,
        hesitation=hesitation,
        wavering=wavering,
        teacher_speed=speed(segments, t),
    )


def _tactile(t, contacts, z_cmd, O, scene: Scene, sensing: Sensing, rng, wavering: bool) -> np.ndarray:
    """FSR counts (T, 1) at ~60 Hz, held between updates; 10-bit."""
    rng_local = rng if rng is not None else np.random.default_rng(0)
    times = jittered_times(rng_local, sensing.tactile_rate, 0.15, float(t[-1])) if rng is not None else t.copy()
    force = np.zeros(len(times))
    z_at = np.interp(times, t, z_cmd) if z_cmd is not None else None
    for kind, start, end in contacts:
        inside = (times >= start) & (times <= end)
        if kind == "press":
            depth = np.clip(O[2] - z_at, 0.0, None) / scene.scale
            level = TACTILE_MAX * (1.0 - np.exp(-depth / sensing.press_stiffness))
            force = np.where(inside, np.maximum(force, level), force)
        elif kind == "grip":
            ramp = np.clip((times - start) / 0.06, 0.0, 1.0) * np.clip((end - times) / 0.06, 0.0, 1.0)
            force = np.where(inside, sensing.grip_level * ramp, force)
        elif kind == "swat":
            mid = 0.5 * (start + end)
            force = np.maximum(force, 900.0 * np.exp(-(((times - mid) / 0.02) ** 2)))
    if wavering:
        in_contact = force > 50.0
        flicker = rng_local.random(len(times)) < 0.25
        force = np.where(in_contact & flicker, force * rng_local.uniform(0.2, 0.7, len(times)), force)
    counts = sensing.tactile_baseline + force
    if rng is not None:
        counts = counts + rng.normal(0.0, sensing.tactile_noise, len(times))
    counts = np.clip(np.round(counts), 0, TACTILE_MAX)
    return sample_and_hold(t, times, counts[:, None])


def _vision(t, object_true, sensing: Sensing, rng) -> np.ndarray:
    """The tracked object point (T, 3) [m] at ~10 Hz, held between updates, noise <= 0.5 in."""
    if rng is None:
        return object_true.copy()
    times = jittered_times(rng, sensing.vision_rate, 0.2, float(t[-1]))
    truth = np.stack([np.interp(times, t, object_true[:, j]) for j in range(3)], axis=1)
    noise = np.clip(rng.normal(0.0, sensing.vision_noise, truth.shape), -sensing.vision_noise_max, sensing.vision_noise_max)
    return sample_and_hold(t, times, truth + noise)


def teacher_motion(task_name: str, robot_type: str, O, robot: RobotModel | None = None) -> Demo:
    """The teacher's noiseless, nominal-timing motion for any object point O [m] (for scoring plans)."""
    robot = robot or RobotModel.load(robot_type)
    return generate_demo(TASKS[task_name], SCENES[robot_type], robot, np.asarray(O, float), None)


def object_layout(scene: Scene, n: int, coplanar: bool, rng: np.random.Generator) -> np.ndarray:
    """n object points [m] spread over the scene's box: a jittered Latin hypercube.

    coplanar puts every point at the box's mid height (the thesis's buttons were all at one
    height), which makes the layout degenerate on purpose.
    """
    low, high = np.asarray(scene.object_low), np.asarray(scene.object_high)
    u = np.stack([(rng.permutation(n) + rng.uniform(0.2, 0.8, n)) / n for _ in range(3)], axis=1)
    points = low + u * (high - low)
    if coplanar:
        points[:, 2] = 0.5 * (low[2] + high[2])
    return points


@dataclass(frozen=True)
class DatasetRecipe:
    """What `make data` builds: a task on a robot, n demos, a layout and a seed."""

    name: str
    task: str
    robot_type: str
    n_demos: int
    coplanar: bool
    seed: int
    yaw_range: float | None = None  # rad: objects turned by up to +-this about z
    track_orientation: bool = True  # with yaw_range: vision reports the orientation (environment_state [7])


def generate_dataset(recipe: DatasetRecipe, out_dir: Path, sensing: Sensing = Sensing(), variability: Variability = Variability()) -> Path:
    """Write the dataset of `recipe` under out_dir/<name>, with meta/ground_truth.parquet."""
    task, scene = TASKS[recipe.task], SCENES[recipe.robot_type]
    robot = RobotModel.load(recipe.robot_type)
    rng = np.random.default_rng(recipe.seed)
    points = object_layout(scene, recipe.n_demos, recipe.coplanar, rng)
    yaws = [None] * len(points)
    if recipe.yaw_range is not None:
        yaws = list(np.linspace(-recipe.yaw_range, recipe.yaw_range, len(points))[rng.permutation(len(points))])
    demos = [
        generate_demo(task, scene, robot, O, np.random.default_rng([recipe.seed, i]), sensing, variability, yaws[i])
        for i, O in enumerate(points)
    ]
    names = {
        STATE: robot.joint_names,
        ACTION: robot.joint_names,
        TACTILE: ["fsr_0"],
        ENVIRONMENT_STATE: ["x", "y", "z"] + (["qx", "qy", "qz", "qw"] if recipe.yaw_range is not None and recipe.track_orientation else []),
    }
    width = len(names[ENVIRONMENT_STATE])
    arrays = [
        DemoArrays(
            {STATE: d.state, ACTION: d.action, TACTILE: d.tactile, ENVIRONMENT_STATE: d.environment_state[:, :width]},
            task.description,
        )
        for d in demos
    ]
    root = write_dataset(Path(out_dir) / recipe.name, f"local/{recipe.name}", FPS, recipe.robot_type, names, arrays)
    write_ground_truth(root, recipe, demos, sensing, variability, yaws)
    return root


def write_ground_truth(root: Path, recipe: DatasetRecipe, demos: list[Demo], sensing: Sensing, variability: Variability, yaws=None) -> None:
    """meta/ground_truth.parquet: one row per (demo, segment), with the generator's parameters."""
    params = json.dumps(
        {
            "recipe": asdict(recipe),
            "sensing": asdict(sensing),
            "variability": asdict(variability),
            "task": asdict(TASKS[recipe.task]),
            "scene": asdict(SCENES[recipe.robot_type]),
        },
        sort_keys=True,
    )
    rows: dict[str, list] = {k: [] for k in ("demo", "segment", "segment_name", "begin_t", "end_t", "O_x", "O_y", "O_z", "hesitation", "wavering", "yaw")}
    for i, d in enumerate(demos):
        for j, seg in enumerate(d.segments):
            rows["demo"].append(i)
            rows["segment"].append(j)
            rows["segment_name"].append(seg.name)
            rows["begin_t"].append(seg.begin)
            rows["end_t"].append(seg.end)
            for axis, v in zip("xyz", d.object_point):
                rows[f"O_{axis}"].append(float(v))
            rows["hesitation"].append(d.hesitation == seg.name)
            rows["wavering"].append(d.wavering)
            rows["yaw"].append(float("nan") if yaws is None or yaws[i] is None else float(yaws[i]))
    table = pa.table(rows).replace_schema_metadata({"generator_parameters": params, "seed": str(recipe.seed)})
    table = table.append_column("seed", pa.array([recipe.seed] * table.num_rows, pa.int64()))
    pq.write_table(table, root / GROUND_TRUTH, compression="zstd")
