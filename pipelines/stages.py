"""The DAG of DESIGN.md: every stage with its inputs, outputs and parameters."""

from __future__ import annotations

from pathlib import Path

from pipelines.derivatives import DerivativesParams, derivatives
from pipelines.ingest import IngestParams, ingest
from pipelines.io import read_metadata
from pipelines.runner import DATASET, Output, Stage
from schemas.artifacts import DEMOS, DERIVATIVES


def ingest_stage(inputs: dict[str, Path], params: IngestParams) -> dict[str, Output]:
    result = ingest(inputs[DATASET], params)
    metadata = {
        "robot_type": result.robot_type,
        "joint_names": result.joint_names,
        "fps": result.fps,
        "kind": result.kind,
        "dataset": Path(inputs[DATASET]).name,
    }
    return {DEMOS.file: Output(result.table, metadata)}


def derivatives_stage(inputs: dict[str, Path], params: DerivativesParams) -> dict[str, Output]:
    import pyarrow.parquet as pq

    path = inputs[DEMOS.file]
    joint_names = read_metadata(path)["joint_names"]
    table, metadata = derivatives(pq.ParquetFile(path).read(), joint_names, params)
    return {DERIVATIVES.file: Output(table, metadata)}


def default_stages() -> list[Stage]:
    return [
        Stage("ingest", (DATASET,), (DEMOS.file,), ingest_stage, IngestParams()),
        Stage("derivatives", (DEMOS.file,), (DERIVATIVES.file,), derivatives_stage, DerivativesParams()),
    ]
