"""Problems found in a scenario or request, each naming its field."""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any

_PART = re.compile(r"\[(\d+)\]|([^.\[\]]+)")


@dataclass(frozen=True)
class Problem:
    """``path`` is the field's path as the document spells it (``bodies[1].mass``); ``where`` the
    same path with the names of the list items it passes through (``bodies[1] (payload).mass``);
    ``line`` the line of the YAML or JSON file where the field (or the nearest item holding it) is."""

    path: str
    message: str
    where: str = ""
    line: int | None = None

    def __str__(self) -> str:
        place = (self.where or self.path) + (f" (line {self.line})" if self.line else "")
        return f"{place}: {self.message}" if place else self.message


def parts(path: str) -> list[str | int]:
    """``bodies[1].mass`` as ``["bodies", 1, "mass"]``."""
    return [int(i) if i else name for i, name in _PART.findall(path)]


def located(problems: list[Problem], doc: Any, lines: dict[str, int] | None = None) -> list[Problem]:
    """``problems`` with the names of the items on their paths and, given the document's
    ``lines`` (path -> line, ``scenario.yamldoc.load``), the line of the field or of the nearest
    item that holds it (a missing field has no line of its own)."""
    out = []
    for p in problems:
        where, node, prefix, line = "", doc, "", None
        for part in parts(p.path):
            if isinstance(part, int):
                prefix += f"[{part}]"
                node = node[part] if isinstance(node, list) and 0 <= part < len(node) else None
                name = node.get("name") if isinstance(node, dict) else None
                where += f"[{part}]" + (f" ({name})" if isinstance(name, str) and name else "")
            else:
                prefix += ("." if prefix else "") + part
                node = node.get(part) if isinstance(node, dict) else None
                where += ("." if where else "") + part
            line = (lines or {}).get(prefix, line)
        out.append(replace(p, where=where if where != p.path else "", line=line))
    return out


class ScenarioError(ValueError):
    """An invalid scenario; ``problems`` lists every offending field."""

    what = "scenario"

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__(f"invalid {self.what}:\n" + "\n".join(f"  {p}" for p in problems))


class InputError(ScenarioError):
    """Invalid input beside a scenario (a measured file, a parameter to fit), by field."""

    what = "input"


class Unreadable(ScenarioError):
    """The file itself cannot be read (missing, a folder, not text): nothing in it was checked."""

    def __init__(self, path: Any, reason: str):
        super().__init__([Problem("", f"cannot read {path}: {reason}")])

    def __str__(self) -> str:
        return self.problems[0].message
