"""python -m pipelines.learn [DATASET]: learn a skill from a demo dataset (the whole DAG).

Artifacts go to artifacts/<name>/. Bad input stops with one clear line and exit status 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from schemas.errors import EXIT_BAD_INPUT, SkillError

DEFAULT_DATASET = Path("datasets/leonardo_button_press")


def collected_warnings(stages, out: Path) -> list[str]:
    """Every distinct warning the stages stored in their artifacts' metadata, in stage order."""
    from pipelines.io import read_metadata

    seen: list[str] = []
    for stage in stages:
        for name in stage.outputs:
            path = out / name
            if path.exists() and path.suffix == ".parquet":
                for w in read_metadata(path).get("warnings", []):
                    if w not in seen:
                        seen.append(w)
    return seen


def grouped(warnings: list[str], most: int = 3) -> list[str]:
    """The warnings for the terminal: one line for a message that more than `most` demos share
    ('demo 4: c is ...' x 316 -> '316 demos (0, 1, 2, 3, 4, ..., 355): c is ...'), in order of
    first appearance; the report keeps every line."""
    import re

    parsed = [re.match(r"demo (\d+): (.*)$", w, re.S) for w in warnings]
    demos_of: dict[str, list[str]] = {}
    for m in parsed:
        if m:
            demos_of.setdefault(m.group(2), []).append(m.group(1))
    out, done = [], set()
    for w, m in zip(warnings, parsed):
        if not m or len(demos_of[m.group(2)]) <= most:
            out.append(w)
        elif m.group(2) not in done:
            ids = demos_of[m.group(2)]
            shown = ", ".join(ids[:5]) + (f", ..., {ids[-1]}" if len(ids) > 5 else "")
            out.append(f"{len(ids)} demos ({shown}): {m.group(2)}")
            done.add(m.group(2))
    return out


def write_reports(stages, out: Path, folder: Path, name: str, reports, warnings: list[str]) -> bool:
    """The HTML report and the Rerun recording of a run, unless the ones there already match
    the artifacts (the stages' cache keys). Returns whether anything was written."""
    import hashlib

    from pipelines.io import write_text_atomic

    keys = "".join((out / ".cache" / f"{s.name}.key").read_text() for s in stages if (out / ".cache" / f"{s.name}.key").exists())
    key = hashlib.sha256(keys.encode()).hexdigest()
    key_file = folder / ".key"
    html, rrd = folder / "index.html", folder / f"{name}.rrd"
    if key_file.exists() and key_file.read_text() == key and html.exists() and rrd.exists():
        return False
    from pipelines.recording import record
    from pipelines.report import write_report

    params = {s.name: s.params for s in stages if s.params is not None}
    params = {k: (v.__dict__ if hasattr(v, "__dict__") else v) for k, v in params.items()}
    timings = {r.name: r.seconds for r in reports}
    write_report(out, html, name, params=params, timings=timings, warnings=warnings)
    record(out, folder, name)
    write_text_atomic(key, key_file)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.learn", description=__doc__)
    parser.add_argument("dataset", nargs="?", type=Path, default=DEFAULT_DATASET, help="LeRobot v3.0 demo dataset folder")
    parser.add_argument("--artifacts", type=Path, default=None, help="output folder (default artifacts/<name>)")
    parser.add_argument("--from", dest="start", default=None, help="first stage to run")
    parser.add_argument("--until", dest="stop", default=None, help="last stage to run")
    parser.add_argument("--force", action="store_true", help="recompute even cached stages")
    parser.add_argument("--mode", choices=("default", "thesis"), default="default", help="time analysis: ours (default) or the thesis's exactly")
    parser.add_argument("--reports", type=Path, default=Path("reports"), help="folder of the reports (default reports/): <name>/index.html and <name>/<name>.rrd")
    parser.add_argument("--no-report", action="store_true", help="skip the HTML report and the Rerun recording")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    from pipelines.runner import run
    from pipelines.stages import default_stages

    dataset = args.dataset
    if not dataset.exists():
        print(f"error: {dataset}: no such dataset folder (make learn DATASET=datasets/<name>)", file=sys.stderr)
        return EXIT_BAD_INPUT
    name = dataset.resolve().name
    out = args.artifacts or Path("artifacts") / name
    t0 = time.perf_counter()
    try:
        out.mkdir(parents=True, exist_ok=True)
        stages = default_stages(args.mode)
        reports = run(stages, dataset, out, args.start, args.stop, args.force)
    except SkillError as exc:
        lines = str(exc).splitlines() or [type(exc).__name__]
        for line in lines:
            print(f"error: {line}", file=sys.stderr)
        return exc.exit_status
    except OSError as exc:
        print(f"error: {exc.filename or out}: {exc.strerror or exc} (is the output folder writable?)", file=sys.stderr)
        return EXIT_BAD_INPUT
    warnings = collected_warnings(stages, out)
    for line in grouped(warnings):
        print(f"warning: {line}", file=sys.stderr)
    if not args.no_report and (args.stop is None or args.stop == stages[-1].name):
        try:
            reported = write_reports(stages, out, args.reports / name, name, reports, warnings)
        except OSError as exc:
            print(f"error: {exc.filename or args.reports}: {exc.strerror or exc} (is the reports folder writable?)", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"report {'cached' if not reported else 'written'}: {args.reports / name}/index.html, {name}.rrd", file=sys.stderr)
    ran = sum(r.status == "ran" for r in reports)
    print(f"learned {name}: {len(reports)} stages ({ran} ran, {len(reports) - ran} cached) in {time.perf_counter() - t0:.2f} s -> {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
