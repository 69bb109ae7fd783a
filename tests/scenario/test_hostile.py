"""Hostile and loose input (SPEC 16): strict types, table files confined to the scenario's folder
and never quoted, YAML that would explode, names that are not folder names."""

import copy
import time

import pytest
import yaml

from jettison.cli import main
from scenario.problems import ScenarioError
from scenario.validation import load, validate
from tests.helpers import one_body, two_bodies

SECRET = "JETTISON_API_TOKEN=s3cr3t-value"


@pytest.mark.parametrize("where, value", [
    (("bodies", 0, "mass"), True), (("bodies", 0, "mass"), "5"), (("bodies", 0, "inertia"), [True, 1, 1, 0, 0, 0]),
    (("bodies", 0, "inertia"), ["500", 800, 900, 0, 0, 0]), (("bodies", 0, "cg", 1), False),
    (("simulation", "dt"), "0.001"), (("simulation", "t_end"), True),
])
def test_booleans_and_strings_are_not_numbers(where, value):
    doc = two_bodies()
    target = doc
    for key in where[:-1]:
        target = target[key]
    target[where[-1]] = value
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    field = ".".join(f"[{k}]" if isinstance(k, int) else k for k in where).replace(".[", "[")
    assert any(p.path == field for p in err.value.problems), (field, err.value.problems)


def test_exponents_without_a_sign_are_numbers_in_yaml(tmp_path):
    """YAML 1.1 reads 5.0e4 as a string; with strict types it must still be the number users mean."""
    text = yaml.safe_dump(two_bodies()).replace("dt: 0.001", "dt: 1e-3").replace("mass: 1000.0", "mass: 1.0e3")
    (tmp_path / "s.yaml").write_text(text)
    sc = load(tmp_path / "s.yaml")
    assert sc.simulation.dt == 1e-3 and sc.bodies[0].mass == 1000.0


@pytest.mark.parametrize("name", ["..", ".", "...", "a/b", ""])
def test_a_name_is_a_folder_name(name):
    doc = two_bodies()
    doc["name"] = name
    with pytest.raises(ScenarioError, match="name"):
        validate(doc)


def test_description_is_bounded():
    doc = two_bodies()
    doc["description"] = "x" * (64 * 1024 + 1)
    with pytest.raises(ScenarioError, match="description"):
        validate(doc)
    doc["description"] = "x" * (64 * 1024)
    validate(doc)


def test_table_files_outside_the_scenario_folder_are_refused(tmp_path, capsys):
    (tmp_path / "secret.csv").write_text(SECRET + "\n1\n")
    inner = tmp_path / "scenario"
    inner.mkdir()
    for ref in ("../secret.csv", str(tmp_path / "secret.csv"), "/proc/self/environ"):
        (inner / "s.yaml").write_text(yaml.safe_dump(one_body(free={"file": ref})))
        assert main(["validate", str(inner / "s.yaml")]) == 2
        err = capsys.readouterr().err
        assert "bodies[0].aero.free.file" in err and "outside the scenario's folder" in err
        assert "s3cr3t" not in err


@pytest.mark.parametrize("content", [SECRET + "\nCN\n1\n", SECRET + "," + SECRET + "\n1,2\n", "\x00\x01binary\xff"])
def test_a_malformed_table_file_is_named_and_never_quoted(tmp_path, capsys, content):
    (tmp_path / "free.csv").write_bytes(content.encode("latin-1"))
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(one_body(free={"file": "free.csv"})))
    assert main(["validate", str(tmp_path / "s.yaml")]) == 2
    err = capsys.readouterr().err
    assert "bodies[0].aero.free.file: free.csv:" in err and "s3cr3t" not in err and "binary" not in err


