"""The figures of a campaign report, each a pure function of tables to a matplotlib Figure.

Figures are built with the object API (``Figure`` and the Agg canvas, no pyplot state), so the
service can draw reports in worker threads.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats

from core import quaternion as quat

RED, BLUE, GREY = "#c0392b", "#1f4e79", "#7f8c8d"


def _fig(rows: int, cols: int, height: float = 3.6, width: float = 4.6) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(width * cols, height * rows), dpi=100, layout="constrained")
    return fig, np.atleast_1d(fig.subplots(rows, cols)).ravel()


def _histogram(ax, v: np.ndarray) -> None:
    """A histogram of ``v``; values equal to rounding (a load every sample shares) as one bar
    named so: numpy cannot cut a range of a few rounding units into bins."""
    scale = float(np.max(np.abs(v))) if len(v) else 0.0
    if len(v) and np.ptp(v) <= 1e-9 * max(scale, 1e-300):
        centre = float(np.median(v))
        ax.hist(v, bins=1, range=(centre - 0.5 * max(abs(centre), 1.0) * 1e-3, centre + 0.5 * max(abs(centre), 1.0) * 1e-3),
                color=BLUE, alpha=0.85)
        ax.set_title(f"the same in every sample: {centre:.6g}", fontsize=9)
        return
    ax.hist(v, bins=min(60, max(10, len(v) // 20)), color=BLUE, alpha=0.85)


def clearance(values: np.ndarray, limit: float, pair: str) -> Figure:
    """Histogram, empirical CDF and normal-probability plot of the lower tail of one pair's clearance."""
    v = np.sort(values[np.isfinite(values)])
    fig, (h, c, t) = _fig(1, 3)
    _histogram(h, v)
    c.step(v, np.arange(1, len(v) + 1) / len(v), where="post", color=BLUE)
    for ax in (h, c):
        ax.axvline(limit, color=RED, ls="--", label=f"min_clearance {limit:g} m")
        ax.set_xlabel(f"minimum clearance {pair} [m]")
    h.set_ylabel("samples")
    c.set_ylabel("fraction of samples")
    h.legend(loc="upper left", fontsize=8)
    tail = v[: max(3, len(v) // 10)]
    z = stats.norm.ppf((np.arange(1, len(tail) + 1) - 0.5) / len(v))
    t.plot(z, tail, ".", color=BLUE, ms=3)
    if len(tail) > 2 and np.ptp(tail) > 0:
        slope, icpt = np.polyfit(z, tail, 1)
        t.plot(z, icpt + slope * z, color=GREY, lw=1, label="normal fit of the tail")
    t.axhline(limit, color=RED, ls="--")
    t.set_xlabel("standard normal quantile")
    t.set_ylabel("clearance [m]")
    t.set_title("lowest 10 % of samples", fontsize=9)
    fig.suptitle(f"Clearance {pair}")
    return fig


def joint_loads(force: np.ndarray, moment: np.ndarray, joint: str, force_limit: float | None,
                moment_limit: float | None) -> Figure:
    """Distributions of the largest constraint force and moment of one joint, limits marked."""
    fig, axes = _fig(1, 2)
    for ax, v, unit, name, limit in ((axes[0], force, "N", "force", force_limit),
                                     (axes[1], moment, "N m", "moment", moment_limit)):
        v = v[np.isfinite(v)]
        _histogram(ax, v)
        if len(v):
            ax.axvline(np.quantile(v, 0.99865), color=GREY, ls=":", label="p99.865")
        if limit is not None:
            ax.axvline(limit, color=RED, ls="--", label=f"limit {limit:g} {unit}")
        ax.set_xlabel(f"largest constraint {name} [{unit}]")
        ax.set_ylabel("samples")
        ax.legend(fontsize=8)
    fig.suptitle(f"Joint loads {joint}")
    return fig


def tornado(sens: pd.DataFrame, metric: str, top: int = 10) -> Figure:
    """Spearman correlation of ``metric`` with each dispersed input, strongest on top."""
    rows = sens[(sens.metric == metric) & sens.spearman.notna()].nsmallest(top, "abs_rank")[::-1]
    fig, (ax,) = _fig(1, 1, height=0.35 * max(len(rows), 6) + 1.2, width=8.0)
    ax.barh(rows.input, rows.spearman, color=[RED if r < 0 else BLUE for r in rows.spearman])
    ax.axvline(0, color="black", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel("Spearman rank correlation")
    ax.set_title(f"Sensitivity of {metric}")
    return fig


def sobol_bars(sob: pd.DataFrame, metric: str, top: int = 10) -> Figure:
    """First-order and total Sobol' indices of ``metric`` with their 95 % intervals, largest
    total index on top."""
    rows = sob[(sob.metric == metric) & sob.ST.notna()].nlargest(top, "ST")[::-1]
    fig, (ax,) = _fig(1, 1, height=0.45 * max(len(rows), 5) + 1.2, width=8.0)
    y = np.arange(len(rows))
    for shift, col, color, label in ((-0.2, "S1", BLUE, "first order S1"), (0.2, "ST", RED, "total ST")):
        err = np.abs(np.stack([rows[col] - rows[f"{col}_ci_low"], rows[f"{col}_ci_high"] - rows[col]]))
        ax.barh(y + shift, rows[col], height=0.38, xerr=err, color=color, label=label, capsize=2)
    ax.set_yticks(y, rows.input)
    ax.set_xlim(min(0.0, float(rows.S1.min()) if len(rows) else 0.0) - 0.05, 1.1)
    ax.set_xlabel("Sobol' index (share of the variance)")
    ax.set_title(f"Variance-based sensitivity of {metric}")
    ax.legend(fontsize=8)
    return fig


def scatter(inputs: pd.DataFrame, samples: pd.DataFrame, drivers: list[str], limit: float) -> Figure:
    """Minimum clearance against its strongest inputs, recontacts in red."""
    fig, axes = _fig(1, max(len(drivers), 1))
    ok = samples.status == "ok"
    rec = samples.recontact.fillna(False).astype(bool).to_numpy()
    for ax, name in zip(axes, drivers, strict=False):
        x, y = inputs[name].astype(float).to_numpy(), samples.clearance_min.to_numpy()
        ax.plot(x[ok & ~rec], y[ok & ~rec], ".", ms=3, color=BLUE, label="clear")
        ax.plot(x[ok & rec], y[ok & rec], "x", ms=5, color=RED, label="recontact")
        ax.axhline(limit, color=RED, ls="--", lw=1)
        ax.set_xlabel(name)
        ax.set_ylabel("minimum clearance [m]")
        ax.legend(fontsize=8)
    fig.suptitle("Minimum clearance against its strongest inputs")
    return fig


def relative_motion(hist: pd.DataFrame, body_a: str, body_b: str) -> pd.DataFrame:
    """Per sample and time: B's CG from A's in A's axes (m) and B's pitch and yaw relative to A (deg)."""
    a = hist[hist.body == body_a].set_index(["sample", "t"]).sort_index()
    b = hist[hist.body == body_b].set_index(["sample", "t"]).sort_index().reindex(a.index)
    qa, qb = a[["qw", "qx", "qy", "qz"]].to_numpy(), b[["qw", "qx", "qy", "qz"]].to_numpy()
    d = b[["x", "y", "z"]].to_numpy() - a[["x", "y", "z"]].to_numpy()
    d_A = quat.rotate(quat.conjugate(qa), d)
    angles = np.degrees(quat.to_euler321(quat.multiply(quat.conjugate(qa), qb)))
    return pd.DataFrame({"dx": d_A[:, 0], "dy": d_A[:, 1], "dz": d_A[:, 2], "pitch": angles[:, 1], "yaw": angles[:, 2]},
                        index=a.index)


def histories(hist: pd.DataFrame, body_a: str, body_b: str, joint: str, releases: dict[int, list[float]],
              pairs: list[str], limit: float) -> Figure:
    """Relative position and attitude, clearance and joint load against time; releases dashed."""
    rel = relative_motion(hist, body_a, body_b)
    first = hist[hist.body == body_a]
    fig, axes = _fig(2, 2)
    samples = sorted(rel.index.get_level_values(0).unique())
    colors = dict(zip(samples, [BLUE] + [f"C{i + 1}" for i in range(len(samples))], strict=False))
    for s in samples:
        r = rel.loc[s]
        h = first[first["sample"] == s]
        lw, label = (2.0, "nominal") if s == 0 else (1.0, f"sample {s}")
        axes[0].plot(r.index, r.dx, color=colors[s], lw=lw, label=label)
        axes[1].plot(r.index, r.pitch, color=colors[s], lw=lw)
        axes[1].plot(r.index, r.yaw, color=colors[s], lw=lw, ls=":")
        for p in pairs:
            axes[2].plot(h.t, h[f"clearance.{p}"], color=colors[s], lw=lw)
        axes[3].plot(h.t, h[f"joint_force.{joint}"], color=colors[s], lw=lw)
        for t in releases.get(s, []):
            for ax in axes:
                ax.axvline(t, color=colors[s], ls="--", lw=0.7)
    axes[2].axhline(limit, color=RED, ls="--", lw=1)
    labels = (f"CG offset of {body_b} along {body_a} x [m]", "relative pitch (solid), yaw (dotted) [deg]",
              "clearance [m]", f"constraint force {joint} [N]")
    for ax, text in zip(axes, labels, strict=False):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(text)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Time histories, {body_b} relative to {body_a} (releases dashed)")
    return fig


def overlay(channel: str, unit: str, t: np.ndarray, measured: np.ndarray, model: np.ndarray, label: str) -> Figure:
    """A measured channel against the run at the same times (``jettison compare``), and their difference."""
    fig, (a, d) = _fig(1, 2)
    a.plot(t, measured, ".", color=GREY, ms=3, label="measured")
    a.plot(t, model, "-", color=BLUE, lw=1.2, label=label)
    a.set_xlabel("t [s]")
    a.set_ylabel(f"{channel} [{unit}]" if unit else channel)
    a.legend(loc="best", fontsize=8)
    d.plot(t, model - measured, "-", color=RED, lw=1.0)
    d.axhline(0.0, color=GREY, lw=0.8)
    d.set_xlabel("t [s]")
    d.set_ylabel(f"{label} - measured" + (f" [{unit}]" if unit else ""))
    return fig
