"""The closing lines of ``jettison run`` and ``jettison status``: a campaign's headline in words."""

from __future__ import annotations

from typing import Any

from campaign.formatting import fmt

# a load this small is the constraint solve's rounding, not a load (a free-floating joint)
ROUNDING_N = 1e-6


def amount(v: Any, unit: str) -> str:
    if isinstance(v, float) and abs(v) < ROUNDING_N:
        return f"< {ROUNDING_N:g} {unit} (none)"
    return f"{fmt(v)} {unit}"


def interval(e: dict[str, Any]) -> str:
    return f"95% CI [{fmt(e.get('ci_low'))}, {fmt(e.get('ci_high'))}]"


def text(name: str, head: dict[str, Any]) -> str:
    """The headline of campaign ``name`` (``campaign.assemble.headline``'s dict) as lines."""
    lines = [f"campaign {name!r}: {head['samples']} samples, {head['failed']} failed"]
    r, c = head["recontact"], head["clearance_min"]
    if head.get("clearance_pairs", 1) == 0:
        lines.append("  recontact: not monitored (the scenario has no clearance pairs)")
    else:
        below = head.get("min_clearance", 0.0)
        how = (f"subset simulation: {r['n']} simulations, {r['levels']} levels" if r.get("method") == "subset"
               else f"{r['k']}/{r['n']}")
        if r.get("converged") is False:
            lines.append(f"  P(recontact < {below:g} m)  not estimated: subset simulation did not reach clearance"
                         f" < {below:g} m in {r['levels']} levels ({r['n']} simulations); its level 0 alone gives"
                         f" {interval(r)}")
        else:
            lines.append(f"  P(recontact < {below:g} m)  {fmt(r['p'])}  ({how}), {interval(r)}")
        lines.append(f"  clearance_min  p0.135 {fmt(c['p0_135'])} m   p50 {fmt(c['p50'])} m   min {fmt(c['min'])} m")
    for joint, loads in head["joint_loads_3sigma"].items():
        lines.append(f"  3-sigma (p99.865) {joint}: force {amount(loads.get('joint_force_p99_865'), 'N')},"
                     f" moment {amount(loads.get('joint_moment_p99_865'), 'N m')}")
    for joint, e in head.get("overload", {}).items():
        lines.append(f"  P(overload of {joint})  {fmt(e.get('p'))}  ({e.get('k')}/{e.get('n')}), {interval(e)}")
    if head["sensitivity"]:
        lines.append("  clearance_min is most sensitive to: " + ", ".join(
            f"{s['input']} ({s['spearman']:+.2f})" for s in head["sensitivity"][:3]))
    if head.get("sobol"):
        lines.append("  clearance_min variance (Sobol' total ST / first-order S1): " + ", ".join(
            f"{s['input']} {s['ST']:.2f} / {s['S1']:.2f}" for s in head["sobol"][:3]))
    return "\n".join(lines)
