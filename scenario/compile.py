"""The one place where a scenario becomes arrays: a static :class:`core.model.Model` and a
batched :class:`core.model.Params`.

Each number is read through its scenario path (``scenario.paths``), so a dispersed value
(``overrides[path]``, shape ``(B,)``) replaces the nominal for every sample at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from core import clearance as clr
from core import misalignment
from core import quaternion as quat
from core.model import AXES, JOINT_FREEDOMS, ClearanceModel, Model, Params, rotation_rows
from core.propellant import G0
from core.tables import cumulative
from scenario.compile_aero import compile_aero
from scenario.schema import (
    Bushing,
    Capsule,
    Euler321,
    Misalignment,
    Pusher,
    Ring,
    Scenario,
    Sphere,
    Spring,
    StartAfter,
    Thruster,
    inertia_matrix,
)


class Values:
    """Nominal scenario numbers broadcast to the batch, or their dispersed overrides."""

    def __init__(self, batch: int, overrides: dict[str, np.ndarray] | None = None):
        self.B = batch
        self.over = overrides or {}

    def num(self, path: str, nominal: float) -> np.ndarray:
        """``(B,)`` values of one scalar."""
        if path in self.over:
            return np.asarray(self.over[path], dtype=float).reshape(self.B)
        return np.full(self.B, float(nominal))

    def flag(self, path: str, nominal: bool) -> np.ndarray:
        if path in self.over:
            return np.asarray(self.over[path], dtype=bool).reshape(self.B)
        return np.full(self.B, bool(nominal))

    def vec(self, path: str, nominal: list[float]) -> np.ndarray:
        """``(B, n)`` values of a vector, entry i at ``path[i]``."""
        return np.stack([self.num(f"{path}[{i}]", x) for i, x in enumerate(nominal)], axis=-1)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def perpendicular_seed(axis: np.ndarray) -> np.ndarray:
    """The first of the stack axes y, z, x not parallel to ``axis (B, 3)``, made perpendicular."""
    a = unit(axis)
    out = np.empty_like(a)
    done = np.zeros(len(a), bool)
    for k in (1, 2, 0):
        e = np.zeros(3)
        e[k] = 1.0
        cand = e - np.sum(a * e, axis=-1, keepdims=True) * a
        ok = ~done & (np.linalg.norm(cand, axis=-1) > 1e-9)
        out[ok] = cand[ok]
        done |= ok
    return unit(out)


def joint_frame(axis: np.ndarray | None, axis2: np.ndarray | None, B: int) -> np.ndarray:
    """``(B, 3, 3)`` joint frame, columns x, y, z in stack axes (SPEC 3)."""
    x = unit(axis) if axis is not None else np.tile([1.0, 0.0, 0.0], (B, 1))
    if axis2 is not None:
        y = axis2 - np.sum(axis2 * x, axis=-1, keepdims=True) * x
        y = unit(y)
    else:
        y = perpendicular_seed(x) if axis is not None else np.tile([0.0, 1.0, 0.0], (B, 1))
    return np.stack((x, y, np.cross(x, y)), axis=-1)


def ring_points(center: np.ndarray, axis: np.ndarray, radius: np.ndarray, count: int) -> np.ndarray:
    """``(B, count, 3)`` ring points (SPEC 5): from e1 towards axis x e1."""
    a = unit(axis)
    e1 = perpendicular_seed(a)
    e2 = np.cross(a, e1)
    ang = 2.0 * np.pi * np.arange(count) / count
    return center[:, None] + radius[:, None, None] * (np.cos(ang)[None, :, None] * e1[:, None]
                                                     + np.sin(ang)[None, :, None] * e2[:, None])


def compile_scenario(sc: Scenario, overrides: dict[str, np.ndarray] | None = None,
                     batch: int = 1) -> tuple[Model, Params]:
    """The static model and the ``(B, ...)`` parameter block of a validated scenario."""
    V = Values(batch, overrides)
    B = batch
    P: dict[str, np.ndarray] = {}
    body_index = {b.name: i for i, b in enumerate(sc.bodies)}

    # stack
    st = sc.stack
    P["stack_position"] = V.vec("stack.position", st.position)
    P["stack_velocity"] = V.vec("stack.velocity", st.velocity)
    P["stack_rate"] = V.vec("stack.angular_velocity", st.angular_velocity)
    if isinstance(st.attitude, Euler321):
        ang = [np.radians(V.num(f"stack.attitude.{k}", getattr(st.attitude, k)))
               for k in ("roll_deg", "pitch_deg", "yaw_deg")]
        P["stack_quaternion"] = quat.from_euler321(*ang)
    else:
        P["stack_quaternion"] = quat.normalize(V.vec("stack.attitude.quaternion", st.attitude.quaternion))

    # bodies
    # a fixed body (the ground) has its reference point at the stack origin and unit mass
    # properties that nothing reads: the engines hold it still (core.dynamics)
    P["body_mass"] = np.stack([np.ones(B) if b.fixed else V.num(f"bodies.{b.name}.mass", b.mass)
                               for b in sc.bodies], axis=1)
    P["body_cg"] = np.stack([np.zeros((B, 3)) if b.fixed else V.vec(f"bodies.{b.name}.cg", b.cg)
                             for b in sc.bodies], axis=1)
    P["body_inertia"] = np.stack([np.tile(np.eye(3), (B, 1, 1)) if b.fixed else _inertia(V, b) for b in sc.bodies], axis=1)
    P["body_inv_inertia"] = np.linalg.inv(P["body_inertia"])
    _propellant(sc, V, P)

    # gravity
    g = sc.environment.gravity
    if g.model == "uniform":
        P["gravity_vector"] = V.vec("environment.gravity.vector", g.vector)
    if g.model in ("point_mass", "j2"):
        P["gravity_mu"] = V.num("environment.gravity.mu", g.mu)
    if g.model == "j2":
        P["gravity_j2"] = V.num("environment.gravity.j2", g.j2)
        P["gravity_radius"] = V.num("environment.gravity.radius", g.radius)
    P["baumgarte_eta"] = np.full(B, sc.simulation.baumgarte_eta)

    joints = _joints(sc, V, P, body_index)
    springs = [f for f in sc.forces if isinstance(f, Spring)]
    pushers = [f for f in sc.forces if isinstance(f, Pusher)]
    bushes = [f for f in sc.forces if isinstance(f, Bushing)]
    thrust = [f for f in sc.forces if isinstance(f, Thruster)]
    _springs(springs, V, P)
    _pushers(pushers, V, P)
    _bushings(bushes, V, P)
    joint_index = {j.name: i for i, j in enumerate(sc.joints)}
    _thrusters(thrust, V, P, joint_index)
    cm = _clearance(sc, V, P, body_index)
    aero = compile_aero(sc, V, P, body_index)

    def pair_index(items, key=0):
        return np.array([body_index[f.bodies[key]] for f in items], int)

    model = Model(
        body_names=tuple(b.name for b in sc.bodies),
        joint_names=tuple(j.name for j in sc.joints),
        joint_body_a=pair_index(sc.joints, 0), joint_body_b=pair_index(sc.joints, 1),
        **joints,
        spring_names=tuple(f.name for f in springs),
        spring_body_a=pair_index(springs, 0), spring_body_b=pair_index(springs, 1),
        pusher_names=tuple(f.name for f in pushers),
        pusher_body_a=pair_index(pushers, 0), pusher_body_b=pair_index(pushers, 1),
        pusher_by_time=np.array([f.force_vs_time is not None for f in pushers], bool),
        bushing_names=tuple(f.name for f in bushes),
        bushing_body_a=pair_index(bushes, 0), bushing_body_b=pair_index(bushes, 1),
        thruster_names=tuple(f.name for f in thrust),
        thruster_body=np.array([body_index[f.body] for f in thrust], int),
        thruster_after_joint=np.array([joint_index[f.start.after_release_of]
                                       if isinstance(f.start, StartAfter) else -1 for f in thrust], int),
        gravity=g.model,
        clearance=cm,
        t_end=sc.simulation.t_end, dt=sc.simulation.dt, history_every=sc.simulation.history_every,
        integrator=sc.simulation.integrator, rtol=sc.simulation.rtol, atol=sc.simulation.atol,
        aero=aero,
        propellant_body=np.array([b.propellant is not None for b in sc.bodies], bool),
        body_fixed=np.array([b.fixed for b in sc.bodies], bool),
        joint_moves=misalignment.moved(len(sc.bodies), pair_index(sc.joints, 0), pair_index(sc.joints, 1),
                                       np.array([b.fixed for b in sc.bodies], bool),
                                       np.array([j.misalignment is not None for j in sc.joints], bool)),
    )
    P["joint_location_b"], P["joint_frame_b"] = misalignment.copies(model, Params(P))
    return model, Params(P)


def _propellant(sc: Scenario, V: Values, P: dict) -> None:
    """Each body's propellant at t = 0 (zeros for a body without; ``core.propellant``)."""
    B, N = V.B, len(sc.bodies)
    P["propellant_mass"] = np.zeros((B, N))
    P["propellant_cg"] = P["body_cg"].copy()
    P["propellant_inertia"] = np.zeros((B, N, 3, 3))
    for n, b in enumerate(sc.bodies):
        if b.propellant is not None:
            base = f"bodies.{b.name}.propellant"
            P["propellant_mass"][:, n] = V.num(f"{base}.mass", b.propellant.mass)
            P["propellant_cg"][:, n] = V.vec(f"{base}.cg", b.propellant.cg)
            m = inertia_entries(V, b.propellant, base)
            P["propellant_inertia"][:, n] = 0.5 * (m + np.swapaxes(m, -1, -2))


