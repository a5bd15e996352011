"""The capture side end to end: .sky and BVH files, their errors, a real motion-capture
recording, and imported datasets through the validator and `make learn`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.bvh import parse_bvh
from pipelines.export_capture import export_capture
from pipelines.import_capture import RETARGET_REPORT, import_capture
from pipelines.kinematics import RobotModel
from pipelines.sky import SkyChannel, SkyTrial, format_sky, parse_sky, read_sky, write_sky
from schemas.dataset import ACTION, ENVIRONMENT_STATE, STATE, TACTILE, read_frames, validate_dataset
from schemas.errors import InvalidInput

ROOT = Path(__file__).resolve().parents[1]
DATASET = ROOT / "datasets" / "leonardo_button_press"
REAL_BVH = ROOT / "tests" / "data" / "capture" / "cmu_pirouette_head.bvh"
OBJECT = ["-0.06", "0.145", "0.0925"]


def run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


# ------------------------------------------------------------------ .sky


def test_sky_write_then_read_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    channels = []
    for name, n, rate in (("torso_rotate", 500, 120.0), ("right_elbow", 480, 119.7), ("tactile", 250, 60.0)):
        t = np.cumsum(rng.uniform(0.5, 1.5, n)) / rate
        channels.append(SkyChannel(name, t, rng.normal(size=n) * (1000 if name == "tactile" else 1)))
    path = tmp_path / "trial.sky"
    write_sky(path, SkyTrial(channels))
    back = read_sky(path)
    assert back.names == [c.name for c in channels]
    for a, b in zip(channels, back.channels):
        assert np.array_equal(a.t, b.t) and np.array_equal(a.values, b.values)  # bit for bit
    assert format_sky(back) == path.read_text()


GOOD_SKY = "torso_rotate\n3\n(0.0, 0.1)\n(0.5, 0.2)\n(1.0, 0.3)\n"


@pytest.mark.parametrize(
    "text, line, message",
    [
        ("torso_rotate\n3\n(0.0, 0.1)\n(0.5, 0.2)\n", 4, "declares 3 data points, the data stops after 2"),
        ("torso_rotate\nthree\n(0.0, 0.1)\n", 2, "count of data points must be a whole number"),
        ("torso_rotate\n2\n(0.0, 0.1)\n0.5 0.2\n", 4, "expected '(time, value)'"),
        ("torso_rotate\n2\n(0.0, 0.1)\n(0.0, 0.2)\n", 4, "does not increase"),
        ("torso_rotate\n1\n(0.0, 0.1)\n(0.5, 0.2)\n", 4, "more data points than the count says"),
        (GOOD_SKY + "torso_rotate\n1\n(0.0, 0.1)\n", 6, "appears twice"),
        ("torso_rotate\n", 1, "has no count of data points"),
    ],
)
def test_malformed_sky_names_the_line(text, line, message):
    with pytest.raises(InvalidInput) as err:
        parse_sky(text, "bad.sky")
    assert len(err.value.problems) == 1
    assert str(err.value).startswith(f"bad.sky:{line}: ")
    assert message in str(err.value)


# ------------------------------------------------------------------ BVH parsing

MINIMAL_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0083333
0 90 0 10 20 30 1 2 3
0 90 0 11 21 31 1 2 3
"""


def test_bvh_parses_channels_and_rotations():
    bvh = parse_bvh(MINIMAL_BVH, "m.bvh")
    assert bvh.names == ["Hips", "Chest"]
    assert [j.rotation_order for j in bvh.joints] == ["ZXY", "ZXY"]
    assert bvh.motion.shape == (2, 9)
    assert np.allclose(bvh.root_position()[0], [0, 90, 0])
    from scipy.spatial.transform import Rotation

    expected = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True).as_matrix()
    assert np.allclose(bvh.local_rotations()["Hips"][0], expected, atol=1e-12)


