"""Per-sample results of the core as the columns of SPEC section 8 (``samples``, ``histories``)."""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np

from core import __version__
from core.model import Model
from core.simulate import FAILED, Result
from scenario.schema import Scenario

LOAD_AXES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")     # SPEC 13: the joint frame fixed in A
# the histories' columns with a value per body (state in y's order, then mass); the others, one per instant
HISTORY_BODY_COLUMNS = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "p", "q", "r", "mass")


def scenario_meta(sc: Scenario, campaign_id: str) -> dict[str, str]:
    """File metadata: campaign id, scenario JSON, its sha256, the software version."""
    # field order, not sorted keys: the order of a table's axes gives its coefficients' nesting
    text = json.dumps(sc.model_dump(mode="json", exclude_none=True))
    return {"campaign_id": campaign_id, "scenario": text,
            "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(), "version": __version__}


def sample_columns(res: Result, model: Model, sample_ids: np.ndarray,
                   min_clearance: float) -> tuple[dict[str, Any], dict[str, str]]:
    """Columns and units of ``samples.parquet`` for one batch."""
    cols: dict[str, Any] = {"sample": np.asarray(sample_ids, np.int64)}
    units: dict[str, str] = {"sample": ""}
    failed = res.status == FAILED
    cols["status"] = np.where(failed, "failed", "ok").tolist()
    cols["error"] = list(res.error)
    cols["warnings"] = [list(w) for w in res.warnings]
    units.update(status="", error="", warnings="")
    pairs = model.clearance.pair_names
    cmin = res.clearance_min.min(axis=1) if pairs else np.full(len(failed), np.nan)
    cols["clearance_min"] = cmin
    units["clearance_min"] = "m"
    for i, name in enumerate(pairs):
        cols[f"clearance_min.{name}"] = res.clearance_min[:, i]
        cols[f"clearance_min_time.{name}"] = res.clearance_min_time[:, i]
        units[f"clearance_min.{name}"], units[f"clearance_min_time.{name}"] = "m", "s"
    rec = np.where(np.isnan(cmin), False, cmin < min_clearance)
    cols["recontact"] = np.where(failed, None, rec).tolist()
    units["recontact"] = ""
    per_joint = (("joint_force_max", res.joint_force_max, "N", 1.0),
                 ("joint_moment_max", res.joint_moment_max, "N m", 1.0),
                 ("joint_release_time", res.joint_release_time, "s", 1.0),
                 ("joint_drift_max", res.joint_drift_max, "m", 1.0),
                 ("joint_rotation_drift_max", res.joint_rotation_drift_max, "rad", 1.0),
                 ("separation_distance_end", res.separation_distance_end, "m", 1.0),
                 ("separation_velocity_end", res.separation_velocity_end, "m/s", 1.0),
                 ("relative_angle_end", res.relative_angle_end, "deg", 180.0 / np.pi))
    for key, arr, unit, scale in per_joint:
        for j, name in enumerate(res.joint_names):
            cols[f"{key}.{name}"] = arr[:, j] * scale
            units[f"{key}.{name}"] = unit
    for key, arr in (("joint_load_max", res.joint_load_max), ("joint_load_min", res.joint_load_min)):
        for j, name in enumerate(res.joint_names):
            for k, axis in enumerate(LOAD_AXES):
                cols[f"{key}.{name}.{axis}"] = arr[:, j, k]
                units[f"{key}.{name}.{axis}"] = "N" if k < 3 else "N m"
    rates = np.where(failed[:, None, None], np.nan, res.y_end[..., 10:13])
    for n, name in enumerate(model.body_names):
        for k, axis in enumerate("pqr"):
            cols[f"{axis}_end.{name}"] = rates[:, n, k]
            units[f"{axis}_end.{name}"] = "rad/s"
    for key, arr in (("mass_end", res.mass_end), ("propellant_end", res.propellant_end)):
        for n, name in enumerate(model.body_names):
            cols[f"{key}.{name}"] = arr[:, n]
            units[f"{key}.{name}"] = "kg"
    cols["energy_error"], cols["energy_error_rel"] = res.energy_error, res.energy_error_rel
    units["energy_error"], units["energy_error_rel"] = "J", ""
    return cols, units


def history_columns(res: Result, model: Model, sample_ids: np.ndarray) -> tuple[dict[str, Any], dict[str, str]]:
    """Long-format history: one row per recorded instant and body."""
    h = res.history
    N = model.n_body
    units = {"sample": "", "t": "s", "body": ""}
    if not h.t:
        return {"sample": np.zeros(0, np.int64), "t": np.zeros(0), "body": []}, units
    rows = np.concatenate(h.sample)                # (sample, t) order (core.simulate.Result)
    t = np.concatenate(h.t)
    y = np.concatenate(h.y)                        # (k, N, 13)
    cols: dict[str, Any] = {
        "sample": np.repeat(np.asarray(sample_ids, np.int64)[rows], N),
        "t": np.repeat(t, N),
        "body": np.tile(np.array(model.body_names, dtype=object), len(t)).tolist(),
    }
    names = HISTORY_BODY_COLUMNS[:13]
    unit = ("m",) * 3 + ("m/s",) * 3 + ("",) * 4 + ("rad/s",) * 3
    for k, (name, u) in enumerate(zip(names, unit, strict=True)):
        cols[name] = y[..., k].reshape(-1)
        units[name] = u
    cols["mass"] = np.concatenate(h.mass).reshape(-1)
    units["mass"] = "kg"
    order = ("sample", "t", "body", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "p", "q", "r", "mass")
    cols = {k: cols[k] for k in order}
    jf, jm = np.concatenate(h.joint_force), np.concatenate(h.joint_moment)
    for j, name in enumerate(res.joint_names):
        cols[f"joint_force.{name}"] = np.repeat(jf[:, j], N)
        cols[f"joint_moment.{name}"] = np.repeat(jm[:, j], N)
        units[f"joint_force.{name}"], units[f"joint_moment.{name}"] = "N", "N m"
    jl = np.concatenate(h.joint_load)
    for j, name in enumerate(res.joint_names):
        for k, axis in enumerate(LOAD_AXES):
            cols[f"joint_load.{name}.{axis}"] = np.repeat(jl[:, j, k], N)
            units[f"joint_load.{name}.{axis}"] = "N" if k < 3 else "N m"
    cl = np.concatenate(h.clearance)
    for i, name in enumerate(model.clearance.pair_names):
        cols[f"clearance.{name}"] = np.repeat(cl[:, i], N)
        units[f"clearance.{name}"] = "m"
    return cols, units
