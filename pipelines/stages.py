"""The DAG of DESIGN.md: every stage with its inputs, outputs and parameters.

Each `*_stage` function reads its input artifacts, calls the stage's pure function and returns
its outputs; the runner writes them. Nothing here computes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipelines.align import AlignParams, align
from pipelines.derivatives import DerivativesParams, derivatives
from pipelines.fit import skill_metadata
from pipelines.ingest import IngestParams, ingest
from pipelines.objectivity import objectivity
from pipelines.io import arrow_of, read_metadata
from pipelines.runner import DATASET, Output, Stage
from pipelines.segment import SegmentParams, candidates
from pipelines.select import DemoCandidates, SelectParams, greedy_chain, select
from schemas.artifacts import (
    ALIGNED,
    ALIGNMENT,
    CANDIDATES,
    CANONICAL,
    CHOICES,
    DEMOS,
    DERIVATIVES,
    EVALUATION,
    MARKERS,
    METRICS_FILE,
    OBJECTIVITY,
    SKILL_EXEMPLARS,
    SKILL_OBJECTIVITY,
    SKILL_TIMING,
)
from schemas.dataset import ROBOT_URDF, numpy_of
from schemas.errors import InvalidInput, Problem


def _read(path: Path) -> pa.Table:
    return pq.ParquetFile(path).read()


def ingest_stage(inputs: dict[str, Path], params: IngestParams) -> dict[str, Output]:
    result = ingest(inputs[DATASET], params)
    metadata = {
        "robot_type": result.robot_type,
        "joint_names": result.joint_names,
        "fps": result.fps,
        "kind": result.kind,
        "dataset": Path(inputs[DATASET]).name,
        "object_point_source": {str(k): v for k, v in (result.object_sources or {}).items()},
    }
    urdf = Path(inputs[DATASET]) / ROBOT_URDF
    if urdf.is_file():
        metadata["robot_urdf"] = urdf.read_text()  # the dataset's own robot travels with the skill
    return {DEMOS.file: Output(result.table, metadata)}


def derivatives_stage(inputs: dict[str, Path], params: DerivativesParams) -> dict[str, Output]:
    path = inputs[DEMOS.file]
    joint_names = read_metadata(path)["joint_names"]
    table, metadata = derivatives(_read(path), joint_names, params)
    return {DERIVATIVES.file: Output(table, metadata)}


def segment_stage(inputs: dict[str, Path], params: SegmentParams) -> dict[str, Output]:
    table, metadata = candidates(_read(inputs[DEMOS.file]), _read(inputs[DERIVATIVES.file]), params)
    return {CANDIDATES.file: Output(table, metadata)}


def selection_signal(demos: dict[str, np.ndarray], der: dict[str, np.ndarray], rows: np.ndarray, source: str) -> np.ndarray:
    """The channels compared between demos (T, 3): speed, distance from the demo's start
    position and distance to its object point. All three are blind to the direction of
    travel, so demos whose object points lie in different directions still compare. Each is
    divided by its standard deviation over the demo."""
    prefix = "cmd_ee" if source == "cmd_ee" else "ee"
    v = np.stack([der[f"v_{prefix}_{a}"][rows] for a in "xyz"], axis=1)
    x = np.stack([demos[f"{prefix}_{a}"][rows] for a in "xyz"], axis=1)
    O = np.array([demos[f"O_{a}"][rows][0] for a in "xyz"])
    to_object = np.linalg.norm(x - O, axis=1) if np.all(np.isfinite(O)) else np.zeros(len(x))
    channels = np.stack([np.linalg.norm(v, axis=1), np.linalg.norm(x - x[0], axis=1), to_object], axis=1)
    scale = channels.std(axis=0)
    return channels / np.where(scale > 0, scale, 1.0)  # one unit per channel: m/s and m weigh alike


def select_stage(inputs: dict[str, Path], params: SelectParams) -> dict[str, Output]:
    demos_t, der_t, cand_t = _read(inputs[DEMOS.file]), _read(inputs[DERIVATIVES.file]), _read(inputs[CANDIDATES.file])
    cand_meta = read_metadata(inputs[CANDIDATES.file])
    names = ("demo", "t", "ee_x", "ee_y", "ee_z", "cmd_ee_x", "cmd_ee_y", "cmd_ee_z", "O_x", "O_y", "O_z")
    d = {n: numpy_of(demos_t.column(n)) for n in names}
    der = {n: numpy_of(der_t.column(n)) for n in der_t.column_names if n.startswith("v_")}
    c_demo, c_t = numpy_of(cand_t.column("demo")), numpy_of(cand_t.column("t"))
    c_kind = np.asarray(cand_t.column("kind").to_pylist())
    warnings = list(cand_meta.get("warnings", []))
    usable = []
    for k in np.unique(d["demo"]):
        rows = d["demo"] == k
        b = np.sort(c_t[(c_demo == k) & (c_kind == "begin")])
        e = np.sort(c_t[(c_demo == k) & (c_kind == "end")])
        if len(b) == 0 or len(e) == 0:
            warnings.append(f"demo {int(k)} left out: it has no candidate segment")
            continue
        t = d["t"][rows]
        signal = selection_signal(d, der, rows, cand_meta["source"])
        usable.append(DemoCandidates(int(k), t, signal, np.clip(b, 0, t[-1]), np.clip(e, 0, t[-1]), activity=np.linalg.norm(np.stack([der[f"v_{'cmd_ee' if cand_meta['source'] == 'cmd_ee' else 'ee'}_{a}"][rows] for a in "xyz"], axis=1), axis=1)))
    if not usable:
        raise InvalidInput(Problem(str(inputs[CANDIDATES.file]), "no demo has a candidate segment: nothing moves above the MSV threshold, nothing to learn"))
    if len(usable) == 1:
        only = usable[0]
        warnings.append(f"only demo {only.demo} has candidates: its candidates are taken as chosen, nothing to compare them with")
        markers = {only.demo: greedy_chain(only.begins, only.ends)}  # never overlapping: b1 < e1 < b2 < ...
        choices = []
        n_segments = len(markers[only.demo])
    else:
        selection = select(usable, params)
        markers, choices, n_segments = selection.markers, selection.choices, selection.n_segments
        warnings += selection.warnings
    m_rows = [(dm, s, b, e) for dm in sorted(markers) for s, (b, e) in enumerate(markers[dm])]
    markers_table = pa.Table.from_arrays(
        [
            arrow_of(np.asarray([r[0] for r in m_rows], np.int32), pa.int32()),
            arrow_of(np.asarray([r[1] for r in m_rows], np.int32), pa.int32()),
            arrow_of(np.asarray([r[2] for r in m_rows], float), pa.float64()),
            arrow_of(np.asarray([r[3] for r in m_rows], float), pa.float64()),
        ],
        schema=MARKERS.arrow_schema([]),
    )
    index: dict[int, int] = {}
    c_rows = []
    for ch in choices:
        index[ch.demo] = index.get(ch.demo, -1) + 1
        text = " ".join(f"{x:.4f}" for pair in zip(ch.begins, ch.ends) for x in pair)
        c_rows.append((ch.demo, index[ch.demo], len(ch.begins), text, ch.score, ch.chosen))
    choices_table = pa.Table.from_arrays(
        [
            arrow_of(np.asarray([r[0] for r in c_rows], np.int32), pa.int32()),
            arrow_of(np.asarray([r[1] for r in c_rows], np.int32), pa.int32()),
            arrow_of(np.asarray([r[2] for r in c_rows], np.int32), pa.int32()),
            pa.array([r[3] for r in c_rows], pa.string()),
            arrow_of(np.asarray([r[4] for r in c_rows], float), pa.float64()),
            pa.array([r[5] for r in c_rows], pa.bool_()),
        ],
        schema=CHOICES.arrow_schema([]),
    )
    meta = {"n_segments": n_segments, "mode": params.mode, "warnings": warnings, "demos_used": sorted(markers)}
    return {MARKERS.file: Output(markers_table, meta), CHOICES.file: Output(choices_table, meta)}


def align_stage(inputs: dict[str, Path], params: AlignParams) -> dict[str, Output]:
    demos_path = inputs[DEMOS.file]
    joint_names = read_metadata(demos_path)["joint_names"]
    results = align(_read(demos_path), _read(inputs[MARKERS.file]), joint_names, params)
    return {name: Output(table, meta) for name, (table, meta) in results.items()}


def objectivity_stage(inputs: dict[str, Path], params: None) -> dict[str, Output]:
    table, meta = objectivity(_read(inputs[ALIGNED.file]))
    return {OBJECTIVITY.file: Output(table, meta)}


def fit_stage(inputs: dict[str, Path], params: None) -> dict[str, Output]:
    meta = skill_metadata(_read(inputs[DEMOS.file]), read_metadata(inputs[DEMOS.file]))
    meta["alignment"] = read_metadata(inputs[ALIGNED.file])
    return {
        SKILL_EXEMPLARS.file: Output(_read(inputs[ALIGNED.file]), meta),
        SKILL_OBJECTIVITY.file: Output(_read(inputs[OBJECTIVITY.file]), read_metadata(inputs[OBJECTIVITY.file])),
        SKILL_TIMING.file: Output(_read(inputs[ALIGNMENT.file]), read_metadata(inputs[ALIGNMENT.file])),
    }


def evaluate_stage(inputs: dict[str, Path], params: None) -> dict[str, Output]:
    from pipelines.evaluate_stage import evaluate

    artifacts = Path(inputs[DEMOS.file]).parent
    table, meta, metrics = evaluate(inputs[DATASET], artifacts)
    return {EVALUATION.file: Output(table, meta), METRICS_FILE: Output(None, metrics)}


def default_params(mode: str = "default") -> tuple[SegmentParams, SelectParams, AlignParams]:
    """The time analysis's parameters of a mode: 'thesis' (SPEC sections 4-6 exactly) or
    'default' (ours: every beyond-thesis option that measurement showed better)."""
    if mode == "thesis":
        return SegmentParams(mode="thesis"), SelectParams(mode="thesis"), AlignParams(peak_knots=False)
    return SegmentParams(), SelectParams(mode="default", n_segments="auto", joint=True), AlignParams()


def default_stages(
    mode: str = "default",
    segment: SegmentParams | None = None,
    selection: SelectParams | None = None,
    alignment: AlignParams | None = None,
) -> list[Stage]:
    """The DAG; `mode` sets the time analysis, and explicit parameters override it."""
    seg, sel, ali = default_params(mode)
    return [
        Stage("ingest", (DATASET,), (DEMOS.file,), ingest_stage, IngestParams()),
        Stage("derivatives", (DEMOS.file,), (DERIVATIVES.file,), derivatives_stage, DerivativesParams()),
        Stage("segment", (DEMOS.file, DERIVATIVES.file), (CANDIDATES.file,), segment_stage, segment or seg),
        Stage("select", (DEMOS.file, DERIVATIVES.file, CANDIDATES.file), (MARKERS.file, CHOICES.file), select_stage, selection or sel),
        Stage("align", (DEMOS.file, MARKERS.file), (ALIGNMENT.file, ALIGNED.file, CANONICAL.file), align_stage, alignment or ali),
        Stage("objectivity", (ALIGNED.file,), (OBJECTIVITY.file,), objectivity_stage),
        Stage(
            "fit",
            (DEMOS.file, ALIGNED.file, ALIGNMENT.file, OBJECTIVITY.file),
            (SKILL_EXEMPLARS.file, SKILL_OBJECTIVITY.file, SKILL_TIMING.file),
            fit_stage,
        ),
        Stage(
            "evaluate",
            (DATASET, DEMOS.file, DERIVATIVES.file, CANDIDATES.file, MARKERS.file, ALIGNED.file, CANONICAL.file, SKILL_EXEMPLARS.file, SKILL_OBJECTIVITY.file, SKILL_TIMING.file),
            (EVALUATION.file, METRICS_FILE),
            evaluate_stage,
        ),
    ]
