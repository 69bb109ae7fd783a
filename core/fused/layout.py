"""Flat buffers of the compiled kernel, addressed as MuJoCo addresses ``mjData``.

A numba call that takes a tuple of many arrays pays for every member at every call (reference
counts and the copy of each array's descriptor): with the scenario's forty-odd arrays that was
about 1 us per right-hand side, more than its arithmetic. So the kernel reads five flat arrays:

- ``p (B, n_p)`` float: every per-sample number of the parameter block, one row per sample;
- ``st (n_st,)`` int: element counts, topology (body indices, blocked axes) and the address of
  every field in ``p``, ``w``, ``m`` and ``a``;
- ``w (n_w,)`` float: kinematics and constraint-solve scratch of one evaluation, and the
  model's aero tables (read-only, put in place by ``work``);
- ``m (n_m,)`` float: the discrete mode (engaged joints and bushings, contacts, thruster starts);
- ``a (n_a,)`` float: the evaluation's aux quantities (joint loads, extensions).

``st[X]`` for a constant ``X`` below is a count or the address of field X; field X of element
e with width k starts at ``st[X] + k * e``.
"""

from __future__ import annotations

import numpy as np

from core.aero import FLIGHT_AXES, POSE_AXES
from core.joints import static_row_mask
from core.model import Model, Params
from core.power import QUADRATURES

# counts and settings
N_BODY, N_SPRING, N_PUSHER, N_JOINT, N_THRUSTER, K_PUSHER, K_THRUSTER, N_PAIR, GRAV, N_EVENT = range(10)
# per-sample fields of p
(P_MASS, P_CG, P_INERTIA, P_INV_INERTIA, P_G_VECTOR, P_G_MU, P_G_J2, P_G_RADIUS, P_ETA, P_CONST,
 P_SP_ATTACH, P_SP_DIR, P_SP_PRELOAD, P_SP_K, P_SP_C, P_SP_STROKE, P_SP_ON,
 P_PU_ATTACH, P_PU_DIR, P_PU_STROKE, P_PU_ON, P_PU_X, P_PU_F, P_PU_KINK, P_PU_TKINK,
 P_J_LOC, P_J_FRAME, P_J_RELEASE, P_J_FLIM, P_J_MLIM, P_J_TLIM, P_J_ALIM,
 P_T_POINT, P_T_DIR, P_T_ON, P_T_START, P_T_DELAY, P_T_TIME, P_T_F, P_T_KINK, P_T_LAST,
 P_CL_POINTS, P_CL_RADII, P_CL_SIDE) = range(10, 54)
# topology in st
(S_SP_A, S_SP_B, S_PU_A, S_PU_B, S_PU_BYTIME, S_J_A, S_J_B, S_J_BLOCKED, S_J_ROT, S_J_TRAVEL, S_J_ANGLE,
 S_T_BODY, S_T_AFTER, S_CL_KIND, S_CL_PAIR, S_CL_B1, S_CL_B2, N_CL_ROW) = range(54, 72)
# work w, mode m, aux a
(W_R, W_WW, W_F, W_T, W_DU, W_INV_I, W_EA, W_EB, W_J, W_JM, W_C, W_AXES, W_A, W_CH, W_CHINV,
 W_RHS, W_X, W_RES, W_DX, W_S, W_BODY, W_KIND, W_JOINT, W_INV_M, W_CHD) = range(72, 97)
M_ENGAGED, M_SP_CONTACT, M_PU_CONTACT, M_T_START, M_T_ON, N_M = range(97, 103)
A_JF, A_JM, A_JD, A_JTRAVEL, A_JANGLE, A_SP_S, A_SP_LAW, A_PU_S, N_A, N_W = range(103, 113)
# bushings: count, per-sample fields, topology, mode, aux; then the header's size
(N_BUSHING, P_BU_LOC, P_BU_K, P_BU_C, P_BU_ON, P_BU_RELEASE, P_BU_FLIM, P_BU_MLIM, S_BU_A, S_BU_B,
 M_BU_ENGAGED, A_BF, A_BM, A_BG) = range(113, 127)
