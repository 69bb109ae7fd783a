"""Problems found in a scenario or request, each naming its field."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message


class ScenarioError(ValueError):
    """An invalid scenario; ``problems`` lists every offending field."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("invalid scenario:\n" + "\n".join(f"  {p}" for p in problems))
