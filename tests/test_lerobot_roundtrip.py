"""Round trips through the real `lerobot` library, both ways."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.ingest import ingest
from schemas.dataset import ACTION, ENVIRONMENT_STATE, STATE, TACTILE

from conftest import DATASETS

pytestmark = pytest.mark.slow  # importing LeRobotDataset costs seconds (torch)


@pytest.fixture(scope="module")
def lerobot_dataset():
    from schemas.dataset_io import open_with_lerobot

    return open_with_lerobot


@pytest.mark.parametrize("name", ["leonardo_button_press", "leonardo_button_press_3d", "leonardo_slide", "leonardo_swat", "leonardo_ball_lift", "panda_button_press"])
def test_lerobot_opens_every_shipped_dataset_with_the_values_we_ingest(name, lerobot_dataset):
    ds = lerobot_dataset(DATASETS / name, f"local/{name}")
    result = ingest(DATASETS / name)
    ours, joints = result.table.to_pandas(), result.joint_names
    assert ds.num_episodes == ours.demo.nunique()
    assert ds.num_frames == len(ours)
    hf = ds.hf_dataset.with_format("numpy")
    state = np.stack(hf[STATE])
    np.testing.assert_array_equal(state.astype(float), ours[joints].to_numpy())
    action = np.stack(hf[ACTION]).astype(float)
    np.testing.assert_array_equal(action, ours[[f"action.{j}" for j in joints]].to_numpy())
    np.testing.assert_array_equal(np.asarray(hf[TACTILE]).reshape(len(ours), -1)[:, 0].astype(float), ours.tactile.to_numpy())
    np.testing.assert_array_equal(np.stack(hf[ENVIRONMENT_STATE]).astype(float), ours[["obj_x", "obj_y", "obj_z"]].to_numpy())
    np.testing.assert_array_equal(np.asarray(hf["episode_index"]), ours.demo.to_numpy())
    # and item access, the way a training loop reads it
    item = ds[len(ds) // 2]
    np.testing.assert_array_equal(item[STATE].numpy().astype(float), ours[joints].to_numpy()[len(ds) // 2])
    assert item["task"] in ("press the button", "slide the object", "swat the object", "lift the ball")


def test_ingest_reads_a_lerobot_dataset_with_features_we_do_not_use(tmp_path):
    """An image and an extra state vector, written by lerobot itself, are simply ignored."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from pipelines.kinematics import RobotModel

    robot = RobotModel.load("leonardo")
    n = robot.n_joints
    features = {
        STATE: {"dtype": "float32", "shape": (n,), "names": robot.joint_names},
        ACTION: {"dtype": "float32", "shape": (n,), "names": robot.joint_names},
        TACTILE: {"dtype": "float32", "shape": (1,), "names": ["fsr_0"]},
        ENVIRONMENT_STATE: {"dtype": "float32", "shape": (3,), "names": ["x", "y", "z"]},
        "observation.images.top": {"dtype": "image", "shape": (8, 8, 3), "names": ["height", "width", "channels"]},
        "observation.extra_state": {"dtype": "float32", "shape": (2,), "names": ["a", "b"]},
    }
    root = tmp_path / "with_extras"
    ds = LeRobotDataset.create("local/with_extras", fps=30, features=features, root=root, robot_type="leonardo", use_videos=False, video_backend="pyav")
    rng = np.random.default_rng(0)
    q = np.linspace(0, 0.3, 45)[:, None] * np.ones(n)
    for ep in range(2):
        for k in range(45):
            ds.add_frame(
                {
                    STATE: q[k].astype(np.float32),
                    ACTION: q[k].astype(np.float32),
                    TACTILE: np.array([10.0], np.float32),
                    ENVIRONMENT_STATE: np.array([-0.05, 0.14, 0.09], np.float32),
                    "observation.images.top": rng.integers(0, 255, (8, 8, 3), dtype=np.uint8),
                    "observation.extra_state": np.array([1.0, 2.0], np.float32),
                    "task": "press the button",
                }
            )
        ds.save_episode()
    ds.finalize()
    result = ingest(root)
    df = result.table.to_pandas()
    assert len(df) == 90 and df.demo.nunique() == 2
    np.testing.assert_allclose(df[robot.joint_names].to_numpy(), np.vstack([q, q]).astype(np.float32), atol=0)
    assert not any("image" in c or "extra" in c for c in df.columns)
