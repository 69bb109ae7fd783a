"""Reports from a small real campaign: every figure a sensible PNG, the HTML self-contained and true."""

import base64
import re

import numpy as np
import pandas as pd
import pytest
from matplotlib import image

from campaign import driver
from campaign.report import build, fmt
from jettison.cli import main
from scenario.validation import validate
from tests.helpers import kickoff_campaign
from workers.cluster import Executor

FIGURES = {"clearance_gap", "loads_j", "sensitivity_clearance_min", "sensitivity_joint_force_max.j",
           "sensitivity_joint_moment_max.j", "clearance_vs_inputs", "histories_j"}


@pytest.fixture(scope="module")
def report(tmp_path_factory, client):
    out = tmp_path_factory.mktemp("report")
    driver.run(validate(kickoff_campaign(samples=240, p_fail=0.1)), out, Executor(client), chunk_size=120)
    return out, build(out)


def test_every_figure_is_a_readable_non_blank_png(report):
    out, _ = report
    pngs = {p.stem: p for p in (out / "report").glob("*.png")}
    assert set(pngs) == FIGURES
    for name, path in pngs.items():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        img = image.imread(path)
        h, w = img.shape[:2]
        assert 300 <= h <= 2000 and 400 <= w <= 2500, (name, img.shape)
        ink = np.mean(img[..., :3] < 0.9)                 # share of pixels that are not near-white
        assert 0.01 < ink < 0.6, (name, ink)


def test_html_embeds_every_figure_and_needs_no_network(report):
    out, page = report
    text = page.read_text()
    inlined = re.findall(r'src="data:image/png;base64,([^"]+)"', text)
    assert len(inlined) == len(FIGURES)
    files = {base64.b64encode(p.read_bytes()).decode() for p in (out / "report").glob("*.png")}
    assert set(inlined) == files
    assert not re.search(r'(src|href)="(https?:)?//', text)


def test_html_headline_equals_the_tables(report):
    out, page = report
    text = page.read_text()
    summ = pd.read_parquet(out / "summary.parquet").set_index("metric")
    probs = pd.read_parquet(out / "probabilities.parquet").set_index("event")
    r = probs.loc["recontact"]
    assert f"{fmt(float(r.p))} ({int(r.k)}/{int(r.n)}), 95% CI [{fmt(float(r.ci_low))}, {fmt(float(r.ci_high))}]" in text
    c = summ.loc["clearance_min"]
    assert f"{fmt(float(c.p0_135))} / {fmt(float(c.p50))}" in text
    assert f"{fmt(float(summ.loc['joint_force_max.j', 'p99_865']))} (limit 1e+06)" in text
    assert fmt(float(summ.loc["joint_moment_max.j", "p99_865"])) in text
    assert "<td>samples</td><td>240</td>" in text
    assert "joints.j.release.at" in text and "bernoulli" in text          # the dispersions table


def test_report_and_simulate_plot_from_the_cli(report, tmp_path, capsys):
    out, _ = report
    assert main(["report", str(out)]) == 0
    assert main(["report", str(tmp_path)]) == 2
    assert "not a finished campaign folder" in capsys.readouterr().err
    import yaml
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(kickoff_campaign(t_end=0.1)))
    assert main(["simulate", str(path), "--out", str(tmp_path / "sim"), "--plot"]) == 0
    png = tmp_path / "sim" / "histories_j.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and image.imread(png).shape[1] >= 400


def test_a_report_draws_only_the_most_critical_joints_and_names_the_rest(tmp_path):
    """The bound that keeps a 500-body report small, on lea_pusher's two joints with room for one:
    the joint drawn is the one with the larger 3-sigma force in summary.parquet (neither has a
    limit), the other is named, not drawn; with room for both, both are drawn."""
    from campaign.compute import InProcess
    from jettison import examples
    from scenario.validation import load
    sc = load(examples.path("lea_pusher.yaml"))
    sc = sc.model_copy(update={"sampling": sc.sampling.model_copy(update={"samples": 30})})
    driver.run(sc, tmp_path, InProcess(), chunk_size=30)
    summ = pd.read_parquet(tmp_path / "summary.parquet").set_index("metric")
    force = {j.name: float(summ.loc[f"joint_force_max.{j.name}", "p99_865"]) for j in sc.joints}
    top, other = sorted(force, key=force.get, reverse=True)
    assert force[top] > 1.01 * force[other]              # the ranking is not a tie decided by rounding
    text = build(tmp_path, max_items=1).read_text()
    drawn = {p.stem for p in (tmp_path / "report").glob("*.png")}
    assert f"loads_{top}" in drawn and f"histories_{top}" in drawn
    assert f"loads_{other}" not in drawn and f"histories_{other}" not in drawn
    assert "1 more joints not drawn" in text and f": {other}</p>" in text
    assert f"3-sigma (p99.865) force {other}" not in text
    for p in (tmp_path / "report").glob("*.png"):
        p.unlink()
    text = build(tmp_path, max_items=2).read_text()
    assert {f"loads_{top}", f"loads_{other}"} <= {p.stem for p in (tmp_path / "report").glob("*.png")}
    assert "not drawn" not in text


def test_a_load_every_sample_shares_is_one_bar_named_so():
    """A weld holding a spring's preload carries it in every sample, equal to rounding: numpy
    cannot cut that range into bins, and the figure says what it is instead."""
    import numpy as np

    from campaign.figures import joint_loads
    force = 2000.0 + np.array([0.0, 2.3e-13, -4.5e-13, 0.0])
    fig = joint_loads(force, np.full(4, 3.0e-15), "clamp", None, None)
    titles = [ax.get_title() for ax in fig.axes]
    assert "the same in every sample: 2000" in titles
    assert sum(p.get_height() for p in fig.axes[0].patches) == 4
