"""A campaign report: PNG figures and one self-contained ``report.html`` (figures inlined).

``build(DIR)`` reads the tables of a finished campaign folder, writes ``DIR/report/*.png`` and
``DIR/report.html``. Everything shown comes from those tables and the scenario in their metadata.
"""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
from matplotlib.figure import Figure  # the object API renders with Agg; no pyplot, no global backend

from service import figures
from service.scenario import Scenario
from service.validation import validate


def fmt(v) -> str:
    """How numbers appear in the report (4 significant digits, n/a for missing)."""
    if v is None or (isinstance(v, float) and v != v):
        return "n/a"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def scenario_of(path: Path) -> tuple[Scenario, dict[str, str]]:
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(path).metadata.items() if k != b"units"}
    return validate(json.loads(meta["scenario"])), meta


def _png(fig: Figure, path: Path) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    path.write_bytes(buf.getvalue())
    return buf.getvalue()


def history_figures(sc: Scenario, hist: pd.DataFrame, samples: pd.DataFrame) -> dict[str, Figure]:
    """One time-history figure per joint: its body B relative to its body A."""
    out = {}
    pairs = [c.name for c in sc.clearance]
    for j in sc.joints:
        col = f"joint_release_time.{j.name}"
        releases = {int(s): [t] for s, t in zip(samples["sample"], samples[col]) if t == t} if col in samples else {}
        out[f"histories_{j.name}"] = figures.histories(hist, j.bodies[0], j.bodies[1], j.name, releases, pairs,
                                                       sc.criteria.min_clearance)
    return out


def plot_histories(out: Path) -> list[Path]:
    """The time-history figures of a ``jettison simulate`` folder (``DIR/histories_<joint>.png``)."""
    sc, _ = scenario_of(out / "samples.parquet")
    made = history_figures(sc, pd.read_parquet(out / "histories.parquet"), pd.read_parquet(out / "samples.parquet"))
    paths = []
    for name, fig in made.items():
        _png(fig, out / f"{name}.png")
        paths.append(out / f"{name}.png")
    return paths


def campaign_figures(sc: Scenario, out: Path) -> dict[str, Figure]:
    samples = pd.read_parquet(out / "samples.parquet")
    inputs = pd.read_parquet(out / "inputs.parquet")
    sens = pd.read_parquet(out / "sensitivity.parquet")
    ok = samples.status == "ok"
    figs: dict[str, Figure] = {}
    for c in sc.clearance:
        figs[f"clearance_{c.name}"] = figures.clearance(samples.loc[ok, f"clearance_min.{c.name}"].to_numpy(),
                                                        sc.criteria.min_clearance, c.name)
    for j in sc.joints:
        mlimit = j.release.moment_limit if j.release else None
        figs[f"loads_{j.name}"] = figures.joint_loads(samples.loc[ok, f"joint_force_max.{j.name}"].to_numpy(),
                                                      samples.loc[ok, f"joint_moment_max.{j.name}"].to_numpy(), j.name,
                                                      sc.criteria.joint_force_limit.get(j.name), mlimit)
    if len(sens):
        for metric in ["clearance_min"] + [f"{k}.{j.name}" for j in sc.joints for k in ("joint_force_max", "joint_moment_max")]:
            if (sens.metric == metric).any():
                figs[f"sensitivity_{metric}"] = figures.tornado(sens, metric)
        drivers = sens[(sens.metric == "clearance_min") & sens.spearman.notna()].nsmallest(2, "abs_rank").input.tolist()
        if drivers:
            figs["clearance_vs_inputs"] = figures.scatter(inputs, samples, drivers, sc.criteria.min_clearance)
    figs.update(history_figures(sc, pd.read_parquet(out / "histories.parquet"), samples))
    return figs


