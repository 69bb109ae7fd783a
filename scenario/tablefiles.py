"""Aerodynamic tables kept in CSV or Parquet files beside a scenario, inlined when it is loaded.

A file holds one row per grid point and one column per axis (``mach``, ``alpha_deg``, ... ,
``dx``, ...) and per coefficient (``CA`` ... ``Cn``). The grid must be complete (every combination
of the axes' values exactly once) and its values finite. Paths are relative to the scenario file,
and a table is read only from the scenario's own folder or below it (a scenario from elsewhere
must not read ``/proc/self/environ``); a file that cannot be read or parsed is reported by its
field and its path, never by quoting what it holds. The REST API takes documents only, so there
tables arrive inline.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenario import files
from scenario.problems import Problem, ScenarioError
from scenario.schema import AERO_COEFFICIENTS, FLIGHT_AXES, POSE_AXES


class TableError(ValueError):
    """A table file's problem, in words that quote none of its contents."""


def read_table(path: Path, allowed_axes: tuple[str, ...]) -> dict[str, Any]:
    """``{"axes": ..., "coefficients": ...}`` of a table file (TableError naming the problem)."""
    kind = "Parquet" if path.suffix.lower() in (".parquet", ".pq") else "CSV"
    try:
        files.regular(path)            # a pipe would block the reader, a device never end
        df = pd.read_parquet(path) if kind == "Parquet" else pd.read_csv(path)
    except OSError as exc:
        raise TableError(f"cannot be read ({exc.strerror or 'I/O error'})") from None
    except Exception:                      # noqa: BLE001 - a parser's message may quote the file
        raise TableError(f"cannot be parsed as a {kind} table") from None
    return _grid(df, allowed_axes)


def _grid(df: pd.DataFrame, allowed_axes: tuple[str, ...]) -> dict[str, Any]:
    unknown = [c for c in df.columns if c not in allowed_axes and c not in AERO_COEFFICIENTS]
    if unknown:
        raise TableError(f"{len(unknown)} unknown column(s) (axes: {', '.join(allowed_axes)}; coefficients: "
                         f"{', '.join(AERO_COEFFICIENTS)})")
    axes = [c for c in df.columns if c in allowed_axes]
    coefs = [c for c in df.columns if c in AERO_COEFFICIENTS]
    if not axes or not coefs:
        raise TableError("needs at least one axis column and one coefficient column")
    try:
        values = df.to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise TableError("values must be numbers") from None
    if not np.all(np.isfinite(values)):
        raise TableError("values must be finite")
    grids = {a: np.unique(df[a].to_numpy(float)) for a in axes}
    shape = tuple(len(g) for g in grids.values())
    if len(df) != int(np.prod(shape)) or df.duplicated(subset=axes).any():
        raise TableError(f"not a complete grid: {len(df)} rows for {' x '.join(map(str, shape))} axis values")
    ordered = df.sort_values(axes, kind="stable")
    return {"axes": {a: g.tolist() for a, g in grids.items()},
            "coefficients": {c: ordered[c].to_numpy(float).reshape(shape).tolist() for c in coefs}}


def inline(doc: Any, base: Path) -> Any:
    """``doc`` with every aero table ``file`` replaced by its inline axes and coefficients."""
    if not isinstance(doc, dict) or not isinstance(doc.get("bodies"), list):
        return doc
    problems = []
    for i, body in enumerate(doc["bodies"]):
        aero = body.get("aero") if isinstance(body, dict) else None
        if not isinstance(aero, dict):
            continue
        for kind, allowed in (("free", FLIGHT_AXES), ("interaction", FLIGHT_AXES + POSE_AXES)):
            table = aero.get(kind)
            if not isinstance(table, dict) or not isinstance(table.get("file"), str):
                continue
            where = f"bodies[{i}].aero.{kind}.file"
            if "\0" in table["file"]:
                problems.append(Problem(where, "the file name holds a NUL character"))
                continue
            path = (base / table["file"]).resolve()
            if not path.is_relative_to(base.resolve()):
                problems.append(Problem(where, f"{table['file']}: outside the scenario's folder (tables are read from"
                                               " it or below it only)"))
                continue
            try:
                read = read_table(path, allowed)
            except TableError as exc:
                problems.append(Problem(where, f"{table['file']}: {exc}"))
                continue
            aero[kind] = {k: v for k, v in table.items() if k != "file"} | read
    if problems:
        raise ScenarioError(problems)
    return doc
