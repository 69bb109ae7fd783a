"""Test correlation (SPEC 12): the nominal run against measured channels, and a least-squares fit
of named scalars of the scenario to them.

A measured file (CSV or Parquet) has a column ``t`` (s) and channels named as the nominal run's
history columns in wide form: ``<column>.<body>`` (``x.payload``, ``q.payload``, ``mass.stage``),
``joint_force.<joint>``, ``joint_moment.<joint>``, ``joint_load.<joint>.<axis>``,
``clearance.<pair>``. The run's histories (every ``history_every * dt`` and t_end) are interpolated
linearly at the measured times. Each channel counts with the weight 1 / (its measured range), so
channels of different units add up.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
from scipy.optimize import least_squares

from campaign.columns import HISTORY_BODY_COLUMNS, history_columns
from core.simulate import FAILED, simulate
from scenario import files
from scenario.compile import compile_scenario
from scenario.paths import scalars, set_path, unit_of
from scenario.problems import InputError, Problem
from scenario.schema import Scenario
from scenario.validation import validate

# relative step of the forward differences of the Jacobian (the runs are smooth in the parameters
# to the integration accuracy, about 1e-10 relative, so the derivatives are good to about 1e-4)
STEP = 1e-6


class Measured(NamedTuple):
    t: np.ndarray                   # (k,) s
    channels: dict[str, np.ndarray]  # name -> (k,)


class Comparison(NamedTuple):
    rows: dict[str, list]           # comparison.parquet's columns
    model: dict[str, np.ndarray]    # name -> (k,), the run at the measured times


def read_measured(path: str | Path) -> Measured:
    """A measured file: CSV (by its ``.csv`` suffix) or Parquet; every value finite, ``t`` increasing."""
    path = Path(path)
    where = f"measured file {path.name}"
    csv = path.suffix.lower() == ".csv"
    try:
        files.regular(path)            # a pipe would block the reader, a device never end
        table: pa.Table = pacsv.read_csv(path) if csv else pq.read_table(path)
    except files.Unusable as exc:
        raise InputError([Problem(where, f"cannot be read: {exc.strerror}")]) from None
    except (OSError, pa.ArrowException) as exc:
        raise InputError([Problem(where, f"cannot be read as {'CSV' if csv else 'Parquet'}: {exc}")]) from None
    twice = sorted({n for n in table.column_names if table.column_names.count(n) > 1})
    if twice:
        raise InputError([Problem(f"{where}: {n}", "is a column name given more than once") for n in twice])
    if table.num_rows == 0:
        raise InputError([Problem(where, "has no rows (a header only)")])
    cols = {}
    problems = []
    for name in table.column_names:
        try:
            values = np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError, pa.ArrowException):
            problems.append(Problem(f"{where}: {name}", "is not numeric"))
            continue
        bad = ~np.isfinite(values)
        if bad.any():
            problems.append(Problem(f"{where}: {name}", f"has {int(bad.sum())} non-finite values"
                                                        f" (first at row {int(np.argmax(bad))})"))
        cols[name] = values
    if "t" not in table.column_names:
        problems.append(Problem(f"{where}: t", "missing: a measured file needs a time column t (s)"))
    elif "t" in cols and len(cols["t"]) and np.any(np.diff(cols["t"]) <= 0):
        problems.append(Problem(f"{where}: t", "must be strictly increasing"))
    if not problems and len(cols) < 2:
        problems.append(Problem(where, "has no channel besides t"))
    if problems:
        raise InputError(problems)
    t = cols.pop("t")
    return Measured(t, cols)


Run = tuple[np.ndarray, dict[str, np.ndarray]]      # one run's history: t (k,), channels by name


def run_channels(sc: Scenario, overrides: dict[str, np.ndarray] | None = None, batch: int = 1) -> list[Run]:
    """The history channels ``(t (k,), {name: (k,)})`` of each of ``batch`` runs of ``sc`` with
    ``overrides`` (path -> ``(batch,)``), in wide form."""
    model, params = compile_scenario(sc, overrides, batch)
    res = simulate(model, params, history_samples=np.arange(batch))
    for b in np.flatnonzero(res.status == FAILED):
        raise InputError([Problem("scenario", f"the run failed: {res.error[b]}")])
    cols, _ = history_columns(res, model, np.arange(batch))
    out = []
    body = np.asarray(cols["body"], dtype=object)
    sample = np.asarray(cols["sample"])
    first = model.body_names[0]
    for b in range(batch):
        mine = sample == b
        rows = mine & (body == first)
        wide = {}
        for name, values in cols.items():
            if name in ("sample", "t", "body"):
                continue
            values = np.asarray(values, dtype=float)
            if name in HISTORY_BODY_COLUMNS:
                for n in model.body_names:
                    wide[f"{name}.{n}"] = values[mine & (body == n)]
            else:
                wide[name] = values[rows]
        out.append((np.asarray(cols["t"], float)[rows], wide))
    return out


def _check(sc: Scenario, measured: Measured, available: dict[str, np.ndarray]) -> None:
    """Every measured channel is one of the run's, every time inside [0, t_end]."""
    problems = []
    for name in measured.channels:
        if name not in available:
            near = [c for c in available if c.split(".")[0] == name.split(".")[0]][:6]
            problems.append(Problem(f"measured channel {name}", "unknown: channels are the nominal run's history"
                                    f" columns ({', '.join(near) or ', '.join(list(available)[:6])}, ...)"))
    t = measured.t
    outside = (t < 0.0) | (t > sc.simulation.t_end + 1e-9 * sc.simulation.t_end)
    if outside.any():
        problems.append(Problem("measured channel t", f"time {t[outside][0]:.6g} s is outside the run,"
                                                      f" [0, {sc.simulation.t_end:g}] s"))
    if problems:
        raise InputError(problems)


