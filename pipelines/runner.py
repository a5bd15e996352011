"""The small runner that orders the stages and caches their artifacts.

A stage declares the artifacts it reads and writes; the runner orders stages by those
declarations, and skips a stage whose cache key (the project's code, the stage's parameters
and the digests of its inputs) matches the one recorded when its outputs were last written. Outputs are written
atomically, and the key last, so a killed run resumes from what is complete. The runner knows
nothing of what the stages compute.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import logging
import math
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path
from typing import Any, Callable

import pyarrow as pa

from pipelines.io import file_digest, tree_digest, write_parquet_atomic, write_text_atomic
from schemas.errors import InvalidParameter, SkillError


class StageFailed(SkillError):
    """A stage raised something other than a contract error; carries the stage and the error."""

    def __init__(self, stage: str, error: BaseException):
        self.stage, self.error = stage, error
        detail = str(error).splitlines()[0] if str(error) else ""
        super().__init__(f"stage {stage} failed: {type(error).__name__}: {detail} (completed artifacts are kept; nothing partial was written)")

log = logging.getLogger("skill")

DATASET = "dataset"  # the input every DAG starts from: the dataset folder


@dataclass(frozen=True)
class Output:
    """What a stage returns for one artifact: a table and the metadata stored with it (a
    `.json` artifact is its metadata alone, written as JSON; its table is ignored)."""

    table: pa.Table | None
    metadata: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Stage:
    """name: the stage; inputs: artifact file names it reads (or DATASET); outputs: the files it
    writes; compute: (inputs: dict name -> Path, params) -> dict name -> Output; params: a
    frozen dataclass of the stage's parameters."""

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    compute: Callable[[dict[str, Path], Any], dict[str, Output]]
    params: Any = None


@dataclass
class StageReport:
    name: str
    status: str  # 'ran' or 'cached'
    seconds: float


class progress:
    """While a stage runs longer than a second, show that it is running (stderr): a line
    updated in place on a terminal, one line otherwise."""

    def __init__(self, name: str, after: float = 1.0):
        self.name, self.after = name, after
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._show, daemon=True)

    def _show(self) -> None:
        t0 = time.perf_counter()
        if self._stop.wait(self.after):
            return
        tty = sys.stderr.isatty()
        while True:
            elapsed = time.perf_counter() - t0
            if tty:
                sys.stderr.write(f"\r{self.name:<12} running  {elapsed:5.1f} s")
            else:
                sys.stderr.write(f"{self.name:<12} running (over {self.after:.0f} s)...\n")
            sys.stderr.flush()
            if not tty or self._stop.wait(0.5):
                break
        if tty:
            sys.stderr.write("\r" + " " * 40 + "\r")

    def __enter__(self) -> "progress":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def order(stages: list[Stage]) -> list[Stage]:
    """Stages in an order where every input is produced before it is read."""
    produced = {DATASET}
    remaining, ordered = list(stages), []
    while remaining:
        ready = [s for s in remaining if all(i in produced for i in s.inputs)]
        if not ready:
            missing = sorted({i for s in remaining for i in s.inputs if i not in produced})
            raise InvalidParameter(f"no stage produces {missing}")
        for s in ready:
            ordered.append(s)
            produced.update(s.outputs)
            remaining.remove(s)
    return ordered


def _params_json(params: Any) -> str:
    value = asdict(params) if is_dataclass(params) else params
    return json.dumps(value, sort_keys=True, default=str)


def code_digest() -> str:
    """Digest of the project's code (every module of `pipelines` and `schemas`, and the robot
    models): a stage's result depends on the modules it calls, not only on its own, so any
    change of the code invalidates the cache (correct, and cheap: the stages are fast)."""
    h = hashlib.sha256()
    for package in ("pipelines", "schemas"):
        root = Path(__file__).resolve().parents[1] / package
        for p in sorted(root.rglob("*")):
            if p.suffix in (".py", ".urdf") and "__pycache__" not in p.parts:
                h.update(str(p.relative_to(root.parent)).encode())
                h.update(p.read_bytes())
    return h.hexdigest()


def cache_key(stage: Stage, paths: dict[str, Path], code: str) -> str:
    h = hashlib.sha256()
    h.update(stage.name.encode())
    h.update(code.encode())
    h.update(inspect.getsource(stage.compute).encode())
    h.update(_params_json(stage.params).encode())
    for name in stage.inputs:
        p = paths[name]
        h.update(name.encode())
        h.update((tree_digest(p) if p.is_dir() else file_digest(p)).encode())
    return h.hexdigest()


def json_safe(value):
    """value with every non-finite float as None: JSON has no NaN or Infinity (null instead)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(
    stages: list[Stage],
    dataset: Path,
    out_dir: Path,
    start: str | None = None,
    stop: str | None = None,
    force: bool = False,
) -> list[StageReport]:
    """Run the DAG on `dataset`, writing artifacts under `out_dir`.

    start/stop: run only the stages from `start` to `stop` (names; earlier stages' outputs must
    exist); force: recompute even when the cache says the outputs are current.
    """
    ordered = order(stages)
    names = [s.name for s in ordered]
    for value, flag in ((start, "--from"), (stop, "--until")):
        if value is not None and value not in names:
            raise InvalidParameter(f"the {flag} stage must be one of {names}. Got {value!r} instead.")
    first = names.index(start) if start else 0
    last = names.index(stop) if stop else len(names) - 1
    out_dir = Path(out_dir)
    cache_dir = out_dir / ".cache"
    for stale in list(out_dir.glob("**/.*.tmp")) if out_dir.exists() else []:
        stale.unlink()  # the temporary file of a killed run: never an artifact
    paths: dict[str, Path] = {DATASET: Path(dataset)}
    for s in ordered:
        for o in s.outputs:
            paths[o] = out_dir / o
    reports = []
    code = code_digest()
    for s in ordered[first : last + 1]:
        missing = [i for i in s.inputs if not paths[i].exists()]
        if missing:
            raise InvalidParameter(f"stage {s.name} needs {missing}; run the stages before it first (drop --from)")
        t0 = time.perf_counter()
        key = cache_key(s, paths, code)
        key_file = cache_dir / f"{s.name}.key"
        current = key_file.exists() and key_file.read_text() == key and all(paths[o].exists() for o in s.outputs)
        if current and not force:
            reports.append(StageReport(s.name, "cached", time.perf_counter() - t0))
            log.info("%-12s cached   %6.2f s", s.name, reports[-1].seconds)
            continue
        if key_file.exists():
            key_file.unlink()  # outputs are about to change: the old key no longer vouches for them
        with progress(s.name):
            try:
                results = s.compute({i: paths[i] for i in s.inputs}, s.params)
            except SkillError:
                raise
            except Exception as exc:  # a bug or an unexpected input: one line naming the stage
                raise StageFailed(s.name, exc) from exc
        if sorted(results) != sorted(s.outputs):
            raise RuntimeError(f"stage {s.name} returned {sorted(results)}, declared {sorted(s.outputs)}")
        for name, output in results.items():
            if name.endswith(".json"):
                write_text_atomic(json.dumps(json_safe(output.metadata), indent=2, sort_keys=True, allow_nan=False) + "\n", paths[name])
            else:
                write_parquet_atomic(output.table, paths[name], output.metadata)
        write_text_atomic(key, key_file)
        reports.append(StageReport(s.name, "ran", time.perf_counter() - t0))
        log.info("%-12s ran      %6.2f s", s.name, reports[-1].seconds)
    return reports