# aerodynamics: counts and settings, per-sample fields, topology and table descriptors, work
(N_AERO, ATM, RADIAL, P_AE_AREA, P_AE_LEN, P_AE_POINT, P_AE_FSCALE, P_AE_CSCALE, P_AE_ISCALE, P_AE_ALT0,
 P_AE_UP, P_AE_RE, P_ATM_RHO, P_ATM_A, S_AE_BODY, S_AE_REL, S_AE_FREE, S_AE_INTER, S_TB, W_TAB, W_FS, W_IX, W_IW,
 W_AC, A_POW, W_PB, A_JDR, A_BR, P_V0, N_ST) = range(127, 157)
# settings in the P_CONST block
C_T_END, C_DT, C_FREE_DT, C_HISTORY_DT, C_TOL = range(5)
KINDS = ("ps", "pc", "pt", "cc")
GRAVITY = {"none": 0, "uniform": 1, "point_mass": 2, "j2": 3}
ATMOSPHERE = {"constant": 1, "us1976": 2}
AXES = FLIGHT_AXES + POSE_AXES        # a table axis' code is its position here
_POINTS = {"ps": ("p", "a"), "pc": ("p", "a", "b"), "pt": ("p", "a", "b"), "cc": ("a1", "b1", "a2", "b2")}
_RADII = {"ps": ("r", "pr"), "pc": ("r", "pr"), "pt": ("r", "pr"), "cc": ("r1", "r2")}


def _tables(model: Model) -> tuple[list, list, np.ndarray]:
    """The aero tables of ``model``: per aero body its free and interaction table number (-1:
    none), the descriptor of each table (axis count, values offset, then code, length and grid
    offset per axis; offsets into the table block) and the table block (grids, C-order values)."""
    ids: list[list[int]] = []
    desc: list[list[int]] = []
    block: list[np.ndarray] = []
    size = 0
    for tables in (model.aero.free, model.aero.interaction) if model.aero else ():
        col = []
        for t in tables:
            if t is None:
                col.append(-1)
                continue
            d = [len(t.axes), 0]
            for name, grid in zip(t.axes, t.grids, strict=True):
                d += [AXES.index(name), len(grid), size]
                block.append(grid)
                size += len(grid)
            d[1] = size
            block.append(t.values.ravel())
            size += t.values.size
            col.append(len(desc))
            desc.append(d)
        ids.append(col)
    return ids, desc, np.concatenate(block) if block else np.zeros(0)


def work(model: Model, st: np.ndarray) -> np.ndarray:
    """The work buffer ``w (n_w,)`` of a run: zeros, with the aero tables in place."""
    w = np.zeros(st[N_W])
    table = _tables(model)[2]
    w[st[W_TAB]:st[W_TAB] + len(table)] = table
    return w


