"""python -m pipelines.import_capture FILE... --out DIR: motion-capture recordings -> a LeRobot
v3.0 joint demo dataset, one demo per file (thesis 2.6 and 3.2).

- `.bvh` files: parsed (`pipelines.bvh`), each segment's orientation retargeted to the robot's
  joints through a mapping file (`pipelines.retarget`; default
  `schemas/robots/<robot>.mocap.toml`). The retargeted angles are the `action` (the suit's
  command); they are `observation.state` too unless measured angles are given (`--measured`,
  one `.sky` file per recording, whose tactile channel, if any, becomes `observation.tactile`). The residual rotation the robot could not reproduce is
  written per frame and joint group to `meta/retarget.parquet`.
- `.sky` files (the thesis's trial files, `pipelines.sky`): the channels named like the
  robot's joints are the `action`; a `tactile` channel becomes `observation.tactile`.

Every channel is put on one grid at the dataset's rate (default: the recording's own, rounded
to whole frames per second): joints by PCHIP, tactile held between sensor updates. The object
point comes from `--object "x y z"` (every demo) or `--objects FILE.csv` (columns `recording`
(file name or stem), `x`, `y`, `z` [m, robot base frame], optionally `qx`, `qy`, `qz`, `qw`).

Bad input stops with one message naming the file and line and exit status 2; nothing is
written then.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from pipelines.align import resample
from pipelines.bvh import read_bvh
from pipelines.kinematics import RobotModel
from pipelines.retarget import Mapping, bind, default_mapping, retarget
from pipelines.sky import TACTILE_CHANNEL, SkyTrial, read_sky
from schemas.dataset import ACTION, ENVIRONMENT_STATE, STATE, TACTILE
from schemas.errors import InvalidInput, Problem, read_text, run_cli

RETARGET_REPORT = "meta/retarget.parquet"
FORMATS = (".bvh", ".sky")


@dataclass
class CaptureDemo:
    """One imported recording on its grid at `fps`: t (T,) [s], action and state (T, n) [rad],
    tactile (T, taxels) or None, residual: joint group -> (T,) [rad] (BVH only)."""

    source: Path
    fps: int
    t: np.ndarray
    action: np.ndarray
    state: np.ndarray
    tactile: np.ndarray | None
    residual: dict[str, np.ndarray] = field(default_factory=dict)
    outside_limits: dict[str, int] = field(default_factory=dict)


GRID_TOLERANCE = 1e-3  # [frames]: float32 timestamps fall a little short of k / fps


def grid(t0: float, t1: float, fps: int) -> np.ndarray:
    """t0 + k / fps up to t1 (within GRID_TOLERANCE of a frame)."""
    n = int(np.floor((t1 - t0) * fps + GRID_TOLERANCE)) + 1
    return t0 + np.arange(n) / fps


def tactile_of(trial: SkyTrial, taxels: list[str], t: np.ndarray) -> np.ndarray | None:
    """(T, taxels) counts held on t, or None without tactile channels."""
    if not taxels:
        return None
    return np.stack([hold(trial.channel(n).t, trial.channel(n).values, t) for n in taxels], axis=1)


def hold(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The latest sample at or before each t (a sensor value is held until the next update);
    'at' within GRID_TOLERANCE of a frame, as float32 timestamps miss k / fps by a little."""
    slack = GRID_TOLERANCE * (float(np.median(np.diff(t))) if len(t) > 1 else 0.0) + 1e-12
    k = np.clip(np.searchsorted(t_src, t + slack, side="right") - 1, 0, len(t_src) - 1)
    return values[k]


def rate_of(frame_time: float, source: str) -> int:
    fps = int(round(1.0 / frame_time))
    if fps < 1:
        raise InvalidInput(Problem(source, f"samples every {frame_time} s; give --fps for the dataset's rate"))
    return fps


