"""The CLI on real files: exit codes, Parquet tables read back by independent readers."""

import json
import subprocess
import sys

import duckdb
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

import examples
from service.cli import main


def test_validate_ok_and_errors(tmp_path, capsys):
    assert main(["validate", str(examples.path("stage_skirt.yaml"))]) == 0
    for field, value, message in (("mass", -5, "bodies[0].mass: Input should be greater than 0"),
                                  ("ghost", None, "joints[0].bodies[1]: unknown body 'ghost'")):
        doc = yaml.safe_load(examples.path("stage_skirt.yaml").read_text())
        if field == "mass":
            doc["bodies"][0]["mass"] = value
        else:
            doc["joints"][0]["bodies"][1] = "ghost"
        bad = tmp_path / "bad.yaml"
        bad.write_text(yaml.safe_dump(doc))
        assert main(["validate", str(bad)]) == 2
        assert message in capsys.readouterr().err


def test_usage_error_exits_2():
    proc = subprocess.run([sys.executable, "-m", "service.cli", "simulate"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "usage" in proc.stderr


def test_schema_is_json_schema(capsys):
    assert main(["validate", "--schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert "bodies" in schema["properties"] and "simulation" in schema["required"]


def test_simulate_writes_tables_with_units(tmp_path, capsys):
    doc = yaml.safe_load(examples.path("stage_skirt.yaml").read_text())
    doc["simulation"]["t_end"] = 0.3
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    assert "joint_force_max.separation_plane" in capsys.readouterr().out
    samples = pq.read_table(out / "samples.parquet")
    assert samples.num_rows == 1
    assert samples.schema.field("joint_force_max.separation_plane").metadata[b"unit"] == b"N"
    units = json.loads(samples.schema.metadata[b"units"])
    assert units["relative_angle_end.separation_plane"] == "deg"
    assert len(samples.schema.metadata[b"scenario_sha256"]) == 64
    df = pd.read_parquet(out / "samples.parquet")
    # the weld holds the four spring preloads until it is released at 0.05 s
    assert df["joint_force_max.separation_plane"].iloc[0] == pytest.approx(3 * 4000 + 3400, rel=1e-9)
    assert df["joint_release_time.separation_plane"].iloc[0] == pytest.approx(0.05)
    hist = duckdb.sql(f"select body, count(*) n, min(t) t0, max(t) t1 from '{out / 'histories.parquet'}'"
                      " group by body order by body").fetchall()
    assert hist == [("lower_stage", 16, 0.0, pytest.approx(0.3)), ("upper_stage", 16, 0.0, pytest.approx(0.3))]


def test_examples_command_writes_every_example(tmp_path):
    assert main(["examples", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == examples.names()
    assert {"stage_skirt.yaml", "payload_kickoff.yaml", "composite_orbit.yaml", "lea_pusher.yaml"} <= set(examples.names())
