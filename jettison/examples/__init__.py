"""Bundled example scenarios (YAML files beside this module) and the measured file of one."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def names() -> list[str]:
    return sorted(p.name for p in resources.files(__name__).iterdir() if p.name.endswith(".yaml"))


def files() -> list[str]:
    """Every bundled file: the scenarios and ground_test's measured histories (CSV)."""
    return sorted(p.name for p in resources.files(__name__).iterdir() if p.name.endswith((".yaml", ".csv")))


def path(name: str) -> Path:
    return Path(str(resources.files(__name__).joinpath(name)))


def summary(name: str, width: int = 100) -> str:
    """The first sentence of a bundled scenario's ``description``, at most ``width`` characters."""
    from scenario import yamldoc
    text = " ".join(str((yamldoc.load(path(name).read_text(), 4_000_000) or {}).get("description", "")).split())
    first = text.split(". ")[0].rstrip(".")
    return first if len(first) <= width else first[:width - 3].rstrip(" ,;:") + "..."
