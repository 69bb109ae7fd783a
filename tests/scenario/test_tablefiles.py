"""Aero tables in CSV and Parquet files beside the scenario, inlined at load time."""

import numpy as np
import pandas as pd
import pytest
import yaml

from scenario.problems import ScenarioError
from scenario.validation import load, load_document
from tests.helpers import one_body

MACH, ALPHA = [2.0, 4.0], [-5.0, 0.0, 5.0]


def grid_frame():
    rows = [{"alpha_deg": a, "mach": m, "CN": 0.1 * a + m, "Cm": -0.01 * a} for m in MACH for a in ALPHA]
    return pd.DataFrame(rows).sample(frac=1.0, random_state=3)          # any row order


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_a_table_file_equals_the_same_table_inline(tmp_path, suffix):
    df = grid_frame()[["mach", "alpha_deg", "CN", "Cm"]]
    path = tmp_path / f"free.{suffix}"
    df.to_csv(path, index=False) if suffix == "csv" else df.to_parquet(path)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(one_body(free={"file": path.name})))
    sc = load(tmp_path / "s.yaml")
    t = sc.bodies[0].aero.free
    assert t.axes == {"mach": MACH, "alpha_deg": ALPHA}
    want = np.array([[0.1 * a + m for a in ALPHA] for m in MACH])
    np.testing.assert_allclose(np.array(t.coefficients["CN"]), want)
    assert load_document(tmp_path / "s.yaml")["bodies"][0]["aero"]["free"]["axes"]["mach"] == MACH


@pytest.mark.parametrize("spoil, text", [
    (lambda df: df.iloc[1:], "not a complete grid"),
    (lambda df: df.assign(CN=np.where(df.index == 2, np.nan, df.CN)), "finite"),
    (lambda df: df.rename(columns={"Cm": "Cmq"}), "1 unknown column(s)"),
])
def test_bad_table_files_name_the_file_field(tmp_path, spoil, text):
    spoil(grid_frame()).to_csv(tmp_path / "free.csv", index=False)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(one_body(free={"file": "free.csv"})))
    with pytest.raises(ScenarioError) as err:
        load(tmp_path / "s.yaml")
    assert [p.path for p in err.value.problems] == ["bodies[0].aero.free.file"]
    assert text in err.value.problems[0].message
