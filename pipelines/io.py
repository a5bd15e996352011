"""Artifact I/O: atomic, deterministic parquet writes and content hashes."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

METADATA_KEY = b"skill_metadata"


def arrow_of(values: np.ndarray, dtype: pa.DataType) -> pa.Array:
    """A numpy vector as an arrow array of `dtype`, zero-copy (pa.array would import pandas)."""
    np_dtype = {pa.float64(): np.float64, pa.float32(): np.float32, pa.int32(): np.int32, pa.int64(): np.int64}[dtype]
    values = np.ascontiguousarray(values, dtype=np_dtype)
    return pa.Array.from_buffers(dtype, len(values), [None, pa.py_buffer(values)])


def write_parquet_atomic(table: pa.Table, path: Path, metadata: dict | None = None) -> Path:
    """Write `table` to `path` through a temporary file and a rename: never half-written.

    `metadata` (JSON-serialisable) goes into the file's schema metadata under 'skill_metadata'.
    The bytes depend only on the table and the metadata (no timestamps): reruns are identical.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if metadata is not None:
        existing = dict(table.schema.metadata or {})
        existing[METADATA_KEY] = json.dumps(metadata, sort_keys=True).encode()
        table = table.replace_schema_metadata(existing)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        pq.write_table(table, tmp, compression="zstd")
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_text_atomic(text: str, path: Path) -> Path:
    """Write UTF-8 text through a temporary file and a rename: a reader never sees half a file,
    and a failed write leaves no temporary behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_metadata(path: Path) -> dict:
    """The 'skill_metadata' dict of a parquet artifact ({} when absent)."""
    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(METADATA_KEY)
    return json.loads(raw) if raw else {}


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def tree_digest(root: Path) -> str:
    """Digest of every file under `root` (relative names and contents), in sorted order."""
    root = Path(root)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        h.update(str(p.relative_to(root)).encode())
        h.update(file_digest(p).encode())
    return h.hexdigest()
