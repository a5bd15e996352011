"""python -m pipelines.publish DATASET --repo-id USER/NAME [--dry-run]: publish a demo dataset.

Validates the dataset against the contract (exit 2 with one line per problem), writes the hub
dataset card (README.md, lerobot's own card template: the LeRobot tag, the robotics task, the
info.json structure), and pushes through lerobot's `LeRobotDataset.push_to_hub`, which uses
huggingface_hub. Without a token, or offline (HF_HUB_OFFLINE=1, or no network), it stops at
once with a clear message and exit status 2, before any upload. `--dry-run` lists what would
be uploaded and uploads nothing. `meta/ground_truth.parquet` is published too: it is what lets
others score against the generator.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

from schemas.errors import EXIT_BAD_INPUT, InvalidDataset, SkillError

REPO_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*/[A-Za-z0-9][A-Za-z0-9._-]*$")
CARD = "README.md"


def files_to_upload(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() and not p.name.startswith("."))


def write_card(root: Path, repo_id: str) -> Path:
    """The hub dataset card, from lerobot's own template, written into the dataset folder."""
    from schemas.dataset_io import _quiet_imports

    _quiet_imports()
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
    from lerobot.datasets.utils import create_lerobot_dataset_card

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    card = create_lerobot_dataset_card(tags=["manipulation", "learning-from-demonstration"], dataset_info=meta.info, license="mit")
    path = root / CARD
    card.save(path)
    return path


def token() -> str | None:
    if os.environ.get("HF_TOKEN"):
        return os.environ["HF_TOKEN"]
    try:
        from huggingface_hub import get_token

        return get_token()
    except Exception:
        return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.publish", description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--repo-id", required=True, help="USER/NAME on the hub")
    parser.add_argument("--dry-run", action="store_true", help="list what would be uploaded, upload nothing")
    parser.add_argument("--private", action="store_true")
    args = parser.parse_args(argv)
    if not REPO_ID.match(args.repo_id):
        print(f"error: --repo-id must look like USER/NAME. Got {args.repo_id!r} instead.", file=sys.stderr)
        return EXIT_BAD_INPUT
    from schemas.dataset import validate_dataset

    try:
        validate_dataset(args.dataset)
    except InvalidDataset as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.dry_run:
        card = args.dataset / CARD
        listing = files_to_upload(args.dataset) + ([] if card.exists() else [f"{CARD} (the dataset card, written at publish)"])
        print(f"dry run: would upload {len(listing)} files to hub dataset {args.repo_id}:")
        for name in listing:
            print(f"  {name}")
        return 0
    if os.environ.get("HF_HUB_OFFLINE", "0") not in ("", "0", "false", "False"):
        print("error: offline (HF_HUB_OFFLINE is set): nothing was uploaded; unset it on a machine with network", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not token():
        print("error: no Hugging Face token (set HF_TOKEN or run `huggingface-cli login`): nothing was uploaded", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        write_card(args.dataset, args.repo_id)
        from schemas.dataset_io import open_with_lerobot

        os.environ.pop("HF_HUB_OFFLINE", None)
        ds = open_with_lerobot(args.dataset, args.repo_id)
        ds.push_to_hub(private=args.private, license="mit", tags=["manipulation", "learning-from-demonstration"])
    except SkillError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_status
    except Exception as exc:  # network and hub errors: one line, no traceback
        print(f"error: the upload to {args.repo_id} failed: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"published {args.dataset} to hub dataset {args.repo_id}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
