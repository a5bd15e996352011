"""make publish: validate, the dataset card, and clear stops offline or without a token."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from conftest import DATASETS, ROOT


def publish(*args, env_extra=None, drop=("HF_TOKEN",)):
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "pipelines.publish", *map(str, args)], cwd=ROOT, capture_output=True, text=True, env=env)


def test_dry_run_lists_every_file_and_uploads_nothing():
    r = publish(DATASETS / "leonardo_button_press", "--repo-id", "someone/press", "--dry-run")
    assert r.returncode == 0, r.stderr
    assert "would upload" in r.stdout and "meta/info.json" in r.stdout and "meta/ground_truth.parquet" in r.stdout
    assert "README.md (the dataset card, written at publish)" in r.stdout


def test_offline_and_tokenless_publishing_stop_at_once_with_exit_2(tmp_path):
    offline = publish(DATASETS / "leonardo_button_press", "--repo-id", "someone/press", env_extra={"HF_HUB_OFFLINE": "1"})
    assert offline.returncode == 2 and offline.stderr.startswith("error: offline") and "Traceback" not in offline.stderr
    tokenless = publish(DATASETS / "leonardo_button_press", "--repo-id", "someone/press", env_extra={"HF_HUB_OFFLINE": "0", "HOME": str(tmp_path), "HF_HOME": str(tmp_path / "hf")})
    assert tokenless.returncode == 2 and "no Hugging Face token" in tokenless.stderr


def test_an_invalid_dataset_or_repo_id_is_refused_before_anything_else(tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(DATASETS / "leonardo_button_press", bad)
    (bad / "meta" / "info.json").write_text("{")
    r = publish(bad, "--repo-id", "someone/press", "--dry-run")
    assert r.returncode == 2 and "is not valid JSON" in r.stderr
    r = publish(DATASETS / "leonardo_button_press", "--repo-id", "no-slash", "--dry-run")
    assert r.returncode == 2 and "--repo-id must look like USER/NAME" in r.stderr


@pytest.mark.slow
def test_the_dataset_card_comes_from_lerobots_template(tmp_path):
    from pipelines.publish import write_card

    data = tmp_path / "press"
    shutil.copytree(DATASETS / "leonardo_button_press", data)
    card = write_card(data, "someone/press").read_text()
    assert "LeRobot" in card and "robotics" in card and '"codebase_version": "v3.0"' in card
