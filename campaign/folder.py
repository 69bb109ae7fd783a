"""The layout of a campaign folder: its final tables and its chunk files.

Light on purpose (no engine, no dask): the HTTP client and the API name the tables from here.
"""

from __future__ import annotations

from pathlib import Path

TABLES = ("inputs", "samples", "summary", "probabilities", "sensitivity", "histories")
# written when the scenario asks for them: sobol with ``sensitivity: {method: sobol}`` (SPEC 15)
OPTIONAL_TABLES = ("sobol",)


def tables_of(request: dict) -> tuple[str, ...]:
    """The tables a finished campaign of the scenario document ``request`` holds."""
    return tables(bool(request.get("sensitivity")))


def tables(sensitivity: bool) -> tuple[str, ...]:
    """The tables a finished campaign holds, with or without a sensitivity study."""
    return TABLES + (("sobol",) if sensitivity else ())


def chunk_dir(out: Path, design_key: str) -> Path:
    """Where the chunk files of one design (``campaign.chunk.design_key``) live."""
    return out / "chunks" / design_key


def chunk_files(folder: Path, start: int, stop: int) -> tuple[Path, Path]:
    """The ``inputs`` and ``samples`` files of the chunk of samples ``[start, stop)``."""
    return folder / f"inputs-{start:09d}-{stop:09d}.parquet", folder / f"samples-{start:09d}-{stop:09d}.parquet"