def bvh_demo(path: Path, robot: RobotModel, mapping: Mapping, fps: int | None) -> CaptureDemo:
    bvh = read_bvh(path)
    rt = bind(robot, mapping, bvh.names, str(path))
    out = retarget(rt, bvh.global_rotations(), bvh.frame_time)
    fps = fps or rate_of(bvh.frame_time, str(path))
    if abs(bvh.frame_time * fps - 1.0) < 1e-6:  # already on the grid (frame times are written rounded)
        return CaptureDemo(path, fps, np.arange(bvh.n_frames) / fps, out.q, out.q.copy(), None, out.residual)
    t_src = np.arange(bvh.n_frames) * bvh.frame_time
    t = grid(0.0, float(t_src[-1]), fps)
    q = resample(t_src, out.q, t)
    residual = {k: resample(t_src, v, t) for k, v in out.residual.items()}
    return CaptureDemo(path, fps, t, q, q.copy(), None, residual)


def _sky_taxels(trial: SkyTrial, robot: RobotModel) -> list[str]:
    """The trial's tactile channels, once every other channel is known to be a robot joint and
    every robot joint has a channel."""
    taxels = [c.name for c in trial.channels if c.name == TACTILE_CHANNEL or c.name.startswith(TACTILE_CHANNEL + ".")]
    for c in trial.channels:
        if c.name not in robot.joint_names and c.name not in taxels:
            raise InvalidInput(
                Problem(
                    f"{trial.source}:{c.line}",
                    f"unknown channel '{c.name}': the {robot.robot_type!r} robot's joints are {robot.joint_names}, "
                    f"and tactile channels are named '{TACTILE_CHANNEL}' (or '{TACTILE_CHANNEL}.0', ...)",
                )
            )
    missing = [j for j in robot.joint_names if trial.channel(j) is None]
    if missing:
        raise InvalidInput(Problem(trial.source, f"has no channel for joints {missing} of the {robot.robot_type!r} robot"))
    return taxels


def sky_angles(trial: SkyTrial, robot: RobotModel, t: np.ndarray | None, fps: int | None) -> tuple[np.ndarray, np.ndarray, list[str], int]:
    """(t, q (T, n), taxel channel names, fps) of a trial, on `t` or on a grid at `fps` (default:
    the joints' own rate) over the joints' overlap."""
    taxels = _sky_taxels(trial, robot)
    chans = [trial.channel(j) for j in robot.joint_names]
    if t is None:
        t0, t1 = max(c.t[0] for c in chans), min(c.t[-1] for c in chans)
        if t1 <= t0:
            raise InvalidInput(Problem(trial.source, "its joint channels do not overlap in time"))
        if fps is None:
            steps = np.concatenate([np.diff(c.t) for c in chans if len(c.t) > 1])
            if not len(steps):
                raise InvalidInput(Problem(trial.source, "every joint channel holds a single data point"))
            fps = rate_of(float(np.median(steps)), trial.source)
        t = grid(t0, t1, fps)
    for c in chans:
        if len(c.t) < 2:
            raise InvalidInput(Problem(f"{trial.source}:{c.line}", f"channel '{c.name}' holds {len(c.t)} data point; at least 2 are needed"))
        slack = GRID_TOLERANCE / max(len(t) - 1, 1) * (t[-1] - t[0]) + 1e-9
        if c.t[0] > t[0] + slack or c.t[-1] < t[-1] - slack:
            raise InvalidInput(
                Problem(f"{trial.source}:{c.line}", f"channel '{c.name}' covers {c.t[0]:.3f}-{c.t[-1]:.3f} s, not the recording's {t[0]:.3f}-{t[-1]:.3f} s")
            )
    q = np.stack([resample(c.t, c.values, t) for c in chans], axis=1)
    return t, q, taxels, fps


def sky_demo(path: Path, robot: RobotModel, fps: int | None) -> CaptureDemo:
    trial = read_sky(path)
    t, q, taxels, fps = sky_angles(trial, robot, None, fps)
    return CaptureDemo(path, fps, t - t[0], q, q.copy(), tactile_of(trial, taxels, t))


