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

    what = "scenario"

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__(f"invalid {self.what}:\n" + "\n".join(f"  {p}" for p in problems))


class InputError(ScenarioError):
    """Invalid input beside a scenario (a measured file, a parameter to fit), by field."""

    what = "input"