def build(model: Model, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The per-sample rows ``p (B, n_p)`` and the static ints ``st``; ``work`` makes the
    matching work buffer."""
    B, N, L = params.batch, model.n_body, model.n_joint
    st: dict[int, int] = {}
    cols: list[np.ndarray] = []
    width = [0]

    def put(key: int, block: np.ndarray) -> None:
        block = np.asarray(block, float).reshape(B, -1)
        st[key] = width[0]
        width[0] += block.shape[1]
        cols.append(block)

    g = lambda k, shape: params[k] if k in params else np.zeros((B,) + shape)  # noqa: E731
    for key, name in ((P_MASS, "body_mass"), (P_CG, "body_cg"), (P_INERTIA, "body_inertia"),
                      (P_INV_INERTIA, "body_inv_inertia")):
        put(key, params[name])
    put(P_G_VECTOR, g("gravity_vector", (3,)))
    put(P_V0, params["stack_velocity"])
    for key, name in ((P_G_MU, "gravity_mu"), (P_G_J2, "gravity_j2"), (P_G_RADIUS, "gravity_radius"),
                      (P_ETA, "baumgarte_eta")):
        put(key, g(name, ()))
    put(P_CONST, np.tile([model.t_end, model.dt, model.free_flight_dt, model.history_dt, 1e-9 * model.dt], (B, 1)))
    for key, name in ((P_SP_ATTACH, "spring_attach"), (P_SP_DIR, "spring_direction"), (P_SP_PRELOAD, "spring_preload"),
                      (P_SP_K, "spring_stiffness"), (P_SP_C, "spring_damping"), (P_SP_STROKE, "spring_stroke"),
                      (P_SP_ON, "spring_enabled"),
                      (P_PU_ATTACH, "pusher_attach"), (P_PU_DIR, "pusher_direction"), (P_PU_STROKE, "pusher_stroke"),
                      (P_PU_ON, "pusher_enabled"), (P_PU_X, "pusher_x"), (P_PU_F, "pusher_force"),
                      (P_PU_KINK, "pusher_kinks"), (P_PU_TKINK, "pusher_time_kinks"),
                      (P_J_LOC, "joint_location"), (P_J_RELEASE, "joint_release_at"),
                      (P_J_FLIM, "joint_force_limit"), (P_J_MLIM, "joint_moment_limit"),
                      (P_J_TLIM, "joint_travel_limit"), (P_J_ALIM, "joint_angle_limit"),
                      (P_T_POINT, "thruster_point"), (P_T_DIR, "thruster_direction"), (P_T_ON, "thruster_enabled"),
                      (P_T_START, "thruster_start_at"), (P_T_DELAY, "thruster_delay"), (P_T_TIME, "thruster_time"),
                      (P_T_F, "thruster_force"), (P_T_KINK, "thruster_kinks"), (P_T_LAST, "thruster_t_last"),
                      (P_BU_LOC, "bushing_location"), (P_BU_K, "bushing_stiffness"), (P_BU_C, "bushing_damping"),
                      (P_BU_ON, "bushing_enabled"), (P_BU_RELEASE, "bushing_release_at"),
                      (P_BU_FLIM, "bushing_force_limit"), (P_BU_MLIM, "bushing_moment_limit")):
        put(key, params[name])
    A = len(model.aero.bodies) if model.aero else 0
    for key, name, size in ((P_AE_AREA, "aero_area", A), (P_AE_LEN, "aero_length", A), (P_AE_POINT, "aero_point", 3 * A),
                             (P_AE_FSCALE, "aero_free_scale", A), (P_AE_CSCALE, "aero_coef_scale", 6 * A),
                             (P_AE_ISCALE, "aero_inter_scale", A), (P_AE_ALT0, "origin_altitude", 1),
                             (P_AE_UP, "aero_up", 3), (P_AE_RE, "aero_earth_radius", 1), (P_ATM_RHO, "atm_density", 1),
                             (P_ATM_A, "atm_sound", 1)):
        put(key, g(name, (size,)))
    # joint frames transposed: row k of each 3x3 block is joint axis k (stack axes)
    put(P_J_FRAME, np.swapaxes(params["joint_frame"], -1, -2))

    cm = model.clearance
    kind, pair, b1, b2, pts, radii, side = [], [], [], [], [], [], []
    for ki, name in enumerate(KINDS):
        rows = cm.rows.get(name, np.zeros(0, int))
        if not len(rows):
            continue
        R = len(rows)
        kind += [ki] * R
        pair += list(rows)
        b1 += list(cm.bodies[name][:, 0])
        b2 += list(cm.bodies[name][:, 1])
        p4 = np.stack([params[f"cl_{name}_{n}"] for n in _POINTS[name]], axis=2)
        if name == "pt":        # the tube's unit axis, in the free fourth slot: no root per point and step
            ab = p4[:, :, 2] - p4[:, :, 1]
            p4 = np.concatenate((p4, (ab / np.linalg.norm(ab, axis=-1, keepdims=True))[:, :, None]), axis=2)
        pts.append(np.concatenate((p4, np.zeros((B, R, 4 - p4.shape[2], 3))), axis=2))
        radii.append(np.stack([params[f"cl_{name}_{n}"] for n in _RADII[name]], axis=2))
        side.append(params[f"cl_{name}_side"] if name == "pt" else np.ones((B, R)))
    put(P_CL_POINTS, np.concatenate(pts, axis=1) if pts else np.zeros((B, 0)))
    put(P_CL_RADII, np.concatenate(radii, axis=1) if radii else np.zeros((B, 0)))
    put(P_CL_SIDE, np.concatenate(side, axis=1) if side else np.zeros((B, 0)))
    p = np.ascontiguousarray(np.concatenate(cols, axis=1))

    K, KT = params["pusher_x"].shape[-1], params["thruster_time"].shape[-1]
    Ns, Np, T = len(model.spring_names), len(model.pusher_names), len(model.thruster_names)
    ints: list[int] = []

    def topo(key: int, values) -> None:
        st[key] = N_ST + len(ints)
        ints.extend(int(v) for v in np.asarray(values).ravel())

    rot = np.asarray(model.joint_rot_rows, int).reshape(L, 6) if L else np.zeros((0, 6), int)
    for key, values in ((S_SP_A, model.spring_body_a), (S_SP_B, model.spring_body_b), (S_PU_A, model.pusher_body_a),
                        (S_PU_B, model.pusher_body_b), (S_PU_BYTIME, model.pusher_by_time), (S_J_A, model.joint_body_a),
                        (S_J_B, model.joint_body_b), (S_J_BLOCKED, static_row_mask(model)), (S_J_ROT, rot),
                        (S_J_TRAVEL, model.joint_has_travel), (S_J_ANGLE, model.joint_has_angle),
                        (S_T_BODY, model.thruster_body), (S_T_AFTER, model.thruster_after_joint),
                        (S_CL_KIND, kind), (S_CL_PAIR, pair), (S_CL_B1, b1), (S_CL_B2, b2),
                        (S_BU_A, model.bushing_body_a), (S_BU_B, model.bushing_body_b)):
        topo(key, values)
    ids, desc, table = _tables(model)
    ae = model.aero
    for key, values in ((S_AE_BODY, ae.bodies if ae else []), (S_AE_REL, ae.relative_to if ae else []),
                        (S_AE_FREE, ids[0] if ae else []), (S_AE_INTER, ids[1] if ae else [])):
        topo(key, values)
    starts = np.cumsum([0] + [len(d) for d in desc])[:-1]
    topo(S_TB, N_ST + len(ints) + len(desc) + starts)   # the descriptors follow these addresses
    ints.extend(v for d in desc for v in d)
    U = len(model.bushing_names)
    st.update({N_BODY: N, N_SPRING: Ns, N_PUSHER: Np, N_JOINT: L, N_THRUSTER: T, K_PUSHER: K, K_THRUSTER: KT,
               N_PAIR: cm.n_pair, GRAV: GRAVITY[model.gravity], N_EVENT: Ns + Np + Np * K + 4 * L + 2 * U,
               N_CL_ROW: len(kind), N_BUSHING: U, N_AERO: A, ATM: ATMOSPHERE.get(ae.atmosphere, 0) if ae else 0,
               RADIAL: int(bool(ae and ae.radial))})
    n_axes = max([d[0] for d in desc], default=0)
    # scratch, mode and aux addresses
    Kr = 6 * L
    addr = 0
    for key, size in ((W_R, 9 * N), (W_WW, 3 * N), (W_F, 3 * N), (W_T, 3 * N), (W_DU, 6 * N), (W_INV_I, 9 * N),
                      (W_EA, 9), (W_EB, 9), (W_J, 12 * Kr), (W_JM, 12 * Kr), (W_C, Kr), (W_AXES, 3 * Kr),
                      (W_A, Kr * Kr), (W_CH, Kr * Kr), (W_CHINV, Kr * Kr), (W_RHS, Kr), (W_X, Kr), (W_RES, Kr),
                      (W_DX, Kr), (W_S, Kr), (W_BODY, 2 * Kr), (W_KIND, Kr), (W_JOINT, Kr), (W_INV_M, N), (W_CHD, Kr),
                      (W_TAB, len(table)), (W_FS, 4 * N), (W_IX, n_axes), (W_IW, n_axes), (W_AC, 12),
                      (W_PB, N)):
        st[key], addr = addr, addr + size
    st[N_W] = addr
    addr = 0
    for key, size in ((M_ENGAGED, L), (M_SP_CONTACT, Ns), (M_PU_CONTACT, Np), (M_T_START, T), (M_T_ON, T),
                      (M_BU_ENGAGED, U)):
        st[key], addr = addr, addr + size
    st[N_M] = addr
    addr = 0
    for key, size in ((A_JF, L), (A_JM, L), (A_JD, L), (A_JTRAVEL, L), (A_JANGLE, L), (A_SP_S, Ns), (A_SP_LAW, Ns),
                      (A_PU_S, Np), (A_BF, U), (A_BM, U), (A_BG, U), (A_POW, QUADRATURES),
                      (A_JDR, L), (A_BR, U)):
        st[key], addr = addr, addr + size
    st[N_A] = addr
    header = np.zeros(N_ST, np.int64)
    for key, value in st.items():
        header[key] = value
    return p, np.concatenate((header, np.asarray(ints, np.int64)))
