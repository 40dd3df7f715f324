"""Campaign results on disk: one parquet file per batch, assembled into ``flights.parquet``.

``DIR/batches/batch-NNNNN.parquet`` is written (atomically, ``autopilot.files``) as each
batch comes back, with the batch's fingerprint (a hash of everything its flights depend
on) in the file's metadata; ``--resume`` keeps a batch file whose fingerprint matches
and flies the rest.  ``DIR/flights.parquet`` is all batches' rows sorted by ``flight``.
"""

from __future__ import annotations

import hashlib
import io
import json
from dataclasses import fields
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from autopilot.campaign.flights import BatchTask
from autopilot.campaign.grid import FlightSpec
from autopilot.files import write_atomic
from autopilot.mission.yaml_dump import dump_mission

FINGERPRINT_KEY = b"autopilot.campaign.fingerprint"

SCHEMA = pa.schema(
    [(f.name, {"int": pa.int64(), "str": pa.string(), "float": pa.float64()}[f.type])
     for f in fields(FlightSpec)]
    + [("mission_name", pa.string()), ("completed", pa.bool_()), ("stop_reason", pa.string()),
       ("duration_s", pa.float64()), ("rms_error_m", pa.float64()),
       ("max_error_m", pa.float64()), ("itae", pa.float64()), ("saturated_s", pa.float64()),
       ("effort_tv_nm_s", pa.float64()), ("items_reached", pa.int64()),
       ("estimate_rms_error_m", pa.float64()), ("wall_s", pa.float64())])
"""Columns of a flight row: the parameters, then the metrics (units in the names)."""


def fingerprint(task: BatchTask) -> str:
    """Hash of a batch's flights and every input they depend on."""
    h = hashlib.sha256()
    used = sorted({f.mission for f in task.flights})
    h.update(json.dumps([[getattr(f, k.name) for k in fields(FlightSpec)]
                         for f in task.flights]).encode())
    for name in used:
        h.update(name.encode() + b"\0" + dump_mission(task.missions[name]).encode())
    for name in sorted(task.gains):
        h.update(name.encode() + repr(task.gains[name].as_array().tolist()).encode())
    h.update(repr(task.params).encode() + repr(task.max_time_s).encode())
    return h.hexdigest()


def batch_path(out_dir: Path, index: int) -> Path:
    """Where batch ``index``'s rows go."""
    return out_dir / "batches" / f"batch-{index:05d}.parquet"


def _table(rows: list[dict], fp: str | None = None) -> pa.Table:
    table = pa.Table.from_pylist(rows, schema=SCHEMA)
    if fp is not None:
        table = table.replace_schema_metadata({FINGERPRINT_KEY: fp.encode()})
    return table


def _write(path: Path, table: pa.Table) -> None:
    buf = io.BytesIO()
    pq.write_table(table, buf)
    write_atomic(path, buf.getvalue())


def write_batch(out_dir: Path, task: BatchTask, rows: list[dict]) -> None:
    """Save one batch's rows (atomically), stamped with its fingerprint."""
    path = batch_path(out_dir, task.index)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write(path, _table(rows, fingerprint(task)))


def read_batch(out_dir: Path, task: BatchTask) -> list[dict] | None:
    """The saved rows of a batch if its file exists and matches ``task``; else None."""
    path = batch_path(out_dir, task.index)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException):
        return None
    meta = table.schema.metadata or {}
    if meta.get(FINGERPRINT_KEY, b"").decode() != fingerprint(task):
        return None
    rows = table.to_pylist()
    if [r["flight"] for r in rows] != [f.flight for f in task.flights]:
        return None
    return rows


def write_flights(out_dir: Path, rows: list[dict]) -> Path:
    """``DIR/flights.parquet``: every row, sorted by flight number."""
    path = out_dir / "flights.parquet"
    _write(path, _table(sorted(rows, key=lambda r: r["flight"])))
    return path


def read_flights(path: str | Path) -> list[dict]:
    """The rows of a ``flights.parquet``."""
    return pq.read_table(path).to_pylist()
