"""How the headline numbers are written (light: the CLI's client commands use it)."""

from __future__ import annotations

from typing import Any


def fmt(v: Any) -> str:
    """4 significant digits; n/a for a missing value."""
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    return f"{v:.4g}" if isinstance(v, float) else str(v)
