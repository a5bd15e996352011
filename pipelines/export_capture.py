"""python -m pipelines.export_capture DATASET --format sky|bvh --out DIR: a joint demo dataset ->
one motion-capture file per demo, the inverse of `pipelines.import_capture`.

- `.sky`: each joint's `action` (the commanded angles, as the thesis's trial files hold; or
  `--feature observation.state`, the measured ones, for the importer's `--measured`) and the
  tactile channel, at the dataset's timestamps.
- `.bvh`: the robot pose of each frame as the orientations of a suit skeleton (Hips, Spine,
  Chest, RightShoulder (the collar), RightArm, RightForeArm, RightHand), through the same
  mapping file the importer reads, so that importing the file gives the angles back. Offsets
  are the robot's own link lengths in centimetres (so viewers draw a sensible skeleton).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from pipelines.bvh import Bvh, BvhJoint, from_rotations, write_bvh
from pipelines.kinematics import RobotModel
from pipelines.retarget import Mapping, Retargeting, bind, default_mapping, segment_globals
from pipelines.sky import TACTILE_CHANNEL, SkyChannel, SkyTrial, write_sky
from schemas.dataset import ACTION, STATE, TACTILE, read_frames, validate_dataset
from schemas.errors import InvalidParameter, run_cli

# parent of each exported segment; Spine and RightShoulder drive no joint (folded on import)
SKELETON = (
    ("Hips", None),
    ("Spine", "Hips"),
    ("Chest", "Spine"),
    ("RightShoulder", "Chest"),
    ("RightArm", "RightShoulder"),
    ("RightForeArm", "RightArm"),
    ("RightHand", "RightForeArm"),
)
CM = 100.0


def skeleton_retargeting(robot: RobotModel, mapping: Mapping) -> Retargeting:
    return bind(robot, mapping, [name for name, _ in SKELETON], "the export skeleton")


def skeleton_joints(rt: Retargeting, orders: dict[str, str] | None = None) -> list[BvhJoint]:
    """The export skeleton's joints, offsets from the robot's rest pose [cm], in suit axes.

    orders: joint -> rotation order (default 'ZXY', as CMU's files); the root also gets
    position channels.
    """
    origins = rt.robot.joint_origins(rt.rest_q)
    A = rt.mapping.base_axes
    pivot = {rt.base: np.zeros(3)}
    for g in rt.groups:  # a segment turns about its first joint's origin
        pivot[g.segment] = A @ origins[g.joints[0]] * CM
    ee = A @ rt.robot.fk(rt.rest_q) * CM
    segments = [g.segment for g in rt.groups]
    pivot["Spine"] = 0.5 * (pivot[rt.base] + pivot[segments[0]])
    pivot["RightShoulder"] = pivot[segments[0]] + 0.5 * (pivot[segments[1]] - pivot[segments[0]])
    index = {name: k for k, (name, _) in enumerate(SKELETON)}
    joints = []
    for name, parent in SKELETON:
        order = (orders or {}).get(name, "ZXY")
        rotations = tuple(f"{axis}rotation" for axis in order)
        channels = (("Xposition", "Yposition", "Zposition") + rotations) if parent is None else rotations
        offset = pivot[name] - (pivot[parent] if parent else 0.0)
        joints.append(BvhJoint(name, -1 if parent is None else index[parent], offset, channels))
    joints[-1].end_site = ee - pivot[SKELETON[-1][0]]
    return joints


def robot_to_bvh(
    rt: Retargeting,
    q: np.ndarray,
    frame_time: float,
    orders: dict[str, str] | None = None,
    folded: dict[str, np.ndarray] | None = None,
    root: np.ndarray | None = None,
) -> Bvh:
    """The BVH recording whose import gives back the robot angles q (T, n).

    folded: local rotations (T, 3, 3) of the segments that drive no joint (Spine,
    RightShoulder); the driving segments' local rotations absorb them (default: none).
    root: the root segment's orientation (T, 3, 3) (default: none); the import ignores it.
    """
    G = segment_globals(rt, q, root)
    folded = folded or {}
    joints = skeleton_joints(rt, orders)
    T = len(q)
    glob: dict[str, np.ndarray] = {}
    local: dict[str, np.ndarray] = {}
    for j in joints:
        parent = joints[j.parent].name if j.parent >= 0 else None
        if j.name in G:
            glob[j.name] = G[j.name]
            local[j.name] = G[j.name] if parent is None else np.einsum("tji,tjk->tik", glob[parent], G[j.name])
        else:
            local[j.name] = folded.get(j.name, np.broadcast_to(np.eye(3), (T, 3, 3)))
            glob[j.name] = glob[parent] @ local[j.name]
    return from_rotations(joints, local, frame_time, root_position=np.tile(joints[0].offset, (T, 1)))


def export_capture(dataset: Path, out: Path, fmt: str, mapping: Path | None = None, feature: str = ACTION) -> list[Path]:
    """Write one file per demo of `dataset` into `out` (the joint angles of `feature`, action or
    observation.state); return their paths."""
    dataset, out = Path(dataset), Path(out)
    info = validate_dataset(dataset)
    robot = RobotModel.load(info["robot_type"], dataset / "meta" / "robot.urdf" if (dataset / "meta" / "robot.urdf").exists() else None)
    if feature not in (ACTION, STATE):
        raise InvalidParameter(f"--feature must be {ACTION} or {STATE}, got {feature!r}")
    keys = [feature] + ([TACTILE] if TACTILE in info["features"] else [])
    frames = read_frames(dataset, keys)
    out.mkdir(parents=True, exist_ok=True)
    rt = skeleton_retargeting(robot, Mapping.load(mapping or default_mapping(robot.robot_type))) if fmt == "bvh" else None
    written = []
    for demo in frames.demos():
        rows = frames.episode == demo
        t = frames.timestamp[rows]
        q = frames.columns[feature][rows]
        path = out / f"{dataset.name}_{demo:03d}{'' if feature == ACTION else '_measured'}.{fmt}"
        if fmt == "sky":
            channels = [SkyChannel(name, t, q[:, j]) for j, name in enumerate(robot.joint_names)]
            if TACTILE in frames.columns:
                w = frames.columns[TACTILE][rows]
                names = [TACTILE_CHANNEL] if w.shape[1] == 1 else [f"{TACTILE_CHANNEL}.{k}" for k in range(w.shape[1])]
                channels += [SkyChannel(n, t, w[:, k]) for k, n in enumerate(names)]
            write_sky(path, SkyTrial(channels))
        else:
            write_bvh(path, robot_to_bvh(rt, q, 1.0 / float(info["fps"])))
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.export_capture", description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--format", choices=("sky", "bvh"), required=True)
    parser.add_argument("--out", type=Path, required=True, help="folder for the files (one per demo)")
    parser.add_argument("--mapping", type=Path, default=None, help="for bvh (default schemas/robots/<robot>.mocap.toml)")
    parser.add_argument("--feature", default=ACTION, help=f"joint angles to write: {ACTION} (default) or {STATE}")
    args = parser.parse_args(argv)

    def action() -> int:
        written = export_capture(args.dataset, args.out, args.format, args.mapping, args.feature)
        print(f"wrote {len(written)} {args.format} files to {args.out}")
        return 0

    return run_cli(action, str(args.out))


if __name__ == "__main__":
    sys.exit(main())
