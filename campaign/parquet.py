"""Parquet files with units: field metadata ``unit`` per column and a file-level ``units`` map.

Files are written to a temporary name beside the target and renamed, so a reader never sees a
half-written table.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq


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


def write(path: str | Path, tbl: pa.Table) -> Path:
    """Write atomically: a temporary file in the same folder, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(tbl, tmp)
    os.replace(tmp, path)
    return path
