"""A campaign report: PNG figures and one self-contained ``report.html`` (figures inlined).

``build(DIR)`` reads the tables of a finished campaign folder, writes ``DIR/report/*.png`` and
``DIR/report.html``. Everything shown comes from those tables and the scenario in their metadata.

A report's size is bounded whatever the scenario: it draws the ``max_items`` most critical
clearance pairs (smallest 0.135th percentile of their minimum clearance) and joints (largest
3-sigma force against their limit, then against none), and names the others, which the tables
hold. A 500-body scenario once gave a 32 MB page of a thousand figures.
"""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from matplotlib.figure import Figure  # the object API renders with Agg; no pyplot, no global backend

from campaign import figures
from campaign.assemble import headline
from campaign.formatting import fmt
from scenario.schema import Scenario
from scenario.validation import validate

MAX_ITEMS = 8          # clearance pairs and joints drawn in a report, each
NAMED = 50             # names of the items not drawn, listed at most


def scenario_of(path: Path) -> tuple[Scenario, dict[str, str]]:
    meta = {k.decode(): v.decode() for k, v in pq.read_schema(path).metadata.items() if k != b"units"}
    return validate(json.loads(meta["scenario"])), meta


def _png(fig: Figure, path: Path) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    path.write_bytes(buf.getvalue())
    return buf.getvalue()


def history_figures(sc: Scenario, hist: pd.DataFrame, samples: pd.DataFrame,
                    joints: list[str] | None = None) -> dict[str, Figure]:
    """One time-history figure per joint (of ``joints``, default all): its body B relative to its body A."""
    out = {}
    pairs = [c.name for c in sc.clearance]
    for j in sc.joints:
        if joints is not None and j.name not in joints:
            continue
        col = f"joint_release_time.{j.name}"
        releases = {int(s): [t] for s, t in zip(samples["sample"], samples[col], strict=True) if t == t} if col in samples else {}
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


def unconditional(sc: Scenario, rows: pd.DataFrame) -> pd.DataFrame:
    """The rows of the unconditional samples (subset simulation's chain levels are conditional on
    small clearances): the distributions, and which items a report draws, are theirs."""
    return rows[rows["sample"] <= sc.sampling.samples] if sc.sampling.method == "subset" else rows


def _quantile(values: pd.Series, q: float) -> float:
    v = values.to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    return float(np.quantile(v, q)) if len(v) else np.nan


def critical(sc: Scenario, samples: pd.DataFrame, max_items: int = MAX_ITEMS) -> tuple[list[str], list[str]]:
    """The clearance pairs and the joints a report draws: at most ``max_items`` of each, the most
    critical first (pairs by their p0.135 minimum clearance, smallest first; joints by their
    p99.865 force over its limit, those with a limit first), on the ok samples."""
    ok = samples[samples.status == "ok"]
    pairs = sorted(sc.clearance, key=lambda c: np.nan_to_num(_quantile(ok[f"clearance_min.{c.name}"], 0.00135), nan=np.inf))

    def joint_key(j) -> tuple[int, float]:
        force = np.nan_to_num(_quantile(ok[f"joint_force_max.{j.name}"], 0.99865), nan=-np.inf)
        limit = sc.criteria.joint_force_limit.get(j.name)
        return (0, -force / limit) if limit else (1, -force)
    joints = sorted(sc.joints, key=joint_key)
    return [c.name for c in pairs[:max_items]], [j.name for j in joints[:max_items]]


def campaign_figures(sc: Scenario, out: Path, pairs: list[str], joints: list[str]) -> dict[str, Figure]:
    """The report's figures, for the clearance ``pairs`` and the ``joints`` it draws."""
    samples = pd.read_parquet(out / "samples.parquet")
    inputs = pd.read_parquet(out / "inputs.parquet")
    sens = pd.read_parquet(out / "sensitivity.parquet")
    sob = pd.read_parquet(out / "sobol.parquet") if (out / "sobol.parquet").exists() else None
    samples, inputs = unconditional(sc, samples), unconditional(sc, inputs)
    ok = samples.status == "ok"
    figs: dict[str, Figure] = {}
    for c in sc.clearance:
        if c.name not in pairs:
            continue
        figs[f"clearance_{c.name}"] = figures.clearance(samples.loc[ok, f"clearance_min.{c.name}"].to_numpy(),
                                                        sc.criteria.min_clearance, c.name)
    for j in sc.joints:
        if j.name not in joints:
            continue
        mlimit = j.release.moment_limit if j.release else None
        figs[f"loads_{j.name}"] = figures.joint_loads(samples.loc[ok, f"joint_force_max.{j.name}"].to_numpy(),
                                                      samples.loc[ok, f"joint_moment_max.{j.name}"].to_numpy(), j.name,
                                                      sc.criteria.joint_force_limit.get(j.name), mlimit)
    if len(sens):
        for metric in ["clearance_min"] + [f"{k}.{j}" for j in joints for k in ("joint_force_max", "joint_moment_max")]:
            if (sens.metric == metric).any():
                figs[f"sensitivity_{metric}"] = figures.tornado(sens, metric)
            if sob is not None and (sob.metric == metric).any():
                figs[f"sobol_{metric}"] = figures.sobol_bars(sob, metric)
        drivers = sens[(sens.metric == "clearance_min") & sens.spearman.notna()].nsmallest(2, "abs_rank").input.tolist()
        if drivers:
            figs["clearance_vs_inputs"] = figures.scatter(inputs, samples, drivers, sc.criteria.min_clearance)
    figs.update(history_figures(sc, pd.read_parquet(out / "histories.parquet"), samples, joints))
    return figs


