"""Small scenario documents for the tests, and a runner from document to core result."""

from __future__ import annotations

import copy

import numpy as np

from core.simulate import Result, simulate
from service.compile import compile_scenario
from service.validation import validate


def body(name: str, mass: float, cg: list[float], inertia: list[float], **extra) -> dict:
    return {"name": name, "mass": mass, "cg": cg, "inertia": inertia, **extra}


def two_bodies(joints=(), forces=(), t_end=0.5, dt=1e-3, history_every=1, **extra) -> dict:
    doc = {
        "name": "test",
        "bodies": [body("a", 1000.0, [-1.0, 0.0, 0.0], [500.0, 800.0, 900.0, 0, 0, 0]),
                   body("b", 400.0, [1.2, 0.1, -0.05], [150.0, 300.0, 350.0, 0, 0, 0])],
        "joints": list(joints),
        "forces": list(forces),
        "simulation": {"t_end": t_end, "dt": dt, "history_every": history_every},
    }
    doc.update(copy.deepcopy(extra))
    return doc


def run(doc: dict, overrides=None, batch: int = 1, history=(0,)) -> tuple[Result, object, object]:
    sc = validate(doc)
    model, params = compile_scenario(sc, overrides, batch)
    return simulate(model, params, history_samples=list(history)), model, params


def history_states(res: Result, sample: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times (k,), states (k, N, 13), joint forces and moments (k, J) of one sample."""
    h = res.history
    rows = np.concatenate(h.sample)
    sel = rows == sample
    t = np.concatenate(h.t)[sel]
    y = np.concatenate(h.y)[sel]
    return t, y, np.concatenate(h.joint_force)[sel], np.concatenate(h.joint_moment)[sel]


def momenta(y: np.ndarray, mass: np.ndarray, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total linear and angular momentum (about the inertial origin) of states ``(k, N, 13)``."""
    from core import quaternion as quat
    R = quat.to_matrix(y[..., 6:10])
    r, v, w_B = y[..., 0:3], y[..., 3:6], y[..., 10:13]
    lin = (mass[None, :, None] * v).sum(axis=1)
    spin = np.einsum("knij,njl,knl->kni", R, inertia, w_B)
    ang = (np.cross(r, mass[None, :, None] * v) + spin).sum(axis=1)
    return lin, ang


def energy(y: np.ndarray, mass: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    v, w = y[..., 3:6], y[..., 10:13]
    return 0.5 * (mass[None] * (v * v).sum(-1)).sum(-1) + 0.5 * np.einsum("kni,nij,knj->k", w, inertia, w)
