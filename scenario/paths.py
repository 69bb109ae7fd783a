"""Paths to the scalars of a scenario: the targets that dispersions can name (SPEC 7).

A path walks the document: mapping keys by name, list items by their ``name`` field, vector and
table entries by index (``bodies.payload.cg[1]``, ``forces.spring_1.stiffness``,
``forces.pusher.force_vs_extension.force[2]``). Besides the document's own scalars, every body
with aerodynamics has multipliers (nominal 1): ``aero.free.scale``, ``aero.interaction.scale``
and ``aero.free.<coefficient>.scale``. The simulation, sampling and criteria sections are not
dispersable.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from scenario.problems import Problem
from scenario.schema import Bernoulli, Scenario

# the tokens of a path: field names, and list indices as [i]
TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")
_TABLE_ENTRY = re.compile(r"\.aero\.(free|interaction)\.(axes|coefficients)\.")
_STRUCTURAL = {"count", "fixed"}   # ring point counts fix array shapes; a fixed body is the ground
_FIXED = {"name", "description", "simulation", "sampling", "criteria", "dispersions", "correlations"}


def _walk(node: Any, path: str, out: dict[str, Any]) -> None:
    if isinstance(node, dict):
        for k, v in node.items():
            _walk(v, f"{path}.{k}" if path else k, out)
    elif isinstance(node, list):
        if node and all(isinstance(x, dict) and "name" in x for x in node):
            for x in node:
                _walk(x, f"{path}.{x['name']}", out)
        else:
            for i, x in enumerate(node):
                _walk(x, f"{path}[{i}]", out)
    elif isinstance(node, (bool, int, float)) and not _TABLE_ENTRY.search(path):
        out[path] = node


def scalars(sc: Scenario) -> dict[str, Any]:
    """Every dispersable scalar of the scenario, path -> nominal value (bool or number)."""
    doc = sc.model_dump(exclude_none=True)
    out: dict[str, Any] = {}
    for key, value in doc.items():
        if key not in _FIXED:
            _walk(value, key, out)
    for body in sc.bodies:
        if body.aero is None:
            continue
        base = f"bodies.{body.name}.aero"
        if body.aero.free is not None:
            out[f"{base}.free.scale"] = 1.0
            for c in body.aero.free.coefficients:
                out[f"{base}.free.{c}.scale"] = 1.0
        if body.aero.interaction is not None:
            out[f"{base}.interaction.scale"] = 1.0
    return out


def correlation_matrix(sc: Scenario) -> np.ndarray:
    """``(D, D)`` correlation of the dispersions' normal scores (identity where not given)."""
    order = {d.target: k for k, d in enumerate(sc.dispersions)}
    C = np.eye(len(order))
    for c in sc.correlations:
        a, b = (order[t] for t in c.targets)
        C[a, b] = C[b, a] = c.rho
    return C


def _neighbours(path: str, known: dict[str, Any]) -> str:
    head = path.rsplit(".", 1)[0].split("[")[0]
    near = sorted(p for p in known if p.startswith(head + ".") or p.startswith(head + "["))
    if not near:
        near = sorted({p.split(".")[0] + "." + p.split(".")[1] for p in known if "." in p})
    shown = ", ".join(near[:12]) + (", ..." if len(near) > 12 else "")
    return f" (valid paths near it: {shown})" if shown else ""


