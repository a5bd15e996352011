"""python -m bench.real_segmentation: the segmenter's candidates against the labelled
reach-to-grasp markers of the real recordings (../shared/real/reach_to_grasp).

The whole real set is imported once (pipelines.import_tracked, default parameters) into a
temporary folder, or the import `make import-real` left under build/reach_to_grasp is reused
when it is present and complete. The DAG of pipelines.stages.default_stages() then runs up to
`segment` with its default parameters. Per movement:

* whether segmentation ran: the movement was imported, and its demo has at least one begin and
  one end candidate (every failure is counted with its reason);
* a hit: a begin candidate within TOLERANCE_S of the labelled onset AND an end candidate within
  TOLERANCE_S of the labelled end (and begin alone, end alone);
* the signed offsets (candidate - label) of the begin nearest the onset and of the end nearest
  the labelled end.

Labels (labels.parquet, source `Time` base) map to episode time by subtracting the movement's
`time_offset_s` (meta/import_report.parquet). They are read here only, for evaluation; the
pipeline never sees them and its parameters are not tuned to them. The README says the labels
come about 0.15-0.25 s after the wrist starts to move, so a negative median begin offset of
that size is expected: it is reported, not corrected.

The candidate set is over-complete (several thresholds, two refinements per crossing), so a
hit rate means little without the density of candidates: the baseline column gives the same
figure against another movement's labels (labels rotated by one movement, same participant and
object size), i.e. what the candidate density alone would score.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from bench.table import print_table

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real" / "reach_to_grasp"
CACHED_IMPORT = ROOT / "build" / "reach_to_grasp"  # where `make import-real` writes
TOLERANCE_S = 0.3


# ---------------------------------------------------------------- matching (pure)


@dataclass(frozen=True)
class Match:
    """One movement's candidates against its labels (episode time [s]).

    ran: segmentation gave at least one begin and one end; reason: why not ("" when it ran);
    begin_offset / end_offset: nearest begin - onset, nearest end - labelled end (NaN when
    there is no candidate of that kind); begin_hit / end_hit: |offset| <= tolerance."""

    movement: str
    participant: str
    object_size: str
    ran: bool
    reason: str
    n_begins: int
    n_ends: int
    begin_offset: float
    end_offset: float
    begin_hit: bool
    end_hit: bool

    @property
    def hit(self) -> bool:
        return self.begin_hit and self.end_hit


def nearest_offset(times: np.ndarray, label: float) -> float:
    """Signed offset (candidate - label) of the candidate nearest `label`; NaN when none.
    On a tie the earlier candidate wins."""
    times = np.sort(np.asarray(times, dtype=float))
    if len(times) == 0 or not np.isfinite(label):
        return float("nan")
    d = times - label
    return float(d[np.argmin(np.abs(d))])


def match_movement(
    movement: str,
    begins: np.ndarray,
    ends: np.ndarray,
    onset: float,
    end: float,
    tolerance: float = TOLERANCE_S,
    participant: str = "",
    object_size: str = "",
) -> Match:
    """Match one movement's begin / end candidates against its labelled onset and end (all in
    the same time base [s])."""
    begins, ends = np.asarray(begins, dtype=float), np.asarray(ends, dtype=float)
    bo, eo = nearest_offset(begins, onset), nearest_offset(ends, end)
    ran = len(begins) > 0 and len(ends) > 0
    reason = "" if ran else ("no begin and no end candidate" if len(begins) == len(ends) == 0 else "no begin candidate" if len(begins) == 0 else "no end candidate")
    return Match(
        movement, participant, object_size, ran, reason, len(begins), len(ends), bo, eo,
        bool(np.isfinite(bo) and abs(bo) <= tolerance), bool(np.isfinite(eo) and abs(eo) <= tolerance),
    )


def failed(movement: str, reason: str, participant: str = "", object_size: str = "") -> Match:
    """A movement on which segmentation did not run (rejected at import, or the stage failed)."""
    nan = float("nan")
    return Match(movement, participant, object_size, False, reason, 0, 0, nan, nan, False, False)


@dataclass(frozen=True)
class Summary:
    n: int  # movements
    n_ran: int
    both: float  # fraction of all n movements (a failure counts as a miss)
    begin: float
    end: float
    median_begin_offset: float  # over movements with a begin candidate [s]
    median_end_offset: float
    median_n_begins: float  # candidates per movement (over those that ran)
    median_n_ends: float


def summarize(matches: list[Match]) -> Summary:
    n = len(matches)
    if n == 0:
        nan = float("nan")
        return Summary(0, 0, nan, nan, nan, nan, nan, nan, nan)
    bo = np.array([m.begin_offset for m in matches], float)
    eo = np.array([m.end_offset for m in matches], float)
    ran = [m for m in matches if m.ran]

    def med(x: np.ndarray) -> float:
        x = x[np.isfinite(x)]
        return float(np.median(x)) if len(x) else float("nan")

    return Summary(
        n,
        len(ran),
        sum(m.hit for m in matches) / n,
        sum(m.begin_hit for m in matches) / n,
        sum(m.end_hit for m in matches) / n,
        med(bo),
        med(eo),
        float(np.median([m.n_begins for m in ran])) if ran else float("nan"),
        float(np.median([m.n_ends for m in ran])) if ran else float("nan"),
    )


# ---------------------------------------------------------------- import, DAG, evaluation


def _movement_ids(keypoints: Path) -> set[str]:
    return set(pq.read_table(keypoints, columns=["movement"]).column("movement").to_pylist())


def cached_import_is_complete(root: Path, source: Path = REAL) -> bool:
    """The import under `root` is whole (the importer renames it into place only when done),
    covers every movement of the source, and is newer than the source and the importer."""
    from pipelines.import_tracked import ADVERBS, IMPORT_REPORT, KEYPOINTS_FILE

    info, report, adverbs = root / "meta" / "info.json", root / IMPORT_REPORT, root / ADVERBS
    if not (info.is_file() and report.is_file() and adverbs.is_file()):
        return False
    keypoints = source / KEYPOINTS_FILE
    built = min(p.stat().st_mtime for p in (info, report, adverbs))
    importer = ROOT / "pipelines" / "import_tracked.py"
    if built < max(keypoints.stat().st_mtime, importer.stat().st_mtime):
        return False
    rep = pq.read_table(report).to_pydict()
    if set(rep["movement"]) != _movement_ids(keypoints):
        return False
    n_accepted = sum(rep["accepted"])
    return json.loads(info.read_text()).get("total_episodes") == n_accepted


def read_labels(source: Path = REAL) -> dict[str, tuple[float, float]]:
    lab = pq.read_table(source / "labels.parquet").to_pydict()
    return {m: (float(o), float(e)) for m, o, e in zip(lab["movement"], lab["rtg_onset_s"], lab["rtg_end_s"])}


def evaluate(dataset: Path, out_dir: Path, source: Path = REAL, tolerance: float = TOLERANCE_S, rotate: int = 0) -> tuple[list[Match], dict]:
    """Run the DAG on `dataset` up to `segment` (into `out_dir`) and match every movement of
    the import report. `rotate` > 0 matches each movement against the labels of the movement
    `rotate` places later among those of the same participant and object size (a baseline).
    Returns the matches and facts of the run (seconds, warnings)."""
    from pipelines.import_tracked import IMPORT_REPORT
    from pipelines.runner import run
    from pipelines.stages import default_stages
    from schemas.artifacts import CANDIDATES

    report = pq.read_table(dataset / IMPORT_REPORT).to_pydict()
    labels = read_labels(source)
    facts: dict = {"warnings": []}
    t0 = time.perf_counter()
    try:
        run(default_stages(), dataset, out_dir, stop="segment")
        error = ""
    except Exception as exc:  # every movement then fails with this reason
        error = f"the DAG failed: {type(exc).__name__}: {exc}"
    facts["dag_s"] = time.perf_counter() - t0
    cand: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if not error:
        from pipelines.io import read_metadata

        c = pq.read_table(out_dir / CANDIDATES.file).to_pydict()
        demo, kind, t = np.asarray(c["demo"]), np.asarray(c["kind"]), np.asarray(c["t"], float)
        for k in np.unique(demo):
            cand[int(k)] = (t[(demo == k) & (kind == "begin")], t[(demo == k) & (kind == "end")])
        facts["warnings"] = list(read_metadata(out_dir / CANDIDATES.file).get("warnings", []))
    groups: dict[tuple[str, str], list[str]] = {}
    for m, p, s in zip(report["movement"], report["participant"], report["object_size"]):
        groups.setdefault((p, s), []).append(m)
    partner = {}
    for ms in groups.values():
        ms = sorted(ms)
        for i, m in enumerate(ms):
            partner[m] = ms[(i + rotate) % len(ms)]
    matches = []
    facts["labels_outside"] = 0  # labels outside the episode's span (trimmed at import)
    for i, m in enumerate(report["movement"]):
        p, s = report["participant"][i], report["object_size"][i]
        if not report["accepted"][i]:
            matches.append(failed(m, f"rejected at import: {report['reason'][i]}", p, s))
            continue
        if error:
            matches.append(failed(m, error, p, s))
            continue
        if m not in labels or partner[m] not in labels:
            matches.append(failed(m, "no label", p, s))
            continue
        j = report["movement"].index(partner[m])
        onset, end = labels[partner[m]]
        offset = report["time_offset_s"][j]
        if rotate == 0 and (onset - offset < 0 or end - offset > report["duration_s"][j]):
            facts["labels_outside"] += 1
        b, e = cand.get(int(report["episode_index"][i]), (np.empty(0), np.empty(0)))
        matches.append(match_movement(m, b, e, onset - offset, end - offset, tolerance, p, s))
    return matches, facts


def _fmt(s: Summary) -> str:
    return (
        f"both {s.both:.1%}, begin {s.begin:.1%}, end {s.end:.1%}; median offset begin {s.median_begin_offset:+.3f} s, "
        f"end {s.median_end_offset:+.3f} s; ran {s.n_ran}/{s.n}; median candidates {s.median_n_begins:.0f} b / {s.median_n_ends:.0f} e"
    )


def _base(s: Summary) -> str:
    return f"baseline (another movement's labels): both {s.both:.1%}, begin {s.begin:.1%}, end {s.end:.1%}"


def rows(source: Path = REAL) -> list[tuple[str, str, str]]:
    from pipelines.import_tracked import import_tracked

    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="real_segmentation_") as tmp:
        tmp = Path(tmp)
        if cached_import_is_complete(CACHED_IMPORT, source):
            dataset, how = CACHED_IMPORT, f"reused {CACHED_IMPORT.relative_to(ROOT)}"
            t_import = 0.0
        else:
            dataset = tmp / "reach_to_grasp"
            t0 = time.perf_counter()
            import_tracked(source, dataset)
            t_import = time.perf_counter() - t0
            how = f"imported in {t_import:.1f} s"
        matches, facts = evaluate(dataset, tmp / "artifacts", source)
        base, _ = evaluate(dataset, tmp / "artifacts", source, rotate=1)  # segment is cached: only re-matched
    total = time.perf_counter() - t_start
    out = []
    s, b = summarize(matches), summarize(base)
    failures = Counter(m.reason for m in matches if not m.ran)
    out.append(("real reach-to-grasp: segmentation ran", f"{s.n_ran}/{s.n} movements", "goal: all"))
    for reason, n in sorted(failures.items()):
        out.append((f"  failed: {reason}", f"{n}", "-"))
    out.append(("  labels outside their episode (trimmed at import)", f"{facts['labels_outside']}", "-"))
    out.append((f"real reach-to-grasp: within {TOLERANCE_S:.1f} s of the labels, all", _fmt(s), _base(b)))
    for key, name in (("participant", "participant"), ("object_size", "object size")):
        for value in sorted({getattr(m, key) for m in matches}):
            sub = summarize([m for m in matches if getattr(m, key) == value])
            subb = summarize([m for m in base if getattr(m, key) == value])
            out.append((f"  {name} {value}", _fmt(sub), _base(subb)))
    out.append(("  note", "labels come ~0.15-0.25 s after motion onset (README): a negative begin offset of that size is expected", "not tuned to"))
    out.append(("real reach-to-grasp: wall time", f"{total:.1f} s ({how}; DAG to segment {facts['dag_s']:.1f} s)", "-"))
    return out


def main() -> int:
    if not (REAL / "keypoints.parquet").is_file():
        print(f"real recordings not present at {REAL}: nothing to measure")
        return 0
    out = rows()
    print_table(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
