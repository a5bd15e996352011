"""python -m schemas.validate DATASET: check a demo dataset against the contract (exit 2 if bad)."""

from __future__ import annotations

import sys
from pathlib import Path

from schemas.errors import EXIT_BAD_INPUT, run_cli


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m schemas.validate DATASET_FOLDER", file=sys.stderr)
        return EXIT_BAD_INPUT
    from schemas.dataset import validate_dataset

    def action() -> int:
        info = validate_dataset(Path(args[0]))
        print(f"{args[0]}: valid LeRobot {info['codebase_version']} demo dataset, {info.get('total_episodes')} demos, {info.get('robot_type')}")
        return 0

    return run_cli(action, args[0])


if __name__ == "__main__":
    sys.exit(main())
