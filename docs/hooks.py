"""MkDocs hook: the pages generated from the code, so that they cannot drift from it.

- ``reference/scenario.md`` from the scenario's JSON Schema (``jettison validate --schema``);
  the build fails when a field has no description, or a numeric field no unit.
- ``reference/cli.md`` from the command line's argparse parser.
- ``reference/settings.md`` from the service's settings model (every field described, or the
  build fails).

The generators are plain functions (``scenario_reference``, ``cli_reference``); the tests call
them too.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import yaml
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

# the document's sections in their order, each with the models its items may be
SECTIONS = [
    ("The document", ["Scenario"]),
    ("stack", ["Stack", "Quaternion", "Euler321"]),
    ("environment", ["Environment", "GravityNone", "GravityUniform", "GravityPointMass", "GravityJ2", "AtmosphereNone",
                     "AtmosphereUS1976", "AtmosphereConstant", "AtmosphereNRLMSISE00"]),
    ("bodies", ["Body", "Propellant"]),
    ("bodies[].geometry", ["Ring", "Sphere", "Capsule", "Tube"]),
    ("bodies[].aero", ["Aero", "Reference", "FreeAero", "InteractionAero"]),
    ("joints", ["Joint", "Release", "Free", "Misalignment"]),
    ("forces", ["Spring", "Pusher", "ForceVsExtension", "ForceVsTime", "Bushing", "BushingRelease", "Thruster",
                "Thrust", "StartAt", "StartAfter"]),
    ("clearance and criteria", ["ClearancePair", "Criteria"]),
    ("simulation", ["Simulation"]),
    ("dispersions and correlations", ["Normal", "Uniform", "Triangular", "Lognormal", "Bernoulli", "Choice",
                                      "Correlation"]),
    ("sampling and sensitivity", ["Sampling", "Sensitivity"]),
]


def _numeric(prop: dict[str, Any]) -> bool:
    if prop.get("type") in ("number", "integer"):
        return True
    if prop.get("type") == "array":
        return _numeric(prop.get("items", {}))
    return any(_numeric(p) for key in ("anyOf", "oneOf", "allOf") for p in prop.get(key, []))


def _type(prop: dict[str, Any]) -> str:
    if "$ref" in prop:
        name = prop["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](#{name.lower()})"
    if "const" in prop:
        return f"`{json.dumps(prop['const'])}`"
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    for key in ("anyOf", "oneOf", "allOf"):
        if key in prop:
            kinds = [_type(p) for p in prop[key] if p.get("type") != "null"]
            return " or ".join(dict.fromkeys(kinds)) or "null"
    kind = prop.get("type", "any")
    if kind == "array":
        size = prop.get("minItems")
        inner = _type(prop.get("items", {}))
        return f"{size} x {inner}" if size is not None and size == prop.get("maxItems") else f"list of {inner}"
    if kind == "object" and "additionalProperties" in prop:
        return f"map of name to {_type(prop['additionalProperties'])}"
    return kind


def _bounds(prop: dict[str, Any]) -> str:
    found = []
    for p in [prop, prop.get("items", {}), *prop.get("anyOf", [])]:
        for key, sign in (("exclusiveMinimum", "> "), ("minimum", ">= "), ("exclusiveMaximum", "< "), ("maximum", "<= ")):
            if key in p:
                found.append(f"{sign}{p[key]:g}")
        if "pattern" in p:
            found.append(f"pattern `{p['pattern']}`")
    return ", ".join(dict.fromkeys(found))


def _default(prop: dict[str, Any], required: bool) -> str:
    if required:
        return "required"
    if "default" not in prop:
        return ""
    value = prop["default"]
    return "none" if value is None else f"`{json.dumps(value)}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def scenario_reference(schema: dict[str, Any], examples: dict[str, dict[str, Any]] | None = None) -> str:
    """The scenario reference page, from the JSON Schema; raises ``ValueError`` naming every field
    without a description or, numeric, without a unit. ``examples`` by model name, in their keys'
    order (the schema's copies have their keys sorted), else the schema's."""
    defs = dict(schema["$defs"], Scenario=schema)
    missing = [f"{name}.{field}: no description" if "description" not in prop else f"{name}.{field}: no unit"
               for name, model in defs.items() for field, prop in model.get("properties", {}).items()
               if "description" not in prop or (_numeric(prop) and "unit" not in prop)]
    placed = {m for _, models in SECTIONS for m in models}
    missing += [f"{name}: not placed in a section of the reference" for name in defs if name not in placed]
    if missing:
        raise ValueError("the scenario schema is not fully described:\n  " + "\n  ".join(missing))
    out = ["# Scenario reference", "",
           "A scenario is one YAML or JSON document. This page is generated from its JSON Schema, which",
           "`jettison validate --schema` prints and `GET /scenarios/schema` serves. Units are SI;",
           "angles that you type end in `_deg`. A unit of `1` is a pure number; *target's* is the unit of",
           "the dispersed field. Every body-fixed point or axis is typed in stack coordinates at t = 0",
           "(x forward along the stack, y right, z down), see [conventions](conventions.md).", ""]
    for title, models in SECTIONS:
        out += [f"## {title}", ""]
        for name in models:
            model = defs[name]
            out += [f"### {name}", ""]
            if model.get("description"):
                out += [" ".join(model["description"].split()), ""]
            required = set(model.get("required", []))
            out += ["| field | type | unit | default | bounds | meaning |", "| --- | --- | --- | --- | --- | --- |"]
            for field, prop in model.get("properties", {}).items():
                unit = prop.get("unit", "")
                out.append(f"| `{field}` | {_cell(_type(prop))} | {_cell(unit)} | {_cell(_default(prop, field in required))}"
                           f" | {_cell(_bounds(prop))} | {_cell(prop['description'])} |")
            out.append("")
            for example in [examples[name]] if examples and name in examples else model.get("examples", []):
                out += ["Example:", "", "```yaml", yaml.safe_dump(example, sort_keys=False, default_flow_style=None).strip(),
                        "```", ""]
    return "\n".join(out) + "\n"


def cli_reference(parser: argparse.ArgumentParser) -> str:
    """The command-line reference page, from the parser: every command, its arguments and help."""
    out = ["# Command line", "", "Every command exits 0 on success, 2 on a usage error or an invalid scenario (each",
           "problem named by its field), 1 when a campaign fails or a server answers with an error.", "",
           "```text", parser.format_help().strip(), "```", ""]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in sub.choices.items():
        out += [f"## `jettison {name}`", "", "```text", command.format_help().strip(), "```", ""]
    return "\n".join(out)


def settings_reference(fields: dict[str, Any]) -> str:
    """The service's settings (``JETTISON_*`` variables) from the settings model's fields;
    ``ValueError`` for a field without a description."""
    missing = [name for name, f in fields.items() if not f.description]
    if missing:
        raise ValueError("settings without a description: " + ", ".join(missing))
    out = ["# Settings", "", "The service, `jettison run` and every reader of a scenario take these from the",
           "environment. This page is generated from the settings model.", "",
           "| variable | default | meaning |", "| --- | --- | --- |"]
    for name, f in fields.items():
        default = "none" if f.default is None else f"`{f.default}`"
        out.append(f"| `JETTISON_{name.upper()}` | {_cell(default)} | {_cell(f.description)} |")
    return "\n".join(out) + "\n"


def on_files(files: Files, config: Any) -> Files:
    from jettison.cli import parser
    from scenario.descriptions import EXAMPLES
    from scenario.schema import Scenario
    from service.settings import Settings
    try:
        pages = {"reference/scenario.md": scenario_reference(Scenario.model_json_schema(), EXAMPLES),
                 "reference/settings.md": settings_reference(Settings.model_fields),
                 "reference/cli.md": cli_reference(parser())}
    except ValueError as exc:
        raise PluginError(str(exc)) from None
    for uri, text in pages.items():
        files.append(File.generated(config, uri, content=text))
    return files
