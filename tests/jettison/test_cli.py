"""The CLI on real files: exit codes, Parquet tables read back by independent readers."""

import json
import subprocess
import sys

import duckdb
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from jettison import examples
from jettison.cli import main


def test_validate_ok_and_errors(tmp_path, capsys):
    assert main(["validate", str(examples.path("stage_skirt.yaml"))]) == 0
    # the item's name beside its index, the line in the file (found in the text written), the value given
    for field, value, message in (("mass", -5, "bodies[0] (lower_stage).mass (line {}): Input should be greater than 0"
                                                " (got -5)"),
                                  ("ghost", None, "joints[0] (separation_plane).bodies[1] (line {}): unknown body 'ghost'")):
        doc = yaml.safe_load(examples.path("stage_skirt.yaml").read_text())
        if field == "mass":
            doc["bodies"][0]["mass"] = value
        else:
            doc["joints"][0]["bodies"][1] = "ghost"
        bad = tmp_path / "bad.yaml"
        bad.write_text(yaml.safe_dump(doc, sort_keys=False))
        text = bad.read_text().splitlines()
        line = 1 + (next(i for i, t in enumerate(text) if t.strip() == "mass: -5") if field == "mass"
                    else next(i for i, t in enumerate(text) if t.strip() == "- ghost"))
        assert main(["validate", str(bad)]) == 2
        assert message.format(line) in capsys.readouterr().err


def test_usage_error_exits_2():
    proc = subprocess.run([sys.executable, "-m", "jettison.cli", "simulate"], capture_output=True, text=True)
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
    assert sorted(p.name for p in tmp_path.iterdir()) == examples.files()
    assert "ground_test_measured.csv" in examples.files()
    assert {"stage_skirt.yaml", "payload_kickoff.yaml", "composite_orbit.yaml", "lea_pusher.yaml"} <= set(examples.names())


@pytest.mark.parametrize("args, message", [
    (["-n", "0"], "sampling.samples: Input should be greater than or equal to 1"),
    (["-n", "20000000"], "sampling.samples: 20000000 is over the limit"),
    (["--seed", "-3"], "sampling.seed: Input should be greater than or equal to 0"),
])
def test_run_rejects_bad_sampling_with_exit_2(tmp_path, capsys, args, message):
    assert main(["run", str(examples.path("stage_skirt.yaml")), "--out", str(tmp_path), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "samples.parquet").exists()


def test_run_usage_errors_exit_2():
    for args in (["--chunk-size", "0"], ["--chunk-size", "x"], []):
        proc = subprocess.run([sys.executable, "-m", "jettison.cli", "run", *args,
                               *(["x.yaml"] if args else [])], capture_output=True, text=True)
        assert proc.returncode == 2, args


def test_run_prints_progress_and_the_headline(tmp_path, capsys):
    from tests.helpers import kickoff_campaign
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(kickoff_campaign(samples=1000, p_fail=0.5, t_end=0.3)))
    out = tmp_path / "out"
    assert main(["run", str(path), "-n", "60", "--seed", "4", "--chunk-size", "30", "--workers", "1",
                 "--out", str(out)]) == 0
    text = capsys.readouterr()
    assert "60/60 samples, 0 failed" in text.err
    probs = pd.read_parquet(out / "probabilities.parquet").set_index("event")
    k = probs.loc["recontact", "k"]
    assert f"P(recontact < 0 m)  {k / 60:.4g}  ({k}/60)" in text.out
    assert "3-sigma (p99.865) j: force" in text.out
    meta = json.loads(pq.read_schema(out / "samples.parquet").metadata[b"scenario"])
    assert meta["sampling"] == {"method": "random", "samples": 60, "seed": 4}


