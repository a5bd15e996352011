"""The runner behind `make learn`: order, caching, atomic and deterministic artifacts, errors."""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pytest

from pipelines.io import file_digest
from pipelines.runner import DATASET, Output, Stage, order, run
from pipelines.stages import default_stages
from schemas.errors import InvalidParameter

from conftest import DATASETS, ROOT


def learn(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """python -m pipelines.learn; reports go next to the artifacts, never into the repository."""
    args = list(args)
    if "--artifacts" in args and "--reports" not in args:
        args += ["--reports", str(Path(args[args.index("--artifacts") + 1]).parent / "reports")]
    return subprocess.run([sys.executable, "-m", "pipelines.learn", *args], cwd=cwd, capture_output=True, text=True)


def test_learn_runs_then_recomputes_nothing_and_artifacts_are_byte_identical(tmp_path):
    out = tmp_path / "a"
    first = run(default_stages(), DATASETS / "leonardo_button_press", out)
    digest = file_digest(out / "demos.parquet")
    second = run(default_stages(), DATASETS / "leonardo_button_press", out)
    assert [r.status for r in first] == ["ran"] * len(first)
    assert [r.status for r in second] == ["cached"] * len(second)
    forced = run(default_stages(), DATASETS / "leonardo_button_press", out, force=True)
    assert [r.status for r in forced] == ["ran"] * len(forced)
    assert file_digest(out / "demos.parquet") == digest
    other = tmp_path / "b"
    run(default_stages(), DATASETS / "leonardo_button_press", other)
    assert file_digest(other / "demos.parquet") == digest


def test_a_changed_dataset_is_recomputed(tmp_path):
    data = tmp_path / "ds"
    shutil.copytree(DATASETS / "leonardo_button_press", data)
    out = tmp_path / "out"
    run(default_stages(), data, out)
    (data / "meta" / "ground_truth.parquet").unlink()  # any byte of the input changes the key
    reports = run(default_stages(), data, out)
    statuses = {r.name: r.status for r in reports}
    # ingest reruns; its output is byte-identical (learning never reads the ground truth), so
    # the content-hash cache keeps every learning stage; evaluation reads the truth: it reruns
    assert statuses.pop("ingest") == "ran" and statuses.pop("evaluate") == "ran"
    assert set(statuses.values()) == {"cached"}


@dataclass(frozen=True)
class _P:
    value: int = 1


def _make(outputs_seen: list):
    def compute(inputs, params):
        outputs_seen.append(params.value)
        return {"b.parquet": Output(pa.table({"v": [params.value]}))}

    return compute


def test_stages_are_ordered_by_their_inputs_and_params_invalidate_the_cache(tmp_path):
    seen: list = []
    a = Stage("a", (DATASET,), ("a.parquet",), lambda i, p: {"a.parquet": Output(pa.table({"x": [1]}))})
    b = Stage("b", ("a.parquet",), ("b.parquet",), _make(seen), _P(1))
    assert [s.name for s in order([b, a])] == ["a", "b"]
    run([b, a], DATASETS / "leonardo_button_press", tmp_path)
    run([b, a], DATASETS / "leonardo_button_press", tmp_path)
    run([Stage("b", ("a.parquet",), ("b.parquet",), _make(seen), _P(2)), a], DATASETS / "leonardo_button_press", tmp_path)
    assert seen == [1, 2]
    with pytest.raises(InvalidParameter, match=r"no stage produces \['z.parquet'\]"):
        order([Stage("c", ("z.parquet",), ("c.parquet",), _make(seen))])
    with pytest.raises(InvalidParameter, match="the --from stage must be one of"):
        run([a], DATASETS / "leonardo_button_press", tmp_path, start="nope")


def test_a_stage_that_raises_leaves_completed_artifacts_and_no_partial_one(tmp_path):
    def boom(inputs, params):
        raise InvalidParameter("stage b failed on purpose")

    a = Stage("a", (DATASET,), ("a.parquet",), lambda i, p: {"a.parquet": Output(pa.table({"x": [1]}))})
    with pytest.raises(InvalidParameter):
        run([a, Stage("b", ("a.parquet",), ("b.parquet",), boom)], DATASETS / "leonardo_button_press", tmp_path)
    assert (tmp_path / "a.parquet").exists() and not (tmp_path / "b.parquet").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".cache", "a.parquet"]


