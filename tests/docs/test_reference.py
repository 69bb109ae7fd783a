"""The generated reference pages: every schema field described, every example a valid element."""

import importlib.util
from pathlib import Path

import pytest

from scenario import schema
from scenario.descriptions import EXAMPLES
from scenario.schema import Scenario

_spec = importlib.util.spec_from_file_location("docs_hooks", Path(__file__).resolve().parents[2] / "docs" / "hooks.py")
hooks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hooks)


def test_every_field_has_a_description_and_every_number_a_unit():
    page = hooks.scenario_reference(Scenario.model_json_schema())
    assert "| `mass` | number | kg | none | > 0 |" in page      # Body.mass: type, unit, default, bound, from the schema
    assert "### Spring" in page and "preload: 5000.0" in page    # its example, as YAML


def test_a_field_without_a_description_fails_the_build():
    doc = Scenario.model_json_schema()
    del doc["$defs"]["Spring"]["properties"]["stroke"]["description"]
    doc["$defs"]["Body"]["properties"]["mass"].pop("unit")
    with pytest.raises(ValueError, match="Spring.stroke: no description") as err:
        hooks.scenario_reference(doc)
    assert "Body.mass: no unit" in str(err.value)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_every_example_is_a_valid_element(name):
    getattr(schema, name).model_validate(EXAMPLES[name])


def test_the_cli_page_lists_every_command():
    from jettison.cli import parser
    page = hooks.cli_reference(parser())
    for command in ("run", "simulate", "validate", "serve", "submit", "warmup", "examples"):
        assert f"## `jettison {command}`" in page


def test_the_settings_page_names_every_variable_and_needs_descriptions():
    from service.settings import Settings
    page = hooks.settings_reference(Settings.model_fields)
    assert "| `JETTISON_READ_TIMEOUT` | `10.0` |" in page and "| `JETTISON_MAX_HISTORY_BYTES` |" in page
    fields = dict(Settings.model_fields)
    fields["max_steps"] = fields["max_steps"].__class__(annotation=int, default=1)
    with pytest.raises(ValueError, match="max_steps"):
        hooks.settings_reference(fields)
