"""Per-sample admissibility of dispersed values: the scenario rules a drawn value can break.

The nominal scenario passed validation; a dispersion can still draw a value its field forbids (a
negative stiffness from a wide normal, an inertia off the triangle inequality, a table whose
breakpoints cross). Such a sample is not simulated: it is recorded as failed with an error
naming the field, like any other failed sample, and the campaign goes on. The checks are
vectorised over the samples:

- the bounds a field declares (``gt``/``ge``/``lt``/``le`` of its pydantic type);
- the inertia of a body with a dispersed entry (positive definite, triangle inequality);
- a table with a dispersed entry (breakpoints strictly increasing, pushers only push).
"""

from __future__ import annotations

import types
import typing
from typing import Any

import annotated_types as at
import numpy as np
from pydantic import BaseModel

from core.propellant import dry_part
from scenario.compile import Values, curve_arrays, inertia_entries
from scenario.paths import TOKEN
from scenario.schema import Curve, Scenario


def resolve(sc: Scenario, path: str) -> tuple[list[Any], Any]:
    """The chain of objects a path walks through, and the annotation of its last field."""
    chain: list[Any] = [sc]
    node: Any = sc
    annotation: Any = None
    for name, index in TOKEN.findall(path):
        if index:
            node = node[int(index)]
            annotation = _item(annotation)
        elif isinstance(node, list):
            node = next(x for x in node if getattr(x, "name", None) == name)
            annotation = None
        elif isinstance(node, BaseModel) and name in type(node).model_fields:
            annotation = type(node).model_fields[name]
            node = getattr(node, name)
        else:                     # an aero multiplier: a number of its own, nominal 1
            return chain, None
        chain.append(node)
    return chain, annotation


def _item(annotation: Any) -> Any:
    """The annotation of a list entry of a field annotated ``annotation``."""
    tp = getattr(annotation, "annotation", annotation)
    for arg in _flatten(tp):
        if typing.get_origin(arg) is list:
            return typing.get_args(arg)[0]
    return None


def _flatten(tp: Any) -> list[Any]:
    """``tp`` with its Optional/Union members and Annotated wrappers opened."""
    if typing.get_origin(tp) is typing.Annotated:
        return [tp] + _flatten(typing.get_args(tp)[0])
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [x for a in typing.get_args(tp) for x in _flatten(a)]
    return [tp]


def bounds(annotation: Any) -> list[Any]:
    """The ``annotated_types`` bounds of a field (FieldInfo) or of an item annotation."""
    found = list(getattr(annotation, "metadata", []))
    tp = getattr(annotation, "annotation", annotation)
    for arg in _flatten(tp):
        if typing.get_origin(arg) is typing.Annotated:
            for meta in arg.__metadata__:
                found.extend(getattr(meta, "metadata", [meta]))
    return [b for b in found if isinstance(b, (at.Gt, at.Ge, at.Lt, at.Le))]


_BREAKS = {at.Gt: (lambda v, b: v <= b, "> {}"), at.Ge: (lambda v, b: v < b, ">= {}"),
           at.Lt: (lambda v, b: v >= b, "< {}"), at.Le: (lambda v, b: v > b, "<= {}")}


def sample_errors(sc: Scenario, inputs: dict[str, np.ndarray], k: int) -> list[str | None]:
    """``(k,)`` first problem of each sample's drawn values, or None where all are admissible."""
    errors: list[str | None] = [None] * k

    def flag(bad: np.ndarray, message) -> None:
        for i in np.flatnonzero(bad):
            if errors[i] is None:
                errors[i] = message(i)

    V = Values(k, inputs)
    owners: dict[int, tuple[Any, str]] = {}
    for path, values in inputs.items():
        if values.dtype == bool:
            continue
        chain, annotation = resolve(sc, path)
        for b in bounds(annotation):
            test, text = _BREAKS[type(b)]
            limit = getattr(b, type(b).__name__.lower())
            rule = text.format(limit)
            flag(test(values, limit), lambda i, p=path, t=rule, v=values: f"{p}: must be {t} (drawn {v[i]:.6g})")
        for depth, obj in enumerate(chain):
            if isinstance(obj, Curve):
                owners.setdefault(id(obj), (obj, _prefix(path, depth)))
            elif depth >= 2 and _is_inertia(chain, depth):
                owners.setdefault(id(obj), (chain[depth - 1], _prefix(path, depth)))
    for obj, prefix in owners.values():
        if isinstance(obj, Curve):
            _check_curve(obj, prefix, V, flag)
        else:
            _check_inertia(obj, prefix, V, flag)
    for b in sc.bodies:
        if b.propellant is not None and any(p.startswith(f"bodies.{b.name}.") for p in inputs):
            _check_dry_part(b, V, flag)
    return errors