def object_points(files: list[Path], point: list[float] | None, table: Path | None) -> list[np.ndarray]:
    """The object point of each recording, from --object or from the --objects table."""
    if (point is None) == (table is None):
        raise InvalidInput(Problem("--object/--objects", "give the object point: --object 'x y z' (every demo) or --objects FILE.csv"))
    if point is not None:
        if len(point) not in (3, 7):
            raise InvalidInput(Problem("--object", f"takes 3 numbers (x y z) or 7 (x y z qx qy qz qw), got {len(point)}"))
        return [np.asarray(point, dtype=float)] * len(files)
    rows: dict[str, np.ndarray] = {}
    reader = csv.DictReader(io.StringIO(read_text(table)))
    need = ["recording", "x", "y", "z"]
    if reader.fieldnames is None or any(c not in reader.fieldnames for c in need):
        raise InvalidInput(Problem(f"{table}:1", f"needs the columns {need} (found {reader.fieldnames})"))
    keys = ["x", "y", "z"] + (["qx", "qy", "qz", "qw"] if all(c in reader.fieldnames for c in ("qx", "qy", "qz", "qw")) else [])
    for n, row in enumerate(reader, start=2):
        try:
            rows[row["recording"]] = np.array([float(row[c]) for c in keys])
        except (TypeError, ValueError):
            raise InvalidInput(Problem(f"{table}:{n}", f"holds a value that is not a number: {row}")) from None
    out = []
    for f in files:
        value = rows.get(f.name, rows.get(f.stem))
        if value is None:
            raise InvalidInput(Problem(str(table), f"has no row for recording '{f.name}' (column 'recording': the file name or its stem)"))
        out.append(value)
    return out


def _limit_counts(q: np.ndarray, robot: RobotModel) -> dict[str, int]:
    out = {}
    for j, name in enumerate(robot.joint_names):
        n = int(np.sum((q[:, j] < robot.lower[j] - 1e-6) | (q[:, j] > robot.upper[j] + 1e-6)))
        if n:
            out[name] = n
    return out


@dataclass
class CaptureReport:
    root: Path
    demos: list[CaptureDemo]
    fps: int
    wall_s: float = 0.0

    def summary(self) -> str:
        lines = [f"imported {len(self.demos)} recordings into {self.root} at {self.fps} Hz in {self.wall_s:.1f} s"]
        for k, d in enumerate(self.demos):
            line = f"  demo {k}: {d.source.name}, {len(d.t)} frames ({d.t[-1]:.2f} s)"
            if d.residual:
                worst = ", ".join(f"{g} {np.degrees(np.median(r)):.1f}/{np.degrees(np.max(r)):.1f} deg" for g, r in d.residual.items())
                line += f"; residual median/max: {worst}"
            if d.outside_limits:
                line += f"; warning: frames outside the joint limits: {d.outside_limits}"
            lines.append(line)
        return "\n".join(lines)