def path_problems(sc: Scenario) -> list[Problem]:
    """Dispersion and correlation targets that do not resolve to a suitable scalar."""
    known = scalars(sc)
    out = []
    targets: dict[str, int] = {}
    for i, d in enumerate(sc.dispersions):
        where = f"dispersions[{i}].target"
        if d.target.rsplit(".", 1)[-1] in _STRUCTURAL and d.target in known:
            out.append(Problem(where, f"{d.target!r} sets the model's structure and cannot be dispersed"))
            continue
        if d.target.startswith("environment.atmosphere.") and sc.environment.atmosphere.model == "nrlmsise00":
            out.append(Problem(where, f"{d.target!r}: NRLMSISE-00 is tabulated once for the campaign from its"
                               " inputs, which cannot be dispersed"))
            continue
        if _TABLE_ENTRY.search(d.target + "."):
            out.append(Problem(where, f"{d.target!r}: aero tables are dispersed through their multipliers"
                               " (aero.free.scale, aero.free.<coefficient>.scale, aero.interaction.scale)"))
            continue
        if d.target not in known:
            out.append(Problem(where, f"no scalar at {d.target!r}{_neighbours(d.target, known)}"))
            continue
        if d.target in targets:
            out.append(Problem(where, f"{d.target!r} is already dispersed by dispersions[{targets[d.target]}]"))
        targets.setdefault(d.target, i)
        is_bool = isinstance(known[d.target], bool)
        if isinstance(d, Bernoulli) != is_bool:
            need = "a boolean field needs a bernoulli distribution" if is_bool else \
                "bernoulli applies to boolean fields only"
            out.append(Problem(where, f"{d.target!r}: {need}"))
        if getattr(d, "relative", False) and not is_bool and known[d.target] == 0:
            out.append(Problem(f"dispersions[{i}].relative", f"{d.target!r} has a nominal of 0"))
    seen: dict[frozenset, int] = {}
    for i, c in enumerate(sc.correlations):
        for k, t in enumerate(c.targets):
            if t not in targets:
                out.append(Problem(f"correlations[{i}].targets[{k}]", f"{t!r} is not a dispersed target"))
        if c.targets[0] == c.targets[1]:
            out.append(Problem(f"correlations[{i}].targets", "a target cannot correlate with itself"))
        pair = frozenset(c.targets)
        if pair in seen:
            out.append(Problem(f"correlations[{i}].targets", f"this pair is already correlated by correlations[{seen[pair]}]"))
        seen.setdefault(pair, i)
    if sc.correlations and not out:
        ev = np.linalg.eigvalsh(correlation_matrix(sc))
        if ev.min() <= 1e-12:
            out.append(Problem("correlations", "the correlation matrix is not positive definite"
                               f" (smallest eigenvalue {ev.min():.3g})"))
    return out


def unit_of(path: str) -> str:
    """Unit of the scalar at ``path``, from its field name (SPEC 1: SI, angles named ``_deg``)."""
    leaf = path.rsplit(".", 1)[-1]
    if leaf.startswith(("stiffness[", "damping[")) and int(leaf[-2]) >= 3:     # bushing rotations
        return {"stiffness": "N m/rad", "damping": "N m s/rad"}[leaf.split("[")[0]]
    return _UNITS.get(leaf.split("[")[0], "")


_UNITS = {"mass": "kg", "cg": "m", "inertia": "kg m^2", "position": "m", "velocity": "m/s",
          "angular_velocity": "rad/s", "location": "m", "attach": "m", "at": "s", "force_limit": "N",
          "moment_limit": "N m", "travel_limit": "m", "angle_limit_deg": "deg", "preload": "N",
          "stiffness": "N/m", "stroke": "m", "damping": "N s/m", "force": "N", "time": "s",
          "extension": "m", "delay": "s", "radius": "m", "roll_deg": "deg", "pitch_deg": "deg",
          "yaw_deg": "deg", "mu": "m^3/s^2", "density": "kg/m^3", "speed_of_sound": "m/s",
          "area": "m^2", "length": "m", "a": "m", "b": "m", "center": "m", "origin_altitude": "m",
          "moment_point": "m"}


def set_path(doc: Any, path: str, value: Any, add: bool = False) -> None:
    """Set the value at a path of ``scalars`` (list items by name, entries by index) in a scenario
    document (``jettison calibrate``'s calibrated scenario, ``jettison.override``). ``add``: a
    missing key of a mapping section is added (the schema then judges it). ``KeyError``,
    ``IndexError``, ``TypeError`` or ``StopIteration`` when the path does not lead to a field."""
    node = doc
    tokens = TOKEN.findall(path)
    for k, (name, index) in enumerate(tokens):
        last = k == len(tokens) - 1
        if index:
            if last:
                node[int(index)] = value
                return
            node = node[int(index)]
        elif isinstance(node, list):
            node = next(x for x in node if isinstance(x, dict) and x.get("name") == name)
        elif last:
            node[name] = value
            return
        else:
            node = node.setdefault(name, {}) if add and isinstance(node, dict) else node[name]
    raise KeyError(path)