def test_a_stage_with_a_bug_stops_with_one_line_naming_it(tmp_path):
    from pipelines.runner import StageFailed

    def bug(inputs, params):
        return {"b.parquet": Output(pa.table({"x": [1]}).column("nope"))}  # KeyError inside the stage

    a = Stage("a", (DATASET,), ("a.parquet",), lambda i, p: {"a.parquet": Output(pa.table({"x": [1]}))})
    with pytest.raises(StageFailed, match=r"stage b failed: KeyError: .*completed artifacts are kept"):
        run([a, Stage("b", ("a.parquet",), ("b.parquet",), bug)], DATASETS / "leonardo_button_press", tmp_path)
    assert (tmp_path / "a.parquet").exists() and not (tmp_path / "b.parquet").exists()


def test_learn_cli_default_dataset_and_errors(tmp_path):
    ok = learn("--artifacts", str(tmp_path / "out"))
    assert ok.returncode == 0, ok.stderr
    assert "learned leonardo_button_press" in ok.stdout
    assert (tmp_path / "out" / "demos.parquet").exists()
    missing = learn(str(tmp_path / "nope"))
    assert missing.returncode == 2
    assert missing.stderr.strip().endswith("no such dataset folder (make learn DATASET=datasets/<name>)")
    bad = tmp_path / "bad"
    shutil.copytree(DATASETS / "leonardo_button_press", bad)
    (bad / "meta" / "info.json").write_text('{"codebase_version": "v2.1"}')
    rejected = learn(str(bad), "--artifacts", str(tmp_path / "bad_out"))
    assert rejected.returncode == 2
    assert "codebase_version is 'v2.1', expected 'v3.0'" in rejected.stderr
    assert "Traceback" not in rejected.stderr and not (tmp_path / "bad_out" / "demos.parquet").exists()
    locked = tmp_path / "locked"
    locked.write_text("a file where a folder should be")
    unwritable = learn("--artifacts", str(locked / "sub"))
    assert unwritable.returncode == 2 and "Traceback" not in unwritable.stderr
    assert unwritable.stderr.startswith("error: ")


@pytest.mark.slow
def test_a_run_killed_mid_way_resumes_to_the_artifacts_of_a_clean_run(tmp_path):
    import os
    import signal
    import time

    clean = tmp_path / "clean"
    assert learn("--artifacts", str(clean)).returncode == 0
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "pipelines.learn", "--artifacts", str(killed), "--reports", str(tmp_path / "reports")], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not (killed / "aligned.parquet").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "metrics.json").exists()  # killed before the end
    finished = [p.name for p in killed.glob("*.parquet")]
    assert "demos.parquet" in finished
    resumed = learn("--artifacts", str(killed))
    assert resumed.returncode == 0, resumed.stderr
    files = sorted(p.relative_to(clean) for p in clean.rglob("*") if p.is_file() and ".cache" not in p.parts)
    assert files == sorted(p.relative_to(killed) for p in killed.rglob("*") if p.is_file() and ".cache" not in p.parts)
    for f in files:
        assert (clean / f).read_bytes() == (killed / f).read_bytes(), f
    assert not list(killed.rglob(".*.tmp"))


def test_warnings_many_demos_share_are_one_terminal_line():
    from pipelines.learn import grouped

    w = [f"demo {i}: c is the 50% quantile" for i in (0, 1, 2, 5, 9, 11)] + ["demo 3: never moves", "N = 1: summed ranking"]
    assert grouped(w) == ["6 demos (0, 1, 2, 5, 9, ..., 11): c is the 50% quantile", "demo 3: never moves", "N = 1: summed ranking"]
    assert grouped(w[:3]) == w[:3]  # three demos or fewer: each keeps its line