def import_capture(
    files: list[Path],
    out: Path,
    robot_type: str = "leonardo",
    mapping: Path | None = None,
    object_point: list[float] | None = None,
    objects: Path | None = None,
    task: str = "demonstration",
    fps: int | None = None,
    measured: list[Path] | None = None,
) -> CaptureReport:
    """Import `files` (.bvh or .sky) into a joint dataset at `out` (replaced when it exists)."""
    from schemas.dataset_io import DemoArrays, write_dataset

    t_start = time.perf_counter()
    files = [Path(f) for f in files]
    if not files:
        raise InvalidInput(Problem("FILE", "give at least one .bvh or .sky recording"))
    for f in files:
        if f.suffix.lower() not in FORMATS:
            raise InvalidInput(Problem(str(f), f"is not a recording this importer reads ({', '.join(FORMATS)})"))
        if not f.is_file():
            raise InvalidInput(Problem(str(f), "does not exist"))
    if measured is not None and len(measured) != len(files):
        raise InvalidInput(Problem("--measured", f"needs one .sky file per recording ({len(files)}), got {len(measured)}"))
    points = object_points(files, object_point, objects)
    robot = RobotModel.load(robot_type)
    the_mapping = None
    demos: list[CaptureDemo] = []
    for f in files:
        if f.suffix.lower() == ".bvh":
            the_mapping = the_mapping or Mapping.load(mapping or default_mapping(robot_type))
            demo = bvh_demo(f, robot, the_mapping, fps)
        else:
            demo = sky_demo(f, robot, fps)
        fps = fps or demo.fps  # the first recording's rate; the others are resampled to it
        demos.append(demo)
    for d, m in zip(demos, measured or [None] * len(demos)):
        if m is not None:
            trial = read_sky(m)  # its times: seconds since the recording's start
            _, d.state, taxels, _ = sky_angles(trial, robot, d.t, None)
            if d.tactile is None:  # the robot's own touch sensor, recorded beside
                d.tactile = tactile_of(trial, taxels, d.t)
        d.outside_limits = _limit_counts(d.action, robot)
    tactile_width = {0 if d.tactile is None else d.tactile.shape[1] for d in demos}
    if len(tactile_width) > 1:
        raise InvalidInput(Problem(str(files[0]), "some recordings have tactile channels and others not (or different counts); import them separately"))
    width = tactile_width.pop()
    env_width = {len(p) for p in points}
    if len(env_width) > 1:
        raise InvalidInput(Problem(str(objects), "object points must all have 3 values or all 7"))
    env_names = ["x", "y", "z"] if env_width.pop() == 3 else ["x", "y", "z", "qx", "qy", "qz", "qw"]
    names = {STATE: robot.joint_names, ACTION: robot.joint_names, ENVIRONMENT_STATE: env_names}
    if width:
        names[TACTILE] = [f"fsr_{k}" for k in range(width)]
    arrays = []
    for d, p in zip(demos, points):
        features = {STATE: d.state, ACTION: d.action, ENVIRONMENT_STATE: np.tile(p, (len(d.t), 1))}
        if width:
            features[TACTILE] = d.tactile
        arrays.append(DemoArrays(features={k: v.astype(np.float32) for k, v in features.items()}, task=task))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {RETARGET_REPORT: residual_table(demos)} if any(d.residual for d in demos) else None
    write_dataset(out, f"local/{out.name}", int(fps), robot.robot_type, names, arrays, meta)
    return CaptureReport(out, demos, int(fps), time.perf_counter() - t_start)


def residual_table(demos: list[CaptureDemo]) -> pa.Table:
    """demo, t [s], source, and one `residual.<group>` column [rad] per joint group."""
    groups = sorted({g for d in demos for g in d.residual})
    cols: dict[str, list] = {"demo": [], "t": [], "source": []}
    cols.update({f"residual.{g}": [] for g in groups})
    for k, d in enumerate(demos):
        cols["demo"].append(np.full(len(d.t), k, np.int32))
        cols["t"].append(d.t)
        cols["source"].append(np.full(len(d.t), d.source.name, object))
        for g in groups:
            cols[f"residual.{g}"].append(d.residual.get(g, np.full(len(d.t), np.nan)))
    return pa.table({k: np.concatenate(v) for k, v in cols.items()})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.import_capture", description=__doc__.split("\n\n")[0])
    parser.add_argument("files", type=Path, nargs="+", help="recordings: .bvh or .sky files (one demo each)")
    parser.add_argument("--out", type=Path, required=True, help="dataset folder to write (replaced)")
    parser.add_argument("--robot", default="leonardo", help="robot_type (default leonardo)")
    parser.add_argument("--mapping", type=Path, default=None, help="BVH segment -> joint group mapping (default schemas/robots/<robot>.mocap.toml)")
    parser.add_argument("--object", type=float, nargs="+", default=None, metavar="X", help="object point x y z [m] (every demo)")
    parser.add_argument("--objects", type=Path, default=None, help="CSV: recording,x,y,z[,qx,qy,qz,qw]")
    parser.add_argument("--task", default="demonstration", help="the task text of every demo")
    parser.add_argument("--fps", type=int, default=None, help="dataset rate [Hz] (default: the recording's)")
    parser.add_argument("--measured", type=Path, nargs="+", default=None, help="one .sky of measured angles per recording")
    args = parser.parse_args(argv)

    def action() -> int:
        report = import_capture(args.files, args.out, args.robot, args.mapping, args.object, args.objects, args.task, args.fps, args.measured)
        print(report.summary())
        return 0

    return run_cli(action, str(args.out))


if __name__ == "__main__":
    sys.exit(main())
