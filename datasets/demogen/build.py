"""python -m demogen.build --out datasets: regenerate the shipped datasets, bit for bit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from demogen.generate import DatasetRecipe, generate_dataset

SHIPPED = (
    DatasetRecipe("leonardo_button_press", "button_press", "leonardo", 6, coplanar=True, seed=1),
    DatasetRecipe("leonardo_button_press_3d", "button_press", "leonardo", 8, coplanar=False, seed=2),
    DatasetRecipe("leonardo_slide", "slide", "leonardo", 6, coplanar=True, seed=3),
    DatasetRecipe("leonardo_swat", "swat", "leonardo", 6, coplanar=True, seed=4),
    DatasetRecipe("leonardo_ball_lift", "ball_lift", "leonardo", 6, coplanar=False, seed=5),
    DatasetRecipe("panda_button_press", "button_press", "panda", 6, coplanar=False, seed=6),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("datasets"), help="folder that receives the datasets")
    parser.add_argument("--only", nargs="*", help="names of the datasets to build (default: all)")
    args = parser.parse_args(argv)
    for recipe in SHIPPED:
        if args.only and recipe.name not in args.only:
            continue
        root = generate_dataset(recipe, args.out)
        print(f"wrote {root} ({recipe.n_demos} demos of {recipe.task} on {recipe.robot_type}, seed {recipe.seed})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