def inertia_entries(V: Values, b, base: str | None = None) -> np.ndarray:
    """``(B, 3, 3)`` inertia of ``b`` (a body, or a propellant with its path ``base``) as given,
    entries at ``inertia[k]`` (6-entry form) or ``inertia[i][j]`` (not symmetrised: the screening of
    drawn values checks that)."""
    base = f"{base or f'bodies.{b.name}'}.inertia"
    if len(b.inertia) == 6 and not isinstance(b.inertia[0], list):
        ixx, iyy, izz, ixy, ixz, iyz = (V.num(f"{base}[{k}]", x) for k, x in enumerate(b.inertia))
        rows = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
        return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)
    m = inertia_matrix(b.inertia)
    return np.stack([np.stack([V.num(f"{base}[{i}][{j}]", m[i, j]) for j in range(3)], axis=-1)
                     for i in range(3)], axis=-2)


def _inertia(V: Values, b) -> np.ndarray:
    out = inertia_entries(V, b)
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def _release(V: Values, base: str, rel: Any, field: str, scale: float = 1.0) -> np.ndarray:
    value = getattr(rel, field, None) if rel is not None else None
    if value is None:
        return np.full(V.B, np.inf)
    return V.num(f"{base}.release.{field}", value) * scale


def _joints(sc: Scenario, V: Values, P: dict, body_index: dict) -> dict:
    L = len(sc.joints)
    trans = np.zeros((L, 3), bool)
    rot_rows = np.zeros((L, 3, 2), int)
    rot_used = np.zeros((L, 3), bool)
    loc, frame, offset, rotation = [], [], [], []
    rel: dict[str, list] = {k: [] for k in ("at", "force_limit", "moment_limit", "travel_limit", "angle_limit_deg")}
    tension: list[np.ndarray] = []
    for j, jt in enumerate(sc.joints):
        base = f"joints.{jt.name}"
        if jt.type == "custom":
            free_t = tuple(AXES.index(a) for a in jt.free.translation)
            free_r = tuple(AXES.index(a) for a in jt.free.rotation)
        else:
            free_t, free_r = JOINT_FREEDOMS[jt.type]
        trans[j] = [k not in free_t for k in range(3)]
        for r, pair in enumerate(rotation_rows(free_r)):
            rot_rows[j, r] = pair
            rot_used[j, r] = True
        loc.append(V.vec(f"{base}.location", jt.location))
        axis = V.vec(f"{base}.axis", jt.axis) if jt.axis is not None else None
        axis2 = V.vec(f"{base}.axis2", jt.axis2) if jt.axis2 is not None else None
        frame.append(joint_frame(axis, axis2, V.B))
        mis = jt.misalignment or Misalignment()
        offset.append(V.vec(f"{base}.misalignment.offset", mis.offset))
        rotation.append(np.radians(V.vec(f"{base}.misalignment.rotation_deg", mis.rotation_deg)))
        for k in rel:
            rel[k].append(_release(V, base, jt.release, k, np.pi / 180.0 if k.endswith("_deg") else 1.0))
        tension.append(V.flag(f"{base}.release.on_tension", jt.release is not None and jt.release.on_tension))
    B = V.B
    P["joint_on_tension"] = np.stack(tension, axis=1) if L else np.zeros((B, 0), bool)
    P["joint_location"] = np.stack(loc, axis=1) if L else np.zeros((B, 0, 3))
    P["joint_frame"] = np.stack(frame, axis=1) if L else np.zeros((B, 0, 3, 3))
    P["joint_misalignment_offset"] = np.stack(offset, axis=1) if L else np.zeros((B, 0, 3))
    P["joint_misalignment_rotation"] = np.stack(rotation, axis=1) if L else np.zeros((B, 0, 3))
    for k, name in (("at", "release_at"), ("force_limit", "force_limit"), ("moment_limit", "moment_limit"),
                    ("travel_limit", "travel_limit"), ("angle_limit_deg", "angle_limit")):
        P[f"joint_{name}"] = np.stack(rel[k], axis=1) if L else np.zeros((B, 0))
    return dict(
        joint_trans_blocked=trans, joint_rot_rows=rot_rows, joint_rot_used=rot_used,
        joint_has_travel=np.array([j.free_translation() for j in sc.joints], bool),
        joint_travel_axis=np.array([j.travel_axis() for j in sc.joints], int),
        joint_has_angle=np.array([j.type == "hinge" for j in sc.joints], bool),
    )


