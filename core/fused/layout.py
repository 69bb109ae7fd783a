"""Flat buffers of the compiled kernel, addressed as MuJoCo addresses ``mjData``.

A numba call that takes a tuple of many arrays pays for every member at every call (reference
counts and the copy of each array's descriptor): with the scenario's forty-odd arrays that was
about 1 us per right-hand side, more than its arithmetic. So the kernel reads five flat arrays:

- ``p (B, n_p)`` float: every per-sample number of the parameter block, one row per sample;
- ``st (n_st,)`` int: the header (counts, and the address of every field in ``p``, ``w``, ``m``,
  ``a`` and of every event group), then the topology ints (body indices, blocked axes, ...);
- ``w (n_w,)`` float: kinematics and constraint-solve scratch of one evaluation, and the
  model's aero tables (read-only, put in place by ``work``);
- ``m (n_m,)`` float: the discrete mode (engaged joints and bushings, contacts, thruster starts);
- ``a (n_a,)`` float: the evaluation's aux quantities (joint loads, extensions, power).

Nothing here is numbered by hand: the elements declare their fields (``core.fused.header``) and
``build`` lays them out in slot order. ``st[X]`` for a slot ``X`` is a count or the address of
field X; field X of element e with width k starts at ``st[X] + k * e``.
"""

from __future__ import annotations

import numpy as np

from core import bushings, gravity, propellant, pushers, springs, thrusters  # noqa: F401  (they declare slots)
from core.fused import aero, constraints, distance, header, kin, power  # noqa: F401
from core.fused.header import Dims
from core.model import Model, Params

# settings in the P_CONST block
C_T_END, C_DT, C_FREE_DT, C_HISTORY_DT, C_TOL, C_ADAPTIVE, C_RTOL, C_ATOL, C_MAX_ATTEMPTS = range(9)

P_CONST = header.param("run", "run_settings", (9,), "s", get=lambda model, params, d: np.tile(
    [model.t_end, model.dt, model.free_flight_dt, model.history_dt, 1e-9 * model.dt,
     float(model.integrator == "dopri5"), model.rtol, model.atol, model.max_attempts],
    (len(params["body_mass"]), 1)))
N_EVENT = header.count("run", "N_EVENT", lambda model, d: header.total("e", d))
N_W = header.count("run", "N_W", lambda model, d: header.total("w", d))
N_M = header.count("run", "N_M", lambda model, d: header.total("m", d))
N_A = header.count("run", "N_A", lambda model, d: header.total("a", d))
S_KINK = header.topology("run", "event_kink", get=lambda model, d, at: header.event_groups(d)[1])


def dims(model: Model, params: Params) -> Dims:
    """The sizes of ``model`` with the table lengths of ``params``."""
    _, desc, table = aero.tables(model)
    return Dims(N=model.n_body, S=len(model.spring_names), P=len(model.pusher_names), L=model.n_joint,
                U=len(model.bushing_names), T=len(model.thruster_names),
                A=len(model.aero.bodies) if model.aero else 0, K=params["pusher_x"].shape[-1],
                KT=params["thruster_time"].shape[-1], R=sum(len(r) for r in model.clearance.rows.values()),
                C=model.clearance.n_pair, X=max([x[0] for x in desc], default=0), TAB=len(table))


def work(model: Model, st: np.ndarray) -> np.ndarray:
    """The work buffer ``w (n_w,)`` of a run: zeros, with the aero tables in place."""
    w = np.zeros(st[N_W])
    table = aero.tables(model)[2]
    w[st[aero.W_TAB]:st[aero.W_TAB] + len(table)] = table
    return w


def build(model: Model, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The per-sample rows ``p (B, n_p)`` and the static ints ``st``; ``work`` makes the
    matching work buffer. The parameter block is checked against the declarations first."""
    d = dims(model, params)
    header.check(params, d)
    B = params.batch
    head = np.zeros(header.N_ST, np.int64)
    cols, width = [], 0
    for s in header.slots("p"):
        if s.get is not None:
            value = s.get(model, params, d)
        elif s.key in params:
            value = params[s.key]
        else:
            value = np.zeros((B,) + d.shape(s.shape))
        block = np.asarray(value, float).reshape(B, -1)
        head[s.index], width = width, width + block.shape[1]
        cols.append(block)
    ints: list[int] = []
    for s in header.slots("s"):
        at = header.N_ST + len(ints)
        values = s.get(model, d, at) if s.get is not None else getattr(model, s.key)
        head[s.index] = at
        ints.extend(int(v) for v in np.asarray(values).ravel())
    for kind in ("w", "m", "a", "e"):       # blocks, and event groups' first columns, in slot order
        addr = 0
        for s in header.slots(kind):
            head[s.index], addr = addr, addr + s.size(d)
    for s in header.slots("n"):
        head[s.index] = s.get(model, d) if s.get is not None else 0
    p = np.ascontiguousarray(np.concatenate(cols, axis=1))
    return p, np.concatenate((head, np.asarray(ints, np.int64)))