def _at(run: Run, t: np.ndarray, names) -> dict[str, np.ndarray]:
    times, wide = run
    return {n: np.interp(t, times, wide[n]) for n in names}


def _ranges(measured: Measured) -> dict[str, float]:
    """Each channel's measured range (max - min), 1 where it is flat (the error is then absolute)."""
    out = {}
    for n, v in measured.channels.items():
        r = float(np.max(v) - np.min(v)) if len(v) else 0.0
        out[n] = r if r > 0.0 else 1.0
    return out


def compare(sc: Scenario, measured: Measured) -> Comparison:
    """The nominal run at the measured times against the measurements, channel by channel."""
    run = run_channels(sc)[0]
    _check(sc, measured, run[1])
    model = _at(run, measured.t, measured.channels)
    ranges = _ranges(measured)
    rows: dict[str, list] = {"channel": [], "n": [], "rms_error": [], "max_abs_error": [], "nrmse": []}
    for name, values in measured.channels.items():
        err = model[name] - values
        rms = float(np.sqrt(np.mean(err ** 2)))
        rows["channel"].append(name)
        rows["n"].append(len(values))
        rows["rms_error"].append(rms)
        rows["max_abs_error"].append(float(np.max(np.abs(err))))
        rows["nrmse"].append(rms / ranges[name])
    return Comparison(rows, model)


class Calibration(NamedTuple):
    rows: dict[str, list]           # calibration.parquet's columns
    scenario: Scenario              # the calibrated scenario
    document: dict                  # its document, as written
    cost: float                     # half the sum of squared weighted residuals at the solution


def check_parameters(sc: Scenario, params: list[str]) -> dict[str, float]:
    """The nominal values of the parameter paths; a path that is not a numeric scalar of the
    scenario, or is given twice, is refused by name."""
    known = scalars(sc)
    problems, out = [], {}
    for p in params:
        if p in out:
            problems.append(Problem(f"--param {p}", "given twice"))
        elif p not in known:
            problems.append(Problem(f"--param {p}", "is not a numeric scalar of the scenario (a path of SPEC 7)"))
        elif isinstance(known[p], bool):
            problems.append(Problem(f"--param {p}", "is a boolean: only numbers are fitted"))
        else:
            out[p] = float(known[p])
    if not params:
        problems.append(Problem("--param", "give at least one parameter path to fit"))
    if problems:
        raise InputError(problems)
    return out


def calibrate(sc: Scenario, measured: Measured, params: list[str]) -> Calibration:
    """Least squares (``scipy.optimize.least_squares``, trust region) of the named scalars to the
    measured channels weighted by 1 / their ranges; standard errors from the Jacobian at the
    solution, ``sqrt(diag((J^T J)^-1) * 2 cost / (m - n))``."""
    nominal = check_parameters(sc, params)
    names = list(nominal)
    _check(sc, measured, run_channels(sc)[0][1])
    weight = _ranges(measured)
    data = np.concatenate([measured.channels[c] / weight[c] for c in measured.channels])

    def residuals(runs) -> np.ndarray:
        out = []
        for run in runs:
            at = _at(run, measured.t, measured.channels)
            out.append(np.concatenate([at[c] / weight[c] for c in measured.channels]) - data)
        return np.stack(out)

    def fun(x: np.ndarray) -> np.ndarray:
        return residuals(run_channels(sc, {p: np.array([v]) for p, v in zip(names, x, strict=True)}))[0]

    def jac(x: np.ndarray) -> np.ndarray:
        h = STEP * np.maximum(np.abs(x), 1e-3)
        X = np.tile(x, (len(x) + 1, 1))
        X[1:] += np.diag(h)
        r = residuals(run_channels(sc, {p: X[:, i] for i, p in enumerate(names)}, len(x) + 1))
        return ((r[1:] - r[0]) / h[:, None]).T

    x0 = np.array([nominal[p] for p in names])
    sol = least_squares(fun, x0, jac=jac, method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12)
    J = jac(sol.x)
    m, n = J.shape
    dof = max(m - n, 1)
    try:
        cov = np.linalg.inv(J.T @ J) * (2.0 * sol.cost / dof)
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        std = np.full(n, math.nan)      # not identifiable from these channels
    doc = sc.model_dump(mode="json", exclude_none=True)
    for p, v in zip(names, sol.x, strict=True):
        set_path(doc, p, float(v))
    fitted = validate(doc)
    rows = {"parameter": names, "nominal": x0.tolist(), "fitted": sol.x.tolist(), "std_error": std.tolist(),
            "unit": [unit_of(p) for p in names]}
    return Calibration(rows, fitted, doc, float(sol.cost))


def synthetic(sc: Scenario, overrides: dict[str, float], channels: list[str], every: int = 1,
              noise: dict[str, float] | None = None, seed: int = 0) -> Measured:
    """Measurements made by the run of ``sc`` with ``overrides``: its history channels at every
    ``every``-th history point, plus Gaussian noise of the given sigmas (tests and the example)."""
    t, wide = run_channels(sc, {p: np.array([v]) for p, v in overrides.items()})[0]
    rng = np.random.default_rng(seed)
    noise = noise or {}
    out = {c: wide[c][::every] + rng.normal(0.0, noise.get(c, 0.0), len(t[::every])) for c in channels}
    return Measured(t[::every], out)


def write_measured(path: str | Path, measured: Measured) -> Path:
    """A measured file as CSV (by its suffix) or Parquet."""
    path = Path(path)
    table = pa.table({"t": measured.t, **measured.channels})
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".csv":
        pacsv.write_csv(table, path)
    else:
        pq.write_table(table, path)
    return path
