"""The Python API: what the command line does, as functions a notebook calls.

Load a scenario (a file, YAML or JSON text, a mapping, a bundled example), change some of its
values, run its nominal case or a whole campaign, and read the tables as pandas DataFrames or
Arrow tables::

    import jettison

    sc = jettison.load(jettison.example("stage_skirt"))
    sc = jettison.override(sc, {"forces.spring_4.preload": 3000.0}, samples=200, seed=1)
    nominal = jettison.simulate(sc)
    campaign = jettison.run(sc, "out/stage_skirt")
    campaign.frame("samples")          # pandas
    campaign.report()                  # out/stage_skirt/report.html

Every function raises :class:`jettison.ScenarioError` for a scenario it refuses; its
``problems`` name each field, as the command line does.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scenario.problems import Problem, ScenarioError
from scenario.schema import Scenario

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

    from campaign.progress import Progress

__all__ = ["Campaign", "Nominal", "Scenario", "ScenarioError", "example", "load", "open_campaign", "override",
           "report", "run", "simulate", "warm"]

COMPILING = "compiling the simulation kernel (once per installation: about a minute and a half on 2 free cores)"


def _limits() -> dict[str, float]:
    from service.settings import Settings
    return Settings.from_env().limits()


def example(name: str) -> Path:
    """The path of a bundled example scenario, by its name with or without ``.yaml``
    (``jettison examples --list`` names them)."""
    from jettison import examples
    file = name if name.endswith(".yaml") else f"{name}.yaml"
    if file not in examples.names():
        raise ScenarioError([Problem("", f"no bundled example {name!r} (examples: {', '.join(examples.names())})")])
    return examples.path(file)


def load(source: str | Path | Mapping[str, Any] | Scenario) -> Scenario:
    """A validated scenario from a file path, YAML or JSON text, a mapping, or a scenario.

    A path's table files (``file:``) are read relative to its folder, those of a text relative to
    the working folder. The limits are the service's (``JETTISON_MAX_*``).
    """
    from scenario import yamldoc
    from scenario.validation import MAX_DOCUMENT_BYTES, validate, validate_located
    from scenario.validation import load as load_file
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        return validate(dict(source), **_limits())
    text = str(source)
    if isinstance(source, Path) or ("\n" not in text and not text.lstrip().startswith("{")):
        return load_file(source, **_limits())
    lines: dict[str, int] = {}
    try:
        doc = yamldoc.load(text, MAX_DOCUMENT_BYTES, lines)     # JSON text is YAML too
    except Exception as exc:          # noqa: BLE001 - yaml's and the size check's errors, by field
        raise ScenarioError([Problem("", f"cannot parse the scenario text: {exc}")]) from None
    from scenario.tablefiles import inline
    return validate_located(inline(doc, Path.cwd()), lines, **_limits())


def override(sc: Scenario | str | Path | Mapping[str, Any], values: Mapping[str, Any] | None = None, *,
             samples: int | None = None, seed: int | None = None) -> Scenario:
    """``sc`` with the values at the given paths replaced, validated again.

    Paths are those of dispersion targets (list items by name, vector entries by index:
    ``bodies.payload.mass``, ``forces.spring_1.stiffness``, ``bodies.payload.cg[1]``) or of any
    section's field (``simulation.t_end``, ``sampling.method``). ``samples`` and ``seed`` set
    ``sampling.samples`` and ``sampling.seed``.
    """
    from scenario.paths import set_path
    from scenario.validation import validate, with_sampling
    doc = load(sc).model_dump(mode="json", exclude_none=True)
    problems = []
    for path, value in (values or {}).items():
        try:
            set_path(doc, path, value, add=True)
        except (KeyError, IndexError, TypeError, StopIteration):
            problems.append(Problem(path, "no such field in the scenario"))
    if problems:
        raise ScenarioError(problems)
    return validate(with_sampling(doc, samples, seed), **_limits())


def warm(force: bool = False, say: bool = True) -> bool:
    """Compile the simulation kernel into its cache unless it is there (``force``: load it
    anyway); True when this call compiled it. ``say``: announce it on stderr with its seconds."""
    import contextlib

    from core.fused.cache import compiled
    if compiled() and not force:
        return False
    fresh = not compiled()
    from campaign.chunk import warm_up
    from jettison.progress import spinner
    with spinner(COMPILING if fresh else "loading the compiled simulation kernel") if say else contextlib.nullcontext():
        warm_up()
    return fresh


class _Tables:
    """Tables by name, as Arrow or as pandas."""

    def arrow(self, name: str) -> pa.Table:
        raise NotImplementedError

    def frame(self, name: str) -> pd.DataFrame:
        """Table ``name`` as a pandas DataFrame (columns named as in the Parquet file)."""
        return self.arrow(name).to_pandas()


@dataclass
class Nominal(_Tables):
    """The nominal run (sample 0): ``samples`` (one row) and ``histories``, as Arrow tables."""

    scenario: Scenario
    samples: pa.Table
    histories: pa.Table

    def arrow(self, name: str) -> pa.Table:
        if name not in ("samples", "histories"):
            raise KeyError(f"a nominal run has the tables samples and histories, not {name!r}")
        return getattr(self, name)

    def write(self, out: str | Path) -> list[Path]:
        """``samples.parquet`` and ``histories.parquet`` in ``out`` (``jettison simulate``)."""
        from campaign import parquet
        return [parquet.write(Path(out) / f"{t}.parquet", self.arrow(t)) for t in ("samples", "histories")]


def simulate(sc: Scenario | str | Path | Mapping[str, Any]) -> Nominal:
    """Run the nominal case of ``sc`` (no dispersion) with its histories, in this process."""
    import numpy as np

    from campaign import parquet
    from campaign.columns import history_columns, sample_columns, scenario_meta
    from core.simulate import simulate as integrate
    from scenario.compile import compile_scenario

    sc = load(sc)
    model, params = compile_scenario(sc, batch=1)
    res = integrate(model, params, history_samples=[0])
    meta = scenario_meta(sc, campaign_id=f"simulate-{sc.name}")
    ids = np.array([0])
    cols, units = sample_columns(res, model, ids, sc.criteria.min_clearance)
    hcols, hunits = history_columns(res, model, ids)
    return Nominal(sc, parquet.table(cols, units, meta), parquet.table(hcols, hunits, meta))


@dataclass
class Campaign(_Tables):
    """A finished campaign's folder: its tables (read when asked for), headline and report."""

    folder: Path
    headline: dict[str, Any] = field(default_factory=dict)

    @property
    def scenario(self) -> Scenario:
        from campaign.report import scenario_of
        return scenario_of(self.folder / "samples.parquet")[0]

    @property
    def tables(self) -> list[str]:
        """The names of the tables in the folder (``samples``, ``summary``, ...)."""
        return sorted(p.stem for p in self.folder.glob("*.parquet"))

    def arrow(self, name: str) -> pa.Table:
        """Table ``name`` (``inputs``, ``samples``, ``summary``, ``probabilities``, ``sensitivity``,
        ``histories``, ``sobol``) as an Arrow table, units in its fields' metadata."""
        import pyarrow.parquet as pq
        path = self.folder / f"{name}.parquet"
        if not path.is_file():
            raise KeyError(f"{self.folder} has no table {name!r} (tables: {', '.join(self.tables)})")
        return pq.read_table(path)

    def report(self) -> Path:
        """Draw the report (``report.html`` and ``report/*.png`` in the folder); returns its path."""
        return report(self.folder)