def test_an_alias_bomb_is_refused_without_expanding(tmp_path, capsys):
    """Nine levels of ten aliases: 677 bytes that stand for 10^9 strings."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in range(1, 9):
        prev, cur = chr(ord("a") + k - 1), chr(ord("a") + k)
        lines.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 10) + "]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\nname: bomb\n")
    t = time.monotonic()
    assert main(["validate", str(path)]) == 2
    assert time.monotonic() - t < 10
    assert "expands to more than" in capsys.readouterr().err


def test_deep_nesting_is_refused(tmp_path, capsys):
    path = tmp_path / "deep.yaml"
    path.write_text("name: deep\nx: " + "[" * 70 + "]" * 70 + "\n")
    assert main(["validate", str(path)]) == 2
    assert "nests deeper than 64 levels" in capsys.readouterr().err


def test_a_shared_anchor_within_the_limit_is_fine(tmp_path):
    doc = two_bodies()
    text = yaml.safe_dump(doc).replace("inertia:\n  - 500.0", "inertia: &i\n  - 500.0", 1)
    assert copy.deepcopy(doc) == yaml.safe_load(text)
    (tmp_path / "s.yaml").write_text(text)
    load(tmp_path / "s.yaml")


def test_a_count_may_be_an_integral_float_but_not_a_fraction_a_boolean_or_a_string():
    doc = two_bodies()
    doc["sampling"] = {"samples": 1e3, "seed": 2.0}       # JSON writers give 1e3 as a float
    assert validate(doc).sampling.samples == 1000
    for bad in (2.5, True, "10"):
        doc["sampling"] = {"samples": bad}
        with pytest.raises(ScenarioError, match="sampling.samples"):
            validate(doc)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_an_integer_python_will_not_convert_is_refused_by_its_field(tmp_path, suffix):
    """A 5000-digit integer is over Python's conversion limit (4300 digits): a ValueError with no
    field, once; now the field that holds it is named."""
    import json
    doc = two_bodies()
    text = (json.dumps(doc) if suffix == ".json" else yaml.safe_dump(doc, sort_keys=False)).replace(
        "1000.0", "9" * 5000, 1)
    path = tmp_path / f"s{suffix}"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load(path)
    (problem,) = err.value.problems
    assert problem.path == "bodies[0].mass" and "an integer of 5000 digits" in problem.message


@pytest.mark.parametrize("suffix, text, key", [
    (".yaml", "name: a\nsimulation: {t_end: 1, dt: 0.1}\nname: b\n", "name"),
    (".yaml", "name: a\nsimulation:\n  t_end: 1\n  dt: 0.1\n  dt: 0.2\n", "dt"),
    (".json", '{"name": "a", "simulation": {"t_end": 1, "dt": 0.1, "t_end": 2}}', "t_end"),
])
def test_a_key_given_twice_is_refused_by_name(tmp_path, suffix, text, key):
    path = tmp_path / f"s{suffix}"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=f"duplicate key '{key}'"):
        load(path)


def test_pipes_and_devices_are_not_read(tmp_path, capsys):
    """A FIFO would block the reader forever and /dev/zero never end: refused before any read."""
    import os
    os.mkfifo(tmp_path / "pipe.yaml")
    start = time.monotonic()
    for path, kind in ((tmp_path / "pipe.yaml", "a pipe"), ("/dev/zero", "a device or socket"), (tmp_path, "a folder")):
        assert main(["validate", str(path)]) == 2
        assert f"cannot read {path}: not a regular file ({kind})" in capsys.readouterr().err
    assert time.monotonic() - start < 5


def test_a_table_file_that_is_a_pipe_or_holds_a_nul_is_named(tmp_path):
    import os
    doc = two_bodies()
    doc["bodies"][1]["aero"] = {"reference": {"area": 1.0, "length": 1.0, "moment_point": [0, 0, 0]},
                                "free": {"file": "pipe.csv"}}
    os.mkfifo(tmp_path / "pipe.csv")
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ScenarioError) as err:
        load(tmp_path / "s.yaml")
    assert err.value.problems[0].path == "bodies[1].aero.free.file"
    assert "not a regular file (a pipe)" in err.value.problems[0].message
    doc["bodies"][1]["aero"]["free"]["file"] = "a\0b.csv"
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ScenarioError) as err:
        load(tmp_path / "s.yaml")
    assert err.value.problems[0].path == "bodies[1].aero.free.file" and "NUL" in err.value.problems[0].message