def _not_drawn(kind: str, names: list[str]) -> str:
    if not names:
        return ""
    listed = ", ".join(names[:NAMED]) + (f" and {len(names) - NAMED} more" if len(names) > NAMED else "")
    return (f"<p>{len(names)} more {html.escape(kind)} not drawn (their rows are in samples.parquet and "
            f"summary.parquet): {html.escape(listed)}</p>")


def _event_text(e: dict) -> str:
    how = (f"subset simulation, {e['n']} simulations, {e['levels']} levels" if e.get("method") == "subset"
           else f"{e['k']}/{e['n']}")
    interval = f"95% CI [{fmt(e['ci_low'])}, {fmt(e['ci_high'])}]"
    if e.get("converged") is False:
        return f"not estimated: {how} did not reach the criterion; level 0 alone gives {interval}"
    return f"{fmt(e['p'])} ({how}), {interval}"


def headline_rows(sc: Scenario, head: dict, joints: list[str] | None = None) -> list[tuple[str, str]]:
    """(label, value) rows of the report's headline table, from :func:`campaign.assemble.headline`
    (the joints of ``joints``, default all)."""
    rows = [("samples", str(head["samples"])), ("failed samples", str(head["failed"]))]
    if head["recontact"]["n"] is not None:
        rows.append((f"P(recontact), clearance < {sc.criteria.min_clearance:g} m", _event_text(head["recontact"])))
    c = head["clearance_min"]
    rows.append(("minimum clearance p0.135 / p50 [m]", f"{fmt(c['p0_135'])} / {fmt(c['p50'])}"))
    for j in sc.joints:
        if joints is not None and j.name not in joints:
            continue
        loads = head["joint_loads_3sigma"].get(j.name, {})
        limit = sc.criteria.joint_force_limit.get(j.name)
        if "joint_force_p99_865" in loads:
            rows.append((f"3-sigma (p99.865) force {j.name} [N]",
                         fmt(loads["joint_force_p99_865"]) + (f" (limit {limit:g})" if limit else "")))
        if "joint_moment_p99_865" in loads:
            rows.append((f"3-sigma (p99.865) moment {j.name} [N m]", fmt(loads["joint_moment_p99_865"])))
        if j.name in head["overload"]:
            rows.append((f"P(overload {j.name})", _event_text(head["overload"][j.name])))
    return rows


def sampling_text(sc: Scenario) -> str:
    s = sc.sampling
    text = f"{s.method}, seed {s.seed}" + (f", {s.samples} per level, p0 {s.seed_fraction:g}" if s.method == "subset" else "")
    if sc.sensitivity is not None:
        text += f"; Sobol' indices from Saltelli's design of {sc.sensitivity.samples} base rows"
    return text


def _table(rows, header=None) -> str:
    head = "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>" if header else ""
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table>{head}{body}</table>"


def build(out: str | Path, max_items: int = MAX_ITEMS) -> Path:
    """Write ``out/report/*.png`` and ``out/report.html`` for the campaign folder ``out``."""
    out = Path(out)
    sc, meta = scenario_of(out / "samples.parquet")
    folder = out / "report"
    folder.mkdir(exist_ok=True)
    ranked = pd.read_parquet(out / "samples.parquet", columns=["sample", "status"]
                             + [f"clearance_min.{c.name}" for c in sc.clearance]
                             + [f"joint_force_max.{j.name}" for j in sc.joints])
    pairs, joints = critical(sc, unconditional(sc, ranked), max_items)
    sections = []
    for name, fig in campaign_figures(sc, out, pairs, joints).items():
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
{_table(headline_rows(sc, headline(sc, out), joints))}
{_not_drawn("joints", [j.name for j in sc.joints if j.name not in joints])}
<h2>Figures</h2>
{''.join(sections)}
{_not_drawn("clearance pairs", [c.name for c in sc.clearance if c.name not in pairs])}
<h2>Scenario</h2>
{_table([("name", sc.name), ("campaign", meta.get("campaign_id", "")), ("scenario sha256", meta.get("scenario_sha256", "")),
         ("software version", meta.get("version", "")), ("sampling", sampling_text(sc))])}
<h3>Dispersions</h3>
{_table(disp, ("target", "distribution", "parameters"))}
</body></html>
"""
    target = out / "report.html"
    tmp = target.with_name(".report.html.tmp")
    tmp.write_text(page)
    tmp.replace(target)
    return target
