"""Parquet files with units: field metadata ``unit`` per column and a file-level ``units`` map.

Files are written to a temporary name beside the target and renamed, so a reader never sees a
half-written table.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq


class _NoPandas:
    """A finder that has ``import pandas`` fail (first on ``sys.meta_path``, for one call)."""

    @staticmethod
    def find_spec(name: str, path: Any = None, target: Any = None) -> None:
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("pandas is kept out of this process (campaign.parquet.without_pandas)")


def without_pandas() -> bool:
    """Have pyarrow take pandas as absent in this process; True if it now does.

    pyarrow imports pandas on its first conversion of anything, to ask whether the input is a
    pandas object, and once only: 0.34 s of a worker's start, and a worker converts only numpy
    arrays and lists. So its first conversion runs with ``import pandas`` failing. The process
    then cannot call ``to_pandas``: only workers call this (``workers.preload``), and nothing on a
    worker reads a table with pandas (the report runs in the driver). Where pandas is already
    imported this does nothing.
    """
    if "pandas" in sys.modules:
        return False
    sys.meta_path.insert(0, _NoPandas)    # type: ignore[arg-type]
    try:
        pa.array([0.0])
    finally:
        sys.meta_path.remove(_NoPandas)    # type: ignore[arg-type]
    return "pandas" not in sys.modules


def table(columns: dict[str, Any], units: dict[str, str], meta: dict[str, str] | None = None,
          types: dict[str, pa.DataType] | None = None) -> pa.Table:
    """An Arrow table whose fields carry their unit, with the units map in the schema metadata."""
    types = types or {}
    fields, arrays = [], []
    for name, values in columns.items():
        arr = pa.array(values, type=types.get(name))
        fields.append(pa.field(name, arr.type, metadata={"unit": units.get(name, "")}))
        arrays.append(arr)
    md = {"units": json.dumps({n: units.get(n, "") for n in columns})}
    md.update(meta or {})
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=md))


def dictionary_columns(schema: pa.Schema) -> list[str]:
    """The columns worth Parquet's dictionary encoding: the text ones (statuses, names, warnings).

    By default Parquet tries a dictionary on every column and falls back to plain encoding when it
    grows too big, which for floats that are all different costs the most of a write: a 4096-sample
    chunk's two files took 12.8 ms with it on every column, 5.2 ms with it on text only (and
    were 15 % smaller)."""
    def leaf(name: str, t: pa.DataType) -> str | None:      # a list's values are its column "<name>.list.element"
        if pa.types.is_list(t):
            return leaf(f"{name}.list.element", t.value_type)
        return name if pa.types.is_string(t) or pa.types.is_large_string(t) else None
    return [c for f in schema if (c := leaf(f.name, f.type)) is not None]


def write(path: str | Path, tbl: pa.Table) -> Path:
    """Write atomically: a temporary file in the same folder, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(tbl, tmp, use_dictionary=dictionary_columns(tbl.schema))
    os.replace(tmp, path)
    return path


def write_pieces(path: str | Path, tables: Iterable[pa.Table]) -> Path:
    """:func:`write` of tables that arrive one by one, each a row group of the same file, so that
    one piece is in memory at a time; pieces without rows are left out (all of them: the last)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    writer, last = None, None
    try:
        for tbl in tables:
            last = tbl
            if tbl.num_rows == 0:
                continue
            if writer is None:
                writer = pq.ParquetWriter(tmp, tbl.schema, use_dictionary=dictionary_columns(tbl.schema))
            writer.write_table(tbl)
    finally:
        if writer is not None:
            writer.close()
    if writer is None:
        if last is None:
            raise ValueError(f"{path}: no table to write")
        return write(path, last)
    os.replace(tmp, path)
    return path


def digest_file(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_sealed(path: str | Path, tbl: pa.Table) -> Path:
    """:func:`write`, then the file's sha256 beside it (``<name>.sha256``, written the same way):
    a chunk file is trusted only while the two agree."""
    path = write(path, tbl)
    seal = digest_file(path)
    tmp = seal.with_name(f".{seal.name}.{os.getpid()}.tmp")
    tmp.write_text(_sha256(path))
    os.replace(tmp, seal)
    return path


def intact(path: str | Path) -> bool:
    """``path`` and its recorded sha256 exist and agree (a missing, truncated or altered file is not)."""
    path = Path(path)
    try:
        return digest_file(path).read_text().strip() == _sha256(path)
    except OSError:
        return False


def unfinished(folder: str | Path, names: tuple[str, ...], with_rows: tuple[str, ...] = ("samples", "summary")) -> str | None:
    """Why ``folder`` is not a finished campaign's: a table of ``names`` missing, not a Parquet
    table, or (those of ``with_rows``) without rows; None when every one is there."""
    folder = Path(folder)
    missing = [t for t in names if not (folder / f"{t}.parquet").exists()]
    if missing:
        return f"{folder} is not a finished campaign folder (no {', '.join(missing)})"
    for t in names:
        try:
            rows = pq.read_metadata(folder / f"{t}.parquet").num_rows
        except Exception as exc:          # noqa: BLE001 - any reader's error: the file is not a table
            return f"{folder / (t + '.parquet')}: not a Parquet table ({type(exc).__name__})"
        if t in with_rows and rows == 0:
            return f"{folder / (t + '.parquet')}: has no rows; {folder} is not a finished campaign"
    return None
