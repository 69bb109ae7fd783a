"""Aerodynamic tables kept in CSV or Parquet files beside a scenario, inlined when it is loaded.

A file holds one row per grid point and one column per axis (``mach``, ``alpha_deg``, ... ,
``dx``, ...) and per coefficient (``CA`` ... ``Cn``). The grid must be complete (every combination
of the axes' values exactly once) and its values finite. Paths are relative to the scenario file.
The REST API takes documents only, so there tables arrive inline.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenario.problems import Problem, ScenarioError
from scenario.schema import AERO_COEFFICIENTS, FLIGHT_AXES, POSE_AXES


def read_table(path: Path, allowed_axes: tuple[str, ...]) -> dict[str, Any]:
    """``{"axes": ..., "coefficients": ...}`` of a table file (ValueError naming the problem)."""
    df = pd.read_parquet(path) if path.suffix.lower() in (".parquet", ".pq") else pd.read_csv(path)
    unknown = [c for c in df.columns if c not in allowed_axes and c not in AERO_COEFFICIENTS]
    if unknown:
        raise ValueError(f"unknown columns {unknown} (axes: {', '.join(allowed_axes)}; coefficients: "
                         f"{', '.join(AERO_COEFFICIENTS)})")
    axes = [c for c in df.columns if c in allowed_axes]
    coefs = [c for c in df.columns if c in AERO_COEFFICIENTS]
    if not axes or not coefs:
        raise ValueError("needs at least one axis column and one coefficient column")
    values = df.to_numpy(dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError("values must be finite")
    grids = {a: np.unique(df[a].to_numpy(float)) for a in axes}
    shape = tuple(len(g) for g in grids.values())
    if len(df) != int(np.prod(shape)) or df.duplicated(subset=axes).any():
        raise ValueError(f"not a complete grid: {len(df)} rows for {' x '.join(map(str, shape))} axis values")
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
            path = (base / table["file"]).resolve()
            try:
                read = read_table(path, allowed)
            except (OSError, ValueError, KeyError) as exc:
                problems.append(Problem(where, f"{table['file']}: {exc}"))
                continue
            aero[kind] = {k: v for k, v in table.items() if k != "file"} | read
    if problems:
        raise ScenarioError(problems)
    return doc
