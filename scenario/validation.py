"""Turning a document into a validated :class:`Scenario`, with every problem listed by field.

Pydantic checks each field; :func:`semantic_problems` checks what needs the whole document:
unique names, references that resolve, supported clearance pairs, the step and sample limits.
"""

from __future__ import annotations

import difflib
import json
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from core import misalignment
from core.propellant import dry_part
from scenario import files, yamldoc
from scenario.limits import Limits, size_problems
from scenario.paths import path_problems
from scenario.problems import Problem, ScenarioError, Unreadable, located
from scenario.schema import Bushing, Scenario, StartAfter, Thruster, check_inertia, inertia_matrix

MAX_STEPS = 1_000_000
MAX_SAMPLES = 10_000_000

_TAGS = {"spring", "pusher", "bushing", "thruster", "ring", "sphere", "capsule", "tube", "none",
         "uniform", "point_mass", "j2", "us1976", "constant", "nrlmsise00", "normal", "triangular", "lognormal",
         "bernoulli", "choice"}


def format_path(loc: Iterable[Any]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif isinstance(part, str) and (part in _TAGS or part[:1].isupper() or "[" in part):
            continue   # union tags and class names are not part of the user's path
        else:
            out += ("." if out else "") + str(part)
    return out


def _from_pydantic(exc: ValidationError) -> list[Problem]:
    problems = []
    for err in exc.errors():
        path = format_path(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        head, sep, rest = msg.partition(": ")
        if sep and head.replace("_", "").replace(".", "").isalnum() and " " not in head:
            path, msg = (f"{path}.{head}" if path else head), rest
        if err["type"] == "extra_forbidden":
            msg = "unknown field" + _nearest(str(err["loc"][-1]), fields_at(err["loc"][:-1]))
        elif err["type"] != "missing" and _shown(err.get("input")):
            msg += f" (got {_shown(err.get('input'))})"
        problems.append(Problem(path, msg))
    return problems


def _shown(value: Any, width: int = 60) -> str:
    """A value given, as a message quotes it: scalars and short lists, never a whole section."""
    if isinstance(value, dict) or value is None:
        return ""
    text = json.dumps(value) if isinstance(value, (bool, int, float, str, list)) else repr(value)
    return text if len(text) <= width else ""


def _nearest(name: str, allowed: list[str]) -> str:
    close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else (f" (allowed: {', '.join(allowed)})" if allowed else "")


def fields_at(loc: Iterable[Any]) -> list[str]:
    """The field names of the model that pydantic's error location ``loc`` points into (union
    members are chosen by the tag or class name the location carries)."""
    kinds: list[Any] = [Scenario]
    for part in loc:
        nxt: list[Any] = []
        for tp in kinds:
            nxt += _below(tp, part)
        kinds = nxt
        if not kinds:
            return []
    return sorted({f for tp in kinds for f in tp.model_fields} if all(_is_model(t) for t in kinds) else set())


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _flat(tp: Any) -> list[Any]:
    """A type's alternatives, Annotated and Optional taken apart."""
    if typing.get_origin(tp) is typing.Annotated:
        return _flat(typing.get_args(tp)[0])
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return [t for a in typing.get_args(tp) for t in _flat(a)]
    return [] if tp is type(None) else [tp]


def _below(tp: Any, part: Any) -> list[Any]:
    out = []
    for t in _flat(tp):
        origin = typing.get_origin(t)
        if isinstance(part, int) and origin is list:
            out += _flat(typing.get_args(t)[0])
        elif _is_model(t) and part in t.model_fields:
            out += _flat(t.model_fields[part].annotation)
        elif _is_model(t) and (part == t.__name__ or any(
                typing.get_origin(f.annotation) is typing.Literal and part in typing.get_args(f.annotation)
                for f in t.model_fields.values())):
            out.append(t)           # a union's tag: this member
        elif origin is dict and isinstance(part, str):
            out += _flat(typing.get_args(t)[1])
    # a tag selects among the union's members; a field name among the fields of one
    tagged = [t for t in out if _is_model(t) and t in _flat(tp)]
    return tagged or out


def semantic_problems(sc: Scenario, max_steps: int = MAX_STEPS,
                      max_samples: int = MAX_SAMPLES) -> list[Problem]:
    """Whole-document rules of SPEC section 10 (a valid document gives an empty list)."""
    out: list[Problem] = []

    def unique(items: list, where: str) -> None:
        seen: dict[str, int] = {}
        for i, it in enumerate(items):
            if it.name in seen:
                out.append(Problem(f"{where}[{i}].name", f"duplicate name {it.name!r} (also {where}[{seen[it.name]}])"))
            seen.setdefault(it.name, i)

    unique(sc.bodies, "bodies")
    unique(sc.joints, "joints")
    unique(sc.forces, "forces")
    unique(sc.clearance, "clearance")
    bodies = {b.name: b for b in sc.bodies}
    for i, b in enumerate(sc.bodies):
        unique(b.geometry, f"bodies[{i}].geometry")
        if b.aero is not None and b.aero.interaction is not None and b.aero.interaction.relative_to not in bodies:
            out.append(Problem(f"bodies[{i}].aero.interaction.relative_to",
                               f"unknown body {b.aero.interaction.relative_to!r}"))
        out.extend(_mass_problems(b, f"bodies[{i}]"))
        if b.propellant is not None and not b.fixed and b.mass is not None:
            out.extend(_propellant_problems(b, f"bodies[{i}]"))
    joints = {j.name for j in sc.joints}

    def body_ref(name: str, path: str) -> None:
        if name not in bodies:
            out.append(Problem(path, f"unknown body {name!r} (bodies: {', '.join(bodies)})"))

    for i, j in enumerate(sc.joints):
        for k, name in enumerate(j.bodies):
            body_ref(name, f"joints[{i}].bodies[{k}]")
        if all(name in bodies and bodies[name].fixed for name in j.bodies):
            out.append(Problem(f"joints[{i}].bodies", "joins two fixed bodies: one of them must move"))
        if j.misalignment is not None and j.bodies[1] in bodies and bodies[j.bodies[1]].fixed:
            out.append(Problem(f"joints[{i}].misalignment", "moves body B, which is fixed: make the ground body A"))
    out.extend(_misalignment_problems(sc))
    if any(b.fixed for b in sc.bodies):
        for key in ("velocity", "angular_velocity"):
            if any(getattr(sc.stack, key)):
                out.append(Problem(f"stack.{key}", "must be zero with a fixed body: the ground is the inertial frame"
                                                   " and the other bodies start at rest on it"))
        if all(b.fixed for b in sc.bodies):
            out.append(Problem("bodies", "every body is fixed: nothing would move"))
    for i, f in enumerate(sc.forces):
        if isinstance(f, Thruster):
            body_ref(f.body, f"forces[{i}].body")
            if f.isp is not None and f.body in bodies and bodies[f.body].propellant is None:
                out.append(Problem(f"forces[{i}].isp", f"body {f.body!r} has no propellant to burn"
                                                       " (give it bodies[].propellant, or drop isp)"))
            if f.isp is not None and min(f.thrust.force) < 0.0:
                out.append(Problem(f"forces[{i}].thrust.force", "a thruster with isp burns propellant:"
                                                                " its thrust cannot be negative"))
            if isinstance(f.start, StartAfter) and f.start.after_release_of not in joints:
                out.append(Problem(f"forces[{i}].start.after_release_of",
                                   f"unknown joint {f.start.after_release_of!r}"))
        else:
            for k, name in enumerate(f.bodies):
                body_ref(name, f"forces[{i}].bodies[{k}]")
            if f.bodies[0] == f.bodies[1]:
                out.append(Problem(f"forces[{i}].bodies", "needs two different bodies"))
        if isinstance(f, Bushing) and f.name in joints:
            out.append(Problem(f"forces[{i}].name", f"bushing {f.name!r} has the name of a joint"))
    loaded = joints | {f.name for f in sc.forces if isinstance(f, Bushing)}
    for name in sc.criteria.joint_force_limit:
        if name not in loaded:
            out.append(Problem(f"criteria.joint_force_limit.{name}", f"unknown joint {name!r}"))
    for i, pair in enumerate(sc.clearance):
        kinds = []
        for k, ref in enumerate(pair.between):
            body, _, item = ref.partition(".")
            where = f"clearance[{i}].between[{k}]"
            if body not in bodies:
                out.append(Problem(where, f"unknown body {body!r} in {ref!r} (write body.item)"))
                continue
            items = {g.name: g for g in bodies[body].geometry}
            if item not in items:
                out.append(Problem(where, f"unknown geometry item {item!r} on body {body!r}"
                                          f" (items: {', '.join(items) or 'none'})"))
                continue
            kinds.append((body, items[item].type))
        if len(kinds) == 2:
            if kinds[0][0] == kinds[1][0]:
                out.append(Problem(f"clearance[{i}].between", "both items are on the same body"))
            types = {kinds[0][1], kinds[1][1]}
            if types in ({"tube"}, {"capsule", "tube"}):
                out.append(Problem(f"clearance[{i}].between",
                                   f"unsupported pair {kinds[0][1]} / {kinds[1][1]}: a tube is checked"
                                   " against rings and spheres"))
    sim = sc.simulation
    if sim.t_end / sim.dt > max_steps:
        out.append(Problem("simulation.dt", f"t_end/dt = {sim.t_end / sim.dt:.3g} steps is over the"
                                            f" limit of {max_steps}"))
    if sc.sampling.samples > max_samples:
        out.append(Problem("sampling.samples", f"{sc.sampling.samples} is over the limit of {max_samples}"))
    dispersed = [d for d in sc.dispersions if d.distribution != "bernoulli"]
    if sc.sampling.method == "subset":
        if not dispersed:
            out.append(Problem("sampling.method", "subset simulation needs at least one dispersion other than bernoulli"))
        seeds = sc.sampling.seed_fraction * sc.sampling.samples
        if not 1 <= round(seeds) < sc.sampling.samples:
            out.append(Problem("sampling.p0", f"p0 * samples = {seeds:g} seeds: needs"
                                              " at least 1 and fewer than the samples of a level"))
    if sc.sensitivity is not None:
        if not sc.dispersions:
            out.append(Problem("sensitivity", "Sobol' indices need at least one dispersion"))
        elif sc.sensitivity.samples * (len(sc.dispersions) + 2) > max_samples:
            out.append(Problem("sensitivity.samples", f"{sc.sensitivity.samples} x (dispersions + 2) ="
                                                      f" {sc.sensitivity.samples * (len(sc.dispersions) + 2)}"
                                                      f" simulations is over the limit of {max_samples}"))
    return out


def _misalignment_problems(sc: Scenario) -> list[Problem]:
    """Two misalignments that move overlapping sets of bodies, neither holding the other (joints
    oriented toward each other), have no order to compose them in (``core.misalignment``)."""
    index = {b.name: n for n, b in enumerate(sc.bodies)}
    if not any(j.misalignment for j in sc.joints) or any(n not in index for j in sc.joints for n in j.bodies):
        return []
    moves = misalignment.moved(
        len(sc.bodies), np.array([index[j.bodies[0]] for j in sc.joints], int),
        np.array([index[j.bodies[1]] for j in sc.joints], int), np.array([b.fixed for b in sc.bodies], bool),
        np.array([j.misalignment is not None for j in sc.joints], bool))
    return [Problem(f"joints[{k}].misalignment",
                    f"moves bodies that the misalignment of joint {sc.joints[i].name!r} moves too, and neither set"
                    " holds the other: list the joints' bodies from the same side (A toward the rest of the stack)")
            for i, k in misalignment.unnested(moves)]


def _mass_problems(b: Any, where: str) -> list[Problem]:
    """A moving body needs its mass, cg and inertia; the ground (``fixed``) has none (SPEC 12)."""
    given = [k for k in ("mass", "cg", "inertia", "propellant") if getattr(b, k) is not None]
    if b.fixed:
        return [Problem(f"{where}.{k}", "a fixed body is the ground: it has no mass, cg, inertia or propellant")
                for k in given]
    return [Problem(f"{where}.{k}", "required for a body that is not fixed")
            for k in ("mass", "cg", "inertia") if k not in given]


def _propellant_problems(b: Any, where: str) -> list[Problem]:
    """A body's propellant against the body (SPEC 11): less mass than the body, and what remains
    without it a valid rigid body."""
    pr = b.propellant
    if pr.mass >= b.mass:
        return [Problem(f"{where}.propellant.mass", f"{pr.mass:g} kg is not less than the body's mass {b.mass:g} kg")]
    _, _, dry = dry_part(np.float64(b.mass), np.asarray(b.cg, float), inertia_matrix(b.inertia),
                         np.float64(pr.mass), np.asarray(pr.cg, float), inertia_matrix(pr.inertia))
    try:
        check_inertia(dry)
    except ValueError as exc:
        return [Problem(f"{where}.propellant", f"the body without its propellant is not a rigid body: its inertia"
                                               f" about its own cg {exc}")]
    return []


def validate(doc: Any, max_steps: int = MAX_STEPS, max_samples: int = MAX_SAMPLES, **sizes: float) -> Scenario:
    """A validated scenario from a parsed document, or :class:`ScenarioError`; ``sizes`` are the
    other fields of :class:`scenario.limits.Limits` (work, bodies, elements, clearance points)."""
    if not isinstance(doc, dict):
        raise ScenarioError([Problem("", "a scenario document must be a mapping")])
    try:
        sc = Scenario.model_validate(doc)
    except ValidationError as exc:
        raise ScenarioError(located(_from_pydantic(exc), doc)) from None
    problems = semantic_problems(sc, max_steps, max_samples)
    if not problems:
        problems = path_problems(sc)   # dispersion targets resolve against a sound scenario
    if not problems:
        problems = size_problems(sc, Limits(max_steps, max_samples, **sizes))
    if problems:
        raise ScenarioError(located(problems, doc))
    return sc


def validate_located(doc: Any, lines: dict[str, int], **limits: float) -> Scenario:
    """:func:`validate`, the problems given the lines of the document's fields (``scenario.yamldoc``)."""
    try:
        return validate(doc, **limits)
    except ScenarioError as exc:
        raise type(exc)(located(exc.problems, doc, lines)) from None


def with_sampling(doc: Any, samples: int | None = None, seed: int | None = None) -> Any:
    """``doc`` with ``sampling.samples`` and ``sampling.seed`` replaced where given (a copy)."""
    update = {k: v for k, v in (("samples", samples), ("seed", seed)) if v is not None}
    if not update or not isinstance(doc, dict):
        return doc
    sampling = doc.get("sampling")
    return {**doc, "sampling": {**(sampling if isinstance(sampling, dict) else {}), **update}}


MAX_DOCUMENT_BYTES = 4_000_000     # as the service's default request limit


def load_document(path: str | Path, max_bytes: int = MAX_DOCUMENT_BYTES, lines: dict[str, int] | None = None) -> Any:
    """Parse a YAML or JSON scenario file, its aero table files inlined; ``lines`` (YAML), when
    given, receives the line of every field by its path."""
    try:
        text = files.read_text(path, max_bytes)
    except OSError as exc:
        raise Unreadable(path, exc.strerror or "cannot be read") from None
    try:
        doc = yamldoc.load_json(text) if str(path).endswith(".json") else yamldoc.load(text, max_bytes, lines)
    except yamldoc.DocumentTooLarge as exc:
        raise ScenarioError([Problem("", f"cannot read {path}: {exc}")]) from None
    except (yaml.YAMLError, ValueError, RecursionError) as exc:
        raise ScenarioError([Problem("", f"cannot parse {path}: {exc}")]) from None
    from scenario.tablefiles import inline  # pandas, only when a scenario is read from disk
    return inline(doc, Path(path).resolve().parent)


def load(path: str | Path, samples: int | None = None, seed: int | None = None, **limits: float) -> Scenario:
    """The validated scenario of a YAML or JSON file, its sample count and seed replaced where
    given; a problem names its field, the names of the items on its path and its line in the file."""
    lines: dict[str, int] = {}
    doc = load_document(path, lines=lines)
    for key, value in (("samples", samples), ("seed", seed)):
        if value is not None:
            lines[f"sampling.{key}"] = 0       # given on the command line: no line of the file to point to
    return validate_located(with_sampling(doc, samples, seed), lines, **limits)