@pytest.mark.parametrize(
    "edit, line, message",
    [
        (lambda t: t.rsplit("\n", 2)[0] + "\n", 19, "truncated: 'Frames:' declares 2 frames, the file ends after 1"),
        (lambda t: t.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation"), 10, "CHANNELS 3 of Chest names 2 channels"),
        (lambda t: t.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Xrotation Yrotation"), 9, "followed by more than 2 channel names"),
        (lambda t: t.replace("0 90 0 11 21 31 1 2 3", "0 90 0 11 21 31 1 2"), 20, "frame 1 holds 8 values, the hierarchy declares 9"),
        (lambda t: t.replace("0 90 0 11 21 31 1 2 3", "0 90 0 11 abc 31 1 2 3"), 20, "'abc' is not a number"),
        (lambda t: t.split("MOTION")[0], 15, "has no MOTION line"),
        (lambda t: t.replace("Frame Time: 0.0083333", "Frame Time: zero"), 18, "'Frame Time:' must be a number"),
    ],
)
def test_malformed_bvh_names_the_line(edit, line, message):
    with pytest.raises(InvalidInput) as err:
        parse_bvh(edit(MINIMAL_BVH), "bad.bvh")
    assert len(err.value.problems) == 1
    assert str(err.value).startswith(f"bad.bvh:{line}: "), str(err.value)
    assert message in str(err.value)


def test_import_cli_bad_files_exit_2_and_write_nothing(tmp_path):
    truncated = tmp_path / "truncated.bvh"
    truncated.write_text(MINIMAL_BVH.rsplit("\n", 2)[0] + "\n")
    unknown = tmp_path / "arm_missing.bvh"
    unknown.write_text(MINIMAL_BVH)  # no right arm: a segment the mapping needs is not there
    sky = tmp_path / "bad.sky"
    sky.write_text(GOOD_SKY.replace("torso_rotate", "left_elbow"))
    cases = [
        (truncated, "truncated.bvh:19: the motion block is truncated"),
        (unknown, "leonardo.mocap.toml:"),
        (sky, "bad.sky:1: unknown channel 'left_elbow'"),
    ]
    for path, message in cases:
        out = tmp_path / f"out_{path.stem}"
        r = run("-m", "pipelines.import_capture", str(path), "--out", str(out), "--object", *OBJECT)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr, r.stderr
        assert not out.exists() and not any(tmp_path.glob(f"out_{path.stem}*"))
    r = run("-m", "pipelines.import_capture", str(unknown), "--out", str(tmp_path / "x"), "--object", *OBJECT)
    assert "none of the segments ['RightArm'" in r.stderr and "it has: Hips, Chest" in r.stderr


# ------------------------------------------------------------------ a real recording


def test_real_motion_capture_file_imports_and_validates(tmp_path):
    """The CMU pirouette excerpt (Poser naming, the collar as its own segment) retargets to
    Leonardo inside the joint limits and gives a dataset the validator accepts."""
    out = tmp_path / "pirouette"
    report = import_capture([REAL_BVH], out, object_point=[-0.06, 0.145, 0.0925], task="pirouette")
    info = validate_dataset(out)
    assert info["fps"] == 120 and info["robot_type"] == "leonardo"
    assert TACTILE not in info["features"]
    frames = read_frames(out, [STATE, ACTION, ENVIRONMENT_STATE])
    robot = RobotModel.load("leonardo")
    q = frames.columns[ACTION]
    assert len(q) == 240 and np.all(np.isfinite(q))
    assert np.all(q >= robot.lower - 1e-6) and np.all(q <= robot.upper + 1e-6)
    residual = pq.read_table(out / RETARGET_REPORT).to_pandas()
    assert len(residual) == 240
    # the torso and the shoulder have three joints each: reachable, up to the joint limits
    assert np.median(residual["residual.torso_rotate+hip_front_back+hip_side_side"]) < np.radians(1.0)
    assert np.all(np.isfinite(residual.filter(like="residual.").to_numpy()))
    assert "residual median/max" in report.summary()


# ------------------------------------------------------------------ round trips through datasets


def object_table(path: Path, dataset: Path) -> Path:
    frames = read_frames(dataset, [ENVIRONMENT_STATE])
    lines = ["recording,x,y,z"]
    for d in frames.demos():
        env = frames.columns[ENVIRONMENT_STATE][frames.episode == d]
        x, y, z = np.median(env[np.any(env != 0, axis=1)], axis=0).tolist()
        lines.append(f"{dataset.name}_{d:03d},{x},{y},{z}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_dataset_to_sky_and_back(tmp_path):
    files = export_capture(DATASET, tmp_path / "sky", "sky")
    out = import_capture(files, tmp_path / "ds", objects=object_table(tmp_path / "o.csv", DATASET), task="press the button").root
    a = read_frames(DATASET, [ACTION, TACTILE])
    b = read_frames(out, [ACTION, TACTILE])
    assert np.array_equal(a.episode, b.episode)
    assert np.abs(a.columns[ACTION] - b.columns[ACTION]).max() < 1e-6  # float32 timestamps, PCHIP at the knots
    assert np.array_equal(a.columns[TACTILE], b.columns[TACTILE])


@pytest.mark.slow
def test_imported_bvh_dataset_learns_like_the_original(tmp_path):
    """Shipped demos -> BVH (+ measured angles and touch in .sky) -> import -> make learn: the
    same markers and the same leave-one-out contact error as learning the shipped dataset."""
    bvh = export_capture(DATASET, tmp_path / "bvh", "bvh")
    measured = export_capture(DATASET, tmp_path / "measured", "sky", feature=STATE)
    objects = object_table(tmp_path / "o.csv", DATASET)
    r = run("-m", "pipelines.import_capture", *map(str, bvh), "--out", str(tmp_path / "bp"), "--objects", str(objects),
            "--measured", *map(str, measured), "--task", "press the button")
    assert r.returncode == 0, r.stderr
    a = read_frames(DATASET, [ACTION, STATE])
    b = read_frames(tmp_path / "bp", [ACTION, STATE])
    assert np.abs(a.columns[ACTION] - b.columns[ACTION]).max() < 1e-6
    assert np.abs(a.columns[STATE] - b.columns[STATE]).max() < 1e-6
    for name, data in (("original", DATASET), ("imported", tmp_path / "bp")):
        r = run("-m", "pipelines.learn", str(data), "--artifacts", str(tmp_path / name), "--no-report")
        assert r.returncode == 0, r.stderr
    ma = pq.read_table(tmp_path / "original" / "markers.parquet").to_pandas()
    mb = pq.read_table(tmp_path / "imported" / "markers.parquet").to_pandas()
    assert np.allclose(ma[["begin_t", "end_t"]], mb[["begin_t", "end_t"]], atol=1e-6)
    ea = json.loads((tmp_path / "original" / "metrics.json").read_text())["loo_contact_error_median_blend_ik"]
    eb = json.loads((tmp_path / "imported" / "metrics.json").read_text())["loo_contact_error_median_blend_ik"]
    assert eb < 0.001 and abs(ea - eb) < 5e-5


@pytest.mark.slow
def test_real_recording_runs_through_learn(tmp_path):
    out = tmp_path / "pirouette"
    import_capture([REAL_BVH], out, object_point=[-0.06, 0.145, 0.0925], task="pirouette")
    r = run("-m", "pipelines.learn", str(out), "--artifacts", str(tmp_path / "art"), "--no-report")
    assert r.returncode == 0, r.stderr
    assert "warning: only demo 0 has candidates" in r.stderr  # one demo: nothing to compare with
    assert (tmp_path / "art" / "skill").is_dir() and (tmp_path / "art" / "markers.parquet").exists()
