"""python -m bench: run every benchmark and print a table of figures beside their goals."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from bench.table import print_table

ROOT = Path(__file__).resolve().parents[1]


def _measure(code: str, repeats: int = 5) -> tuple[float, float]:
    """Best wall time [s] of a fresh interpreter running `code`, and its peak RSS [MB]."""
    best, peak = float("inf"), 0.0
    wrapper = (
        "import time, resource; t0 = time.perf_counter();\n" + code + "\n"
        "import json; print(json.dumps([time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024]))"
    )
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", wrapper], cwd=ROOT, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        _, rss = json.loads(out.stdout.strip().splitlines()[-1])
        best, peak = min(best, wall), max(peak, rss)
    return best, peak


def bench_ingest() -> list[tuple[str, str, str]]:
    code = "from pipelines.ingest import ingest; ingest('datasets/leonardo_button_press')"
    wall, rss = _measure(code)
    inproc_code = (
        "from pipelines.ingest import ingest; import time; ingest('datasets/leonardo_button_press');"
        "t=time.perf_counter(); [ingest('datasets/leonardo_button_press') for _ in range(10)];"
        "print((time.perf_counter()-t)/10)"
    )
    inproc = float(subprocess.run([sys.executable, "-c", inproc_code], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()[-1])
    lerobot_code = "from schemas.dataset_io import open_with_lerobot; ds = open_with_lerobot('datasets/leonardo_button_press'); ds.hf_dataset.with_format('numpy')['observation.state']"
    lr_wall, lr_rss = _measure(lerobot_code, repeats=1)
    return [
        ("ingest leonardo_button_press, whole process", f"{wall:.2f} s, {rss:.0f} MB peak RSS", "goal < 0.5 s, < 300 MB"),
        ("ingest leonardo_button_press, in process", f"{inproc * 1000:.1f} ms", "-"),
        ("baseline: LeRobotDataset(...) read of the same data", f"{lr_wall:.2f} s, {lr_rss:.0f} MB peak RSS", "(what ingest avoids)"),
    ]


def bench_learn() -> list[tuple[str, str, str]]:
    """make learn on the default dataset: a first run into empty folders, then a rerun."""
    import tempfile

    def timed(args: list[str]) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pipelines.learn", *args], cwd=ROOT, capture_output=True, check=True)
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        args = ["--artifacts", f"{tmp}/a", "--reports", f"{tmp}/r"]
        first = timed(args)
        again = min(timed(args) for _ in range(3))
        digest = {p.name: p.read_bytes() for p in Path(f"{tmp}/a").glob("*.parquet")}
        with tempfile.TemporaryDirectory() as tmp2:
            subprocess.run([sys.executable, "-m", "pipelines.learn", "--artifacts", f"{tmp2}/a", "--no-report"], cwd=ROOT, capture_output=True, check=True)
            same = all((Path(f"{tmp2}/a") / n).read_bytes() == b for n, b in digest.items())
    return [
        ("make learn, first run (venv ready, empty artifacts), report and .rrd included", f"{first:.2f} s", "goal <= 5 s"),
        ("make learn, second run (recomputes nothing)", f"{again:.2f} s", "goal <= 1 s"),
        ("artifacts of two runs byte-identical", "yes" if same else "NO", "goal: yes"),
    ]


SECTIONS = (
    ("make learn", "bench.__main__", "bench_learn"),
    ("ingest", "bench.__main__", "bench_ingest"),
    ("marker selection: fast exact search beside brute force", "bench.selection", "rows"),
    ("time analysis: ours beside ruptures, plain averaging and DBA", "bench.time_baselines", "rows"),
    ("time analysis: each option on and off", "bench.time_options", "rows"),
    ("real recordings: segmentation against the labels", "bench.real_segmentation", "rows"),
    ("inverse kinematics: ours (dls) beside pink and the thesis's skew", "bench.ik", "rows"),
    ("plans: speed", "bench.spatial", "plan_speed"),
    ("spatial generalization: ours beside the joint RBF, the skew IK and ProMP", "bench.spatial", "rows"),
)


def main(argv: list[str] | None = None) -> int:
    """python -m bench [SECTION ...]: every section (or those whose title holds a word given)."""
    import importlib

    words = sys.argv[1:] if argv is None else argv
    for title, module, function in SECTIONS:
        if words and not any(w in title for w in words):
            continue
        t0 = time.perf_counter()
        rows = getattr(importlib.import_module(module), function)()
        print_table(rows, f"{title} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