def _check_dry_part(body, V: Values, flag) -> None:
    """A drawn body and propellant leave a valid dry part (``scenario.validation``'s rule)."""
    base = f"bodies.{body.name}"
    m, pm = V.num(f"{base}.mass", body.mass), V.num(f"{base}.propellant.mass", body.propellant.mass)
    flag(pm >= m, lambda i: f"{base}.propellant.mass: must be less than the body's mass (drawn {pm[i]:.6g} of {m[i]:.6g} kg)")
    ok = pm < m
    sym = lambda a: 0.5 * (a + np.swapaxes(a, 1, 2))  # noqa: E731
    _, _, dry = dry_part(np.where(ok, m, pm + 1.0), V.vec(f"{base}.cg", body.cg), sym(inertia_entries(V, body)), pm,
                         V.vec(f"{base}.propellant.cg", body.propellant.cg),
                         sym(inertia_entries(V, body.propellant, f"{base}.propellant")))
    ev = np.linalg.eigvalsh(dry)
    bad = ok & ((ev[:, 0] <= 0) | (ev[:, 2] > (ev[:, 0] + ev[:, 1]) * (1 + 1e-9)))
    flag(bad, lambda i: f"{base}.propellant: the drawn body without its propellant is not a rigid body"
                        f" (principal moments {ev[i].tolist()})")


def _is_inertia(chain: list[Any], depth: int) -> bool:
    return getattr(chain[depth - 1], "inertia", None) is chain[depth] and isinstance(chain[depth], list)


def _prefix(path: str, depth: int) -> str:
    """The path of ``chain[depth]``: as many tokens of ``path`` as it took to reach it."""
    tokens = [m.group(0) for m in TOKEN.finditer(path)][:depth]
    return "".join(t if t.startswith("[") else f".{t}" for t in tokens).lstrip(".")


def _check_curve(curve: Curve, prefix: str, V: Values, flag) -> None:
    x, f = curve_arrays(V, prefix, curve)
    name = curve.breakpoints
    flag(np.any(np.diff(x, axis=-1) <= 0, axis=-1), lambda i: f"{prefix}.{name}: drawn breakpoints are not strictly increasing")
    if curve.pushes_only:
        flag(np.any(f < 0, axis=-1), lambda i: f"{prefix}.force: a pusher only pushes (drawn {f[i].min():.6g})")


def _check_inertia(body, prefix: str, V: Values, flag) -> None:
    m = inertia_entries(V, body, prefix.rsplit(".inertia", 1)[0])
    mt = np.swapaxes(m, 1, 2)
    flag(np.any(np.abs(m - mt) > 1e-9 * np.abs(m).max(axis=(1, 2))[:, None, None], axis=(1, 2)),
         lambda i: f"{prefix}: drawn inertia is not symmetric")
    ev = np.linalg.eigvalsh(0.5 * (m + mt))
    flag(ev[:, 0] <= 0, lambda i: f"{prefix}: drawn inertia is not positive definite (principal moments {ev[i].tolist()})")
    flag(ev[:, 2] > (ev[:, 0] + ev[:, 1]) * (1 + 1e-9),
         lambda i: f"{prefix}: drawn inertia breaks the triangle inequality (principal moments {ev[i].tolist()})")