def headline_rows(sc: Scenario, out: Path) -> list[tuple[str, str]]:
    """(label, value) rows of the report's headline table, from summary and probabilities."""
    summ = pd.read_parquet(out / "summary.parquet").set_index("metric")
    probs = pd.read_parquet(out / "probabilities.parquet").set_index("event")
    n_rows = pq.read_metadata(out / "samples.parquet").num_rows
    rows = [("samples", str(n_rows)), ("failed samples", fmt(int(summ["n_failed"].iloc[0]) if len(summ) else 0))]
    if "recontact" in probs.index:
        r = probs.loc["recontact"]
        rows.append((f"P(recontact), clearance < {sc.criteria.min_clearance:g} m",
                     f"{fmt(float(r.p))} ({int(r.k)}/{int(r.n)}), 95% CI [{fmt(float(r.ci_low))}, {fmt(float(r.ci_high))}]"))
    if "clearance_min" in summ.index:
        c = summ.loc["clearance_min"]
        rows.append(("minimum clearance p0.135 / p50 [m]", f"{fmt(float(c.p0_135))} / {fmt(float(c.p50))}"))
    for j in sc.joints:
        for key, unit in (("joint_force_max", "N"), ("joint_moment_max", "N m")):
            m = f"{key}.{j.name}"
            if m in summ.index:
                limit = sc.criteria.joint_force_limit.get(j.name) if key == "joint_force_max" else None
                text = fmt(float(summ.loc[m, "p99_865"])) + (f" (limit {limit:g})" if limit else "")
                rows.append((f"3-sigma (p99.865) {key.split('_')[1]} {j.name} [{unit}]", text))
        ev = f"overload.{j.name}"
        if ev in probs.index:
            r = probs.loc[ev]
            rows.append((f"P(overload {j.name})", f"{fmt(float(r.p))} ({int(r.k)}/{int(r.n)}), 95% CI"
                         f" [{fmt(float(r.ci_low))}, {fmt(float(r.ci_high))}]"))
    return rows


def _table(rows, header=None) -> str:
    head = "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>" if header else ""
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table>{head}{body}</table>"


def build(out: str | Path) -> Path:
    """Write ``out/report/*.png`` and ``out/report.html`` for the campaign folder ``out``."""
    out = Path(out)
    sc, meta = scenario_of(out / "samples.parquet")
    folder = out / "report"
    folder.mkdir(exist_ok=True)
    sections = []
    for name, fig in campaign_figures(sc, out).items():
        data = base64.b64encode(_png(fig, folder / f"{name}.png")).decode()
        sections.append(f'<figure id="{html.escape(name)}"><img alt="{html.escape(name)}" '
                        f'src="data:image/png;base64,{data}"><figcaption>{html.escape(name)}</figcaption></figure>')
    disp = [(d.target, d.distribution, ", ".join(f"{k}={v}" for k, v in d.model_dump(exclude={"target", "distribution"}).items()
                                                if v is not None)) for d in sc.dispersions]
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Jettison report: {html.escape(sc.name)}</title>
<style>body{{font-family:sans-serif;max-width:1500px;margin:auto;padding:1em}}table{{border-collapse:collapse;margin:1em 0}}
td,th{{border:1px solid #bbb;padding:3px 8px;text-align:left}}img{{max-width:100%}}figure{{margin:1.5em 0}}</style>
</head><body>
<h1>Separation campaign: {html.escape(sc.name)}</h1>
<h2>Headline</h2>
{_table(headline_rows(sc, out))}
<h2>Figures</h2>
{''.join(sections)}
<h2>Scenario</h2>
{_table([("name", sc.name), ("campaign", meta.get("campaign_id", "")), ("scenario sha256", meta.get("scenario_sha256", "")),
         ("software version", meta.get("version", "")), ("sampling", f"{sc.sampling.method}, seed {sc.sampling.seed}")])}
<h3>Dispersions</h3>
{_table(disp, ("target", "distribution", "parameters"))}
</body></html>
"""
    target = out / "report.html"
    tmp = target.with_name(".report.html.tmp")
    tmp.write_text(page)
    tmp.replace(target)
    return target
