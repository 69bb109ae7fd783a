"""Jettison: Monte-Carlo stage-separation risk analysis.

The Python API (``jettison.load``, ``override``, ``simulate``, ``run``, ``open_campaign``,
``report``, ``example``) is :mod:`jettison.analysis`; it is imported on first use, so that the
command line's light commands (``--help``, ``status``) load neither the engine nor dask.
"""

from __future__ import annotations

from typing import Any

from core import __version__

_API = ("Campaign", "Nominal", "Scenario", "ScenarioError", "example", "load", "open_campaign", "override",
        "report", "run", "simulate", "warm")
__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        from jettison import analysis
        return getattr(analysis, name)
    raise AttributeError(f"module 'jettison' has no attribute {name!r}")