def _stack(items: list, fn, shape: tuple, B: int) -> np.ndarray:
    return np.stack([fn(f) for f in items], axis=1) if items else np.zeros((B, 0) + shape)


def _springs(items: list, V: Values, P: dict) -> None:
    B = V.B
    P["spring_attach"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.attach", f.attach), (3,), B)
    P["spring_direction"] = _stack(items, lambda f: unit(V.vec(f"forces.{f.name}.direction", f.direction)), (3,), B)
    for k in ("preload", "stiffness", "stroke", "damping"):
        P[f"spring_{k}"] = _stack(items, lambda f, k=k: V.num(f"forces.{f.name}.{k}", getattr(f, k)), (), B)
    P["spring_enabled"] = _stack(items, lambda f: V.flag(f"forces.{f.name}.enabled", f.enabled), (), B).astype(bool)


def curve_arrays(V: Values, base: str, curve) -> tuple[np.ndarray, np.ndarray]:
    """``(B, K)`` breakpoints and forces of the force table at ``base``."""
    return V.vec(f"{base}.{curve.breakpoints}", getattr(curve, curve.breakpoints)), V.vec(f"{base}.force", curve.force)


def _padded(tables: list[tuple[np.ndarray, np.ndarray]], B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(B, E, K)`` breakpoints, values and the real breakpoints (inf where padded)."""
    k = max([2] + [x.shape[1] for x, _ in tables])
    X = np.empty((B, len(tables), k))
    F = np.empty((B, len(tables), k))
    kinks = np.full((B, len(tables), k), np.inf)
    for e, (x, f) in enumerate(tables):
        n = x.shape[1]
        X[:, e, :n], F[:, e, :n], kinks[:, e, :n] = x, f, x
        X[:, e, n:] = x[:, -1:] + np.arange(1, k - n + 1)
        F[:, e, n:] = f[:, -1:]
    return X, F, kinks


def _pushers(items: list, V: Values, P: dict) -> None:
    B = V.B
    P["pusher_attach"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.attach", f.attach), (3,), B)
    P["pusher_direction"] = _stack(items, lambda f: unit(V.vec(f"forces.{f.name}.direction", f.direction)), (3,), B)
    P["pusher_stroke"] = _stack(items, lambda f: V.num(f"forces.{f.name}.stroke", f.stroke), (), B)
    P["pusher_enabled"] = _stack(items, lambda f: V.flag(f"forces.{f.name}.enabled", f.enabled), (), B).astype(bool)
    tables = []
    for f in items:
        if f.force_vs_time is not None:
            tables.append(curve_arrays(V, f"forces.{f.name}.force_vs_time", f.force_vs_time))
        else:
            tables.append(curve_arrays(V, f"forces.{f.name}.force_vs_extension", f.force_vs_extension))
    X, F, kinks = _padded(tables, B)
    by_time = np.array([f.force_vs_time is not None for f in items], bool)[None, :, None]
    P["pusher_x"], P["pusher_force"] = X, F
    # extension breakpoints inside the stroke are state events, time breakpoints scheduled ones
    P["pusher_kinks"] = np.where(~by_time & (kinks > 0.0), kinks, np.inf)
    P["pusher_time_kinks"] = np.where(by_time, kinks, np.inf)


def _bushings(items: list, V: Values, P: dict) -> None:
    B = V.B
    P["bushing_location"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.location", f.location), (3,), B)
    P["bushing_stiffness"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.stiffness", f.stiffness), (6,), B)
    P["bushing_damping"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.damping", f.damping), (6,), B)
    P["bushing_preload"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.preload", f.preload), (6,), B)
    P["bushing_on_tension"] = _stack(items, lambda f: V.flag(f"forces.{f.name}.release.on_tension",
                                                             f.release is not None and f.release.on_tension), (), B).astype(bool)
    P["bushing_enabled"] = _stack(items, lambda f: V.flag(f"forces.{f.name}.enabled", f.enabled), (), B).astype(bool)
    for k, name in (("at", "release_at"), ("force_limit", "force_limit"), ("moment_limit", "moment_limit")):
        P[f"bushing_{name}"] = _stack(items, lambda f, k=k: _release(V, f"forces.{f.name}", f.release, k), (), B)


def _thrusters(items: list, V: Values, P: dict, joint_index: dict) -> None:
    B = V.B
    P["thruster_point"] = _stack(items, lambda f: V.vec(f"forces.{f.name}.point", f.point), (3,), B)
    P["thruster_direction"] = _stack(items, lambda f: unit(V.vec(f"forces.{f.name}.direction", f.direction)), (3,), B)
    P["thruster_enabled"] = _stack(items, lambda f: V.flag(f"forces.{f.name}.enabled", f.enabled), (), B).astype(bool)
    P["thruster_start_at"] = _stack(items, lambda f: V.num(f"forces.{f.name}.start.at", f.start.at)
                                    if not isinstance(f.start, StartAfter) else np.full(B, np.inf), (), B)
    P["thruster_delay"] = _stack(items, lambda f: V.num(f"forces.{f.name}.start.delay", f.start.delay)
                                 if isinstance(f.start, StartAfter) else np.zeros(B), (), B)
    tables = [curve_arrays(V, f"forces.{f.name}.thrust", f.thrust) for f in items]
    X, F, kinks = _padded(tables, B)
    P["thruster_time"], P["thruster_force"], P["thruster_kinks"] = X, F, kinks
    P["thruster_t_last"] = np.where(np.isfinite(kinks), kinks, -np.inf).max(axis=-1) if items else np.zeros((B, 0))
    P["thruster_impulse"] = cumulative(X, F)
    P["thruster_flow"] = _stack(items, lambda f: 1.0 / (V.num(f"forces.{f.name}.isp", f.isp) * G0)
                                if f.isp is not None else np.zeros(B), (), B)


def _geometry(V: Values, body: str, g) -> dict:
    """Primitive arrays of one geometry item (stack coordinates, batch first), and ``"nominal"``:
    whether no number of it is dispersed (then the arrays are one sample's, broadcast)."""
    base = f"bodies.{body}.geometry.{g.name}"
    if V.B > 1 and not any(path.startswith(base + ".") for path in V.over):
        # the same for every sample: a 16-point ring and its tube were a quarter of a chunk's compile
        one = _geometry(Values(1), body, g)
        return {k: v if k == "kind" else np.broadcast_to(v, (V.B,) + v.shape[1:]) for k, v in one.items()} | {"nominal": True}
    if isinstance(g, Ring):
        pts = ring_points(V.vec(f"{base}.center", g.center), V.vec(f"{base}.axis", g.axis),
                          V.num(f"{base}.radius", g.radius), g.count)
        return {"kind": "points", "p": pts, "r": np.zeros(pts.shape[:2])}
    if isinstance(g, Sphere):
        return {"kind": "points", "p": V.vec(f"{base}.center", g.center)[:, None],
                "r": V.num(f"{base}.radius", g.radius)[:, None]}
    return {"kind": "capsule" if isinstance(g, Capsule) else "tube",
            "a": V.vec(f"{base}.a", g.a), "b": V.vec(f"{base}.b", g.b),
            "r": V.num(f"{base}.radius", g.radius)}


def _per_sample(fn: Callable[..., np.ndarray], x: np.ndarray, *args: Any, **kwargs: Any) -> np.ndarray:
    """``fn(x, *args, **kwargs)`` for a function of each sample's rows of ``x (B, ...)`` (a repeat,
    a tile); of one sample's rows, broadcast, when ``x`` is such a broadcast (see ``_join``)."""
    if x.strides[0] == 0:
        one = fn(x[:1], *args, **kwargs)
        return np.broadcast_to(one, x.shape[:1] + one.shape[1:])
    return fn(x, *args, **kwargs)


def _join(parts: list[np.ndarray], B: int) -> np.ndarray:
    """``np.concatenate(parts, axis=1)`` in C order, and one sample's rows broadcast when every
    part is (non-dispersed geometry): numpy laid the concatenation of broadcast parts out batch
    fastest, and copying those rows into the kernel's parameter block took 12 ms of a 4096-sample
    chunk's 27 ms."""
    if all(p.strides[0] == 0 for p in parts):
        one = np.concatenate([p[:1] for p in parts], axis=1)
        return np.broadcast_to(one, (B,) + one.shape[1:])
    out = np.empty((B, sum(p.shape[1] for p in parts)) + parts[0].shape[2:], np.result_type(*parts))
    return np.concatenate(parts, axis=1, out=out)


def _clearance(sc: Scenario, V: Values, P: dict, body_index: dict) -> ClearanceModel:
    geo = {(b.name, g.name): g for b in sc.bodies for g in b.geometry}
    per_kind: dict[str, dict[str, list]] = {k: {"pair": [], "bodies": []} for k in ("ps", "pc", "pt", "cc")}
    arrays: dict[str, dict[str, list]] = {k: {} for k in per_kind}

    def add(kind: str, pair: int, body1: int, body2: int, n: int, **cols: np.ndarray) -> None:
        per_kind[kind]["pair"] += [pair] * n
        per_kind[kind]["bodies"] += [(body1, body2)] * n
        for name, arr in cols.items():
            arrays[kind].setdefault(name, []).append(arr)

    for i, pair in enumerate(sc.clearance):
        refs = [tuple(r.split(".", 1)) for r in pair.between]
        items = [_geometry(V, body, geo[(body, name)]) for body, name in refs]
        bodies = [body_index[body] for body, _ in refs]
        if items[0]["kind"] != "points" and items[1]["kind"] == "points":
            items, bodies = items[::-1], bodies[::-1]
        g1, g2 = items
        if g1["kind"] == "points":
            n1 = g1["p"].shape[1]
            if g2["kind"] == "points":
                n2 = g2["p"].shape[1]
                add("ps", i, *bodies, n1 * n2,
                    p=_per_sample(np.repeat, g1["p"], n2, axis=1),
                    pr=_per_sample(np.repeat, g1["r"], n2, axis=1),
                    a=_per_sample(np.tile, g2["p"], (1, n1, 1)),
                    r=_per_sample(np.tile, g2["r"], (1, n1)))
            else:
                kind = "pc" if g2["kind"] == "capsule" else "pt"
                a, b, r = (_per_sample(np.repeat, g2[k][:, None], n1, axis=1) for k in "abr")
                cols = dict(p=g1["p"], pr=g1["r"], a=a, b=b, r=r)
                if kind == "pt":
                    nominal = g1.get("nominal", False) and g2.get("nominal", False)
                    side = clr.tube_side(g1["p"][:1], a[:1], b[:1], r[:1]) if nominal else clr.tube_side(g1["p"], a, b, r)
                    cols["side"] = np.broadcast_to(side, (V.B,) + side.shape[1:])
                add(kind, i, *bodies, n1, **cols)
        else:
            add("cc", i, *bodies, 1, a1=g1["a"][:, None], b1=g1["b"][:, None], r1=g1["r"][:, None],
                a2=g2["a"][:, None], b2=g2["b"][:, None], r2=g2["r"][:, None])

    rows, bods, cols = {}, {}, {}
    order = []
    for kind, d in per_kind.items():
        if not d["pair"]:
            continue
        rows[kind] = np.array(d["pair"], int)
        bods[kind] = np.array(d["bodies"], int).reshape(-1, 2)
        for name, parts in arrays[kind].items():
            P[f"cl_{kind}_{name}"] = _join(parts, V.B)
        order += [(p, kind, k) for k, p in enumerate(d["pair"])]
    order.sort()
    for kind in rows:
        cols[kind] = np.empty(len(rows[kind]), int)
    for col, (_, kind, k) in enumerate(order):
        cols[kind][k] = col
    pairs = np.array([p for p, _, _ in order], int)
    starts = np.searchsorted(pairs, np.arange(len(sc.clearance))) if len(order) else np.zeros(0, int)
    return ClearanceModel(tuple(p.name for p in sc.clearance), rows, bods, cols, starts)