def open_campaign(folder: str | Path) -> Campaign:
    """A campaign folder written before (by :func:`run`, ``jettison run`` or ``jettison download``)."""
    import json
    folder = Path(folder)
    if not (folder / "samples.parquet").is_file():
        raise FileNotFoundError(f"{folder} is not a campaign folder (no samples.parquet)")
    head = folder / "headline.json"
    return Campaign(folder, json.loads(head.read_text()) if head.is_file() else {})


def run(sc: Scenario | str | Path | Mapping[str, Any], out: str | Path | None = None, *,
        samples: int | None = None, seed: int | None = None, scheduler: str | None = None,
        workers: int | None = None, chunk_size: int = 1024, ci_width: float | None = None,
        on_progress: Callable[[Progress], None] | None = None) -> Campaign:
    """Run (or resume) the Monte-Carlo campaign of ``sc`` into ``out`` (default ``out/<name>``).

    It runs on the dask scheduler at ``scheduler`` (or ``$JETTISON_SCHEDULER``), else on a local
    cluster of ``workers`` processes (default: one per core) started for the call. Running the
    same campaign into the same folder again resumes it. ``ci_width`` stops once the 95 %
    interval on P(recontact) is narrower than it. ``on_progress(progress)`` is called after each
    chunk. dask's own messages go to ``out/jettison.log``.
    """
    from campaign import driver
    from service.settings import Settings
    from workers.cluster import Executor, early

    sc = load(sc)
    if samples is not None or seed is not None:
        sc = override(sc, samples=samples, seed=seed)
    if ci_width is not None and sc.sampling.method == "subset":
        raise ScenarioError([Problem("sampling.method", "an early stop on the interval's width (--ci-width) is for"
                                                        " Monte-Carlo campaigns; subset simulation runs its levels to"
                                                        " the criterion")])
    folder = Path(out or f"out/{sc.name}")
    settings = Settings.from_env()
    if not (scheduler or os.environ.get("JETTISON_SCHEDULER")):
        warm()               # the local workers then load it from the cache in a second
    folder.mkdir(parents=True, exist_ok=True)
    with early(scheduler, workers, settings.dask_tls, log_file=folder / "jettison.log") as client:
        head = driver.run(sc, folder, Executor(client), chunk_size=chunk_size, chunk_memory=settings.chunk_memory,
                          ci_width=ci_width, on_progress=on_progress)
    return Campaign(folder, head)


def report(campaign: Campaign | str | Path) -> Path:
    """Draw a finished campaign's report; returns the path of its ``report.html``."""
    from campaign.report import build
    return build(campaign.folder if isinstance(campaign, Campaign) else Path(campaign))