def test_version_and_the_examples_listed_with_a_line_each(capsys):
    import core
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"jettison {core.__version__}"
    assert main(["examples", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == examples.names()
    # each line is the first sentence of that scenario's own description
    for line in lines:
        name, text = line.split(maxsplit=1)
        assert yaml.safe_load(examples.path(name).read_text())["description"].startswith(text)


def test_a_missing_file_is_named_as_missing(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    missing = tmp_path / "nope.yaml"
    assert capsys.readouterr().err.strip() == f"jettison validate: cannot read {missing}: No such file or directory"


def test_an_unknown_nested_field_suggests_the_nearest(tmp_path, capsys):
    doc = yaml.safe_load(examples.path("stage_skirt.yaml").read_text())
    doc["forces"][1]["stifness"] = doc["forces"][1].pop("stiffness")
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    assert main(["validate", str(tmp_path / "s.yaml")]) == 2
    err = capsys.readouterr().err
    name = doc["forces"][1]["name"]
    assert f"forces[1] ({name}).stifness" in err and "unknown field; did you mean 'stiffness'?" in err
    assert f"forces[1] ({name}).stiffness" in err and "Field required" in err


def test_the_serve_banner_names_address_data_cluster_and_token(tmp_path):
    from jettison.cli import serve_banner
    from service.settings import Settings
    open_ = "\n".join(serve_banner(Settings(data_dir=tmp_path, workers=3), "127.0.0.1", 8123))
    assert "http://127.0.0.1:8123" in open_ and str(tmp_path.resolve()) in open_
    assert "local dask cluster of 3 worker processes" in open_ and "not set: anyone" in open_
    guarded = "\n".join(serve_banner(Settings(data_dir=tmp_path, api_token="s3cret", scheduler="tcp://h:8786"), "::1", 80))
    assert "http://[::1]:80" in guarded and "tcp://h:8786" in guarded and "token        set" in guarded
    assert "s3cret" not in guarded


def test_a_headline_without_clearance_pairs_says_recontact_is_not_monitored():
    from jettison.headline import text
    head = {"samples": 10, "failed": 0, "clearance_pairs": 0, "min_clearance": 0.0,
            "recontact": {"k": 0, "n": 10, "p": 0.0, "ci_low": 0.0, "ci_high": 0.3},
            "clearance_min": {"p0_135": None, "p50": None, "min": None},
            "joint_loads_3sigma": {"ball": {"joint_force_p99_865": 2.8e-12, "joint_moment_p99_865": 4.0}},
            "sensitivity": []}
    out = text("orbit", head)
    assert "not monitored (the scenario has no clearance pairs)" in out and "P(recontact" not in out
    assert "force < 1e-06 N (none)" in out and "moment 4 N m" in out


def test_warmup_finds_the_compiled_kernel(capsys):
    from core.fused.cache import cache_dir, compiled
    assert main(["warmup"]) == 0
    out = capsys.readouterr()
    assert compiled() and f"cached in {cache_dir()}" in out.out
    # compiled here already (the suite's earlier tests) or by this call: announced either way
    assert "simulation kernel" in out.err and "done in" in out.err


@pytest.mark.parametrize("variable, value, text", [
    ("JETTISON_MAX_SAMPLES", "0", "JETTISON_MAX_SAMPLES: Input should be greater than or equal to 1 (got '0')"),
    ("JETTISON_MAX_STEPS", "abc", "JETTISON_MAX_STEPS: Input should be a valid integer"),
    ("JETTISON_MAX_WORK", "nan", "JETTISON_MAX_WORK: Input should be greater than 0 (got 'nan')"),
    ("JETTISON_CHUNK_MEMORY", "1", "JETTISON_CHUNK_MEMORY: Input should be greater than or equal to 1048576"),
])
def test_a_bad_setting_is_named_with_exit_2(monkeypatch, capsys, variable, value, text):
    monkeypatch.setenv(variable, value)
    assert main(["validate", str(examples.path("stage_skirt.yaml"))]) == 2
    assert text in capsys.readouterr().err


def test_output_folders_and_ids_are_checked_before_anything_is_written(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", str(examples.path("stage_skirt.yaml")), "--out", "/dev/null/x"]) == 2
    assert "jettison simulate: --out /dev/null/x: Not a directory" in capsys.readouterr().err
    for command in ("status", "download", "cancel"):
        assert main([command, "../../escaped-dir", "--server", "http://127.0.0.1:9"]) == 2
        assert "'../../escaped-dir' is not a campaign id" in capsys.readouterr().err
    assert not (tmp_path.parent.parent / "escaped-dir").exists() and not list(tmp_path.iterdir())


def test_report_on_a_folder_of_empty_tables_says_so(tmp_path, capsys):
    from campaign.folder import TABLES
    for t in TABLES:
        (tmp_path / f"{t}.parquet").write_bytes(b"")
    assert main(["report", str(tmp_path)]) == 2
    assert f"{tmp_path / 'inputs.parquet'}: not a Parquet table" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["nan", "inf", "0", "-0.1", "1.5", "abc"])
def test_ci_width_must_be_a_width(value, capsys):
    with pytest.raises(SystemExit) as done:
        main(["run", str(examples.path("stage_skirt.yaml")), "--ci-width", value])
    assert done.value.code == 2 and "--ci-width: must be a number in (0, 1]" in capsys.readouterr().err


def test_a_measured_file_with_a_header_only_or_a_column_twice_is_named(tmp_path, capsys):
    (tmp_path / "header.csv").write_text("t,x.vehicle\n")
    (tmp_path / "twice.csv").write_text("t,x.vehicle,x.vehicle\n0,0,0\n0.1,1,1\n")
    for name, text in (("header.csv", "has no rows (a header only)"),
                       ("twice.csv", "x.vehicle: is a column name given more than once")):
        assert main(["compare", str(examples.path("ground_test.yaml")), str(tmp_path / name),
                     "--out", str(tmp_path / "o")]) == 2
        assert text in capsys.readouterr().err
