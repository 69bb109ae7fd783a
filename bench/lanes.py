"""What lanes of samples would buy the kernel: one RK4 step of the kick-off, a sample at a time
and in lockstep lanes, against the kernel itself.

    python bench/lanes.py [--batch 4096] [--steps 150] [--lanes 1,4,8,16,64]

The kernel (``core.fused``) integrates one sample at a time, in scalar arithmetic. Issue 13 asks
for lanes of 4-8 samples "where it pays". Lanes need every sample of a lane to take the same step
in lockstep, which the stepper does not give (events, releases and contact ends land each sample
on its own times), so before redesigning it this measures what lanes can pay at most on a phase
where every sample does take the same steps: the spring phase of ``examples/stage_skirt.yaml``
(two bodies, four preloaded springs in contact, released at t = 0, fixed 1 ms steps), the phase
that costs an rk4 sample most (about half its time).

One right-hand side is written once over arrays whose last axis is the lane, ``(N, 13, L)``,
``(E, 3, L)``: each stage of it (rotation matrices, springs, Newton-Euler, the RK4 sums) is a
loop over the lane with a straight-line body, which LLVM's loop vectoriser may turn into AVX
instructions. With ``L = 1``, run sample after sample, it is a scalar form; with ``L = 4 ... 64``
the lanes. It keeps the kernel's formulas (``core.springs.fused_axial``, ``core.fused.forces.rhs``)
but none of its bookkeeping: no event columns, no work balance, no joint solve, no aux, no
clearance. The kernel's own cost on the same samples and steps is printed with and without the
clearance pair, and the lanes are set against the second.

Checks: the lanes' end states equal the scalar form's (the same operations in the same order),
and the lanes' relative velocity and body rates are the kernel's on the same samples to round-off.

What it found (2026-12-18, this 2-core machine, 4096 samples, 150 steps): the kernel 1,530 ns per
sample-step, 1,316 without its clearance; the lanes of 4, 8, 16, 64: 995, 759, 655, 600 ns, so 1.3,
1.7, 2.0 and 2.2 times the kernel without its clearance, for the arithmetic alone. The same code
one sample after another (lanes of 1) takes 2,313 ns: its ``(N, 13, L)`` indexing costs more than
the kernel's flat buffers, and part of what the lanes win is that cost shared out. LLVM vectorises
little of it (``inspect_asm``: a few dozen AVX instructions in the rotations and springs, none in
Newton-Euler); the gain is mostly independent lanes in flight at once. LLVM's remarks
(``llvmlite.binding.set_option("", "--pass-remarks-missed=loop-vectorize")`` before compiling) say
why: "too many memory checks needed", since numba tells it nothing of which arrays alias, even with
every input in one array; with ``--runtime-memory-check-threshold=64`` its cost model then declines
("vectorization is not beneficial"), and the times do not move. A lockstep kernel would add
masks, per-lane events and the work balance to this; its gain on this phase is below these figures.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__":
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import argparse
import time

import numba
import numpy as np

from campaign.sampling import Design
from core.bodies import initial_state
from core.fused.vec import add, cross, dot, scale, sub
from core.simulate import simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.paths import set_path
from scenario.validation import load_document, validate

FLAGS = dict(cache=False, nogil=True, error_model="numpy", fastmath={"contract"})


@numba.njit(inline="always", **FLAGS)
def _v(a, i, j, ln):
    return (a[i, j, ln], a[i, j + 1, ln], a[i, j + 2, ln])


@numba.njit(inline="always", **FLAGS)
def _m(R, n, ln, v):
    """``R_n v`` for lane ln of ``R (N, 9, L)``."""
    return (R[n, 0, ln] * v[0] + R[n, 1, ln] * v[1] + R[n, 2, ln] * v[2],
            R[n, 3, ln] * v[0] + R[n, 4, ln] * v[1] + R[n, 5, ln] * v[2],
            R[n, 6, ln] * v[0] + R[n, 7, ln] * v[1] + R[n, 8, ln] * v[2])


@numba.njit(inline="always", **FLAGS)
def _mt(R, n, ln, v):
    return (R[n, 0, ln] * v[0] + R[n, 3, ln] * v[1] + R[n, 6, ln] * v[2],
            R[n, 1, ln] * v[0] + R[n, 4, ln] * v[1] + R[n, 7, ln] * v[2],
            R[n, 2, ln] * v[0] + R[n, 5, ln] * v[1] + R[n, 8, ln] * v[2])



@numba.njit(inline="always", **FLAGS)
def _acc(a, n, ln, v, s):
    a[n, 0, ln] += s * v[0]
    a[n, 1, ln] += s * v[1]
    a[n, 2, ln] += s * v[2]



@numba.njit(**FLAGS)
def _rotations(y, R, L):
    """``R (N, 9, L)``: each body's R_WB from its quaternion (``core.fused.vec.quat_to_matrix``)."""
    for n in range(y.shape[0]):
        for ln in range(L):
            w, x, yq, z = y[n, 6, ln], y[n, 7, ln], y[n, 8, ln], y[n, 9, ln]
            xx, yy, zz = x * x, yq * yq, z * z
            xy, xz, yz = x * yq, x * z, yq * z
            wx, wy, wz = w * x, w * yq, w * z
            R[n, 0, ln], R[n, 1, ln], R[n, 2, ln] = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
            R[n, 3, ln], R[n, 4, ln], R[n, 5, ln] = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
            R[n, 6, ln], R[n, 7, ln], R[n, 8, ln] = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)


@numba.njit(**FLAGS)
def _springs(y, R, cg, sp, attach, direction, F, T, L):
    """Forces and torques ``F, T (N, 3, L)`` of springs from body 0 to body 1 (``sp (E, 4, L)``:
    preload, stiffness, damping, in contact and enabled) attached at ``attach (E, 3, L)`` (stack
    axes at t = 0) along ``direction (E, 3, L)`` in body 0's axes (``core.springs.fused_axial``)."""
    for n in range(F.shape[0]):
        for k in range(3):
            for ln in range(L):
                F[n, k, ln] = 0.0
                T[n, k, ln] = 0.0
    for e in range(attach.shape[0]):
        for ln in range(L):
            c = _v(attach, e, 0, ln)
            arm_a, arm_b = _m(R, 0, ln, sub(c, _v(cg, 0, 0, ln))), _m(R, 1, ln, sub(c, _v(cg, 1, 0, ln)))
            wa, wb = _m(R, 0, ln, _v(y, 0, 10, ln)), _m(R, 1, ln, _v(y, 1, 10, ln))
            pa, pb = add(_v(y, 0, 0, ln), arm_a), add(_v(y, 1, 0, ln), arm_b)
            va, vb = add(_v(y, 0, 3, ln), cross(wa, arm_a)), add(_v(y, 1, 3, ln), cross(wb, arm_b))
            d = _m(R, 0, ln, _v(direction, e, 0, ln))
            gap = sub(pb, pa)
            s = dot(d, gap)
            sdot = dot(cross(wa, d), gap) + dot(d, sub(vb, va))
            f = scale((sp[e, 0, ln] - sp[e, 1, ln] * s - sp[e, 2, ln] * sdot) * sp[e, 3, ln], d)
            _acc(F, 1, ln, f, 1.0)
            _acc(F, 0, ln, f, -1.0)
            _acc(T, 1, ln, cross(sub(pb, _v(y, 1, 0, ln)), f), 1.0)
            _acc(T, 0, ln, cross(sub(pb, _v(y, 0, 0, ln)), f), -1.0)


@numba.njit(**FLAGS)
def _newton_euler(y, dy, R, mass, inertia, inv_inertia, F, T, L):
    """``dy (N, 13, L)``: the state's derivative under ``F, T`` (inertial, about the cgs), the
    torque and gyroscopic terms in body axes (``core.fused.forces.rhs``)."""
    for n in range(y.shape[0]):
        for ln in range(L):
            w = _v(y, n, 10, ln)
            Iw = (dot(_v(inertia, n, 0, ln), w), dot(_v(inertia, n, 3, ln), w), dot(_v(inertia, n, 6, ln), w))
            tb = sub(_mt(R, n, ln, _v(T, n, 0, ln)), cross(w, Iw))
            dw = (dot(_v(inv_inertia, n, 0, ln), tb), dot(_v(inv_inertia, n, 3, ln), tb),
                  dot(_v(inv_inertia, n, 6, ln), tb))
            inv_m = 1.0 / mass[n, ln]
            qw, qx, qy, qz = y[n, 6, ln], y[n, 7, ln], y[n, 8, ln], y[n, 9, ln]
            for i in range(3):
                dy[n, i, ln] = y[n, 3 + i, ln]
                dy[n, 3 + i, ln] = inv_m * F[n, i, ln]
            dy[n, 10, ln], dy[n, 11, ln], dy[n, 12, ln] = dw[0], dw[1], dw[2]
            dy[n, 6, ln] = 0.5 * (-qx * w[0] - qy * w[1] - qz * w[2])
            dy[n, 7, ln] = 0.5 * (qw * w[0] + qy * w[2] - qz * w[1])
            dy[n, 8, ln] = 0.5 * (qw * w[1] - qx * w[2] + qz * w[0])
            dy[n, 9, ln] = 0.5 * (qw * w[2] + qx * w[1] - qy * w[0])


@numba.njit(**FLAGS)
def _rhs(y, dy, P, S, L):
    cg, mass, inertia, inv_inertia, sp, attach, direction = P
    R, F, T = S
    _rotations(y, R, L)
    _springs(y, R, cg, sp, attach, direction, F, T, L)
    _newton_euler(y, dy, R, mass, inertia, inv_inertia, F, T, L)


@numba.njit(**FLAGS)
def _axpy(out, y, c, x, L):
    for n in range(y.shape[0]):
        for i in range(13):
            for ln in range(L):
                out[n, i, ln] = y[n, i, ln] + c * x[n, i, ln]


@numba.njit(**FLAGS)
def rk4_steps(y, h, steps, P, S, K, L):
    """``steps`` RK4 steps of h on every lane of ``y (N, 13, L)``, in place; ``K (5, N, 13, L)``
    scratch."""
    k1, k2, k3, k4, ys = K[0], K[1], K[2], K[3], K[4]
    for _ in range(steps):
        _rhs(y, k1, P, S, L)
        _axpy(ys, y, 0.5 * h, k1, L)
        _rhs(ys, k2, P, S, L)
        _axpy(ys, y, 0.5 * h, k2, L)
        _rhs(ys, k3, P, S, L)
        _axpy(ys, y, h, k3, L)
        _rhs(ys, k4, P, S, L)
        for n in range(y.shape[0]):
            for i in range(13):
                for ln in range(L):
                    y[n, i, ln] += h / 6.0 * (k1[n, i, ln] + 2.0 * k2[n, i, ln] + 2.0 * k3[n, i, ln] + k4[n, i, ln])
            for ln in range(L):
                q = np.sqrt(y[n, 6, ln] ** 2 + y[n, 7, ln] ** 2 + y[n, 8, ln] ** 2 + y[n, 9, ln] ** 2)
                for i in range(6, 10):
                    y[n, i, ln] /= q


@numba.njit(inline="always", **FLAGS)
def _lanes(a, g, L):
    """The lanes ``g .. g + L`` of ``a (..., B)``, contiguous."""
    return np.ascontiguousarray(a[..., g:g + L])


@numba.njit(**FLAGS)
def run_lanes(y, h, steps, P, L):
    """Every sample of ``y (N, 13, B)`` in lanes of L (B a multiple of L), each lane group for
    ``steps`` steps; the parameters ``P`` with the same last axis B."""
    N, B = y.shape[0], y.shape[2]
    S = (np.empty((N, 9, L)), np.empty((N, 3, L)), np.empty((N, 3, L)))
    K = np.empty((5, N, 13, L))
    yl = np.empty((N, 13, L))
    for g in range(0, B, L):
        yl[:] = y[:, :, g:g + L]
        Pl = (_lanes(P[0], g, L), _lanes(P[1], g, L), _lanes(P[2], g, L), _lanes(P[3], g, L),
              _lanes(P[4], g, L), _lanes(P[5], g, L), _lanes(P[6], g, L))
        rk4_steps(yl, h, steps, Pl, S, K, L)
        y[:, :, g:g + L] = yl


def kick_off(batch: int, steps: int, dt: float, clearance: bool = True):
    """The stage_skirt scenario released at t = 0 for ``steps`` fixed steps (without its clearance
    pair unless ``clearance``), its dispersed parameters and their lanes' arrays."""
    doc = load_document(examples.path("stage_skirt.yaml"))
    if not clearance:
        doc["clearance"], doc["criteria"] = [], {}
    for path, value in (("joints.separation_plane.release.at", 0.0), ("simulation.t_end", steps * dt),
                        ("simulation.dt", dt), ("simulation.history_every", 10 ** 6)):
        set_path(doc, path, value)
    # every lane of a lockstep group takes the same steps: no dispersed release time
    doc["dispersions"] = [d for d in doc["dispersions"] if not d["target"].startswith("joints.")]
    doc["sampling"] = {"method": "random", "samples": batch, "seed": 1}
    sc = validate(doc)
    model, params = compile_scenario(sc, Design.of(sc).inputs(np.arange(batch)), batch)
    lane = lambda a: np.ascontiguousarray(np.moveaxis(np.asarray(a, float), 0, -1))  # noqa: E731
    sp = np.stack([params["spring_preload"], params["spring_stiffness"], params["spring_damping"],
                   params["spring_enabled"].astype(float)], axis=2)
    rot = np.asarray(params["body_inertia"], float)
    P = (lane(params["body_cg"]), lane(params["body_mass"]), lane(rot.reshape(batch, -1, 9)),
         lane(np.linalg.inv(rot).reshape(batch, -1, 9)), lane(sp), lane(params["spring_attach"]),
         lane(params["spring_direction"]))
    return model, params, P


def kernel_time(model, params):
    """The kernel's result on ``params`` and its best time of three, compiled or loaded before."""
    simulate(model, params.take(np.arange(8)))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        res = simulate(model, params)
        best = min(best, time.perf_counter() - t0)
    return res, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=150, help="1 ms steps; the springs stay in contact for ~200")
    ap.add_argument("--lanes", default="1,4,8,16,64")
    args = ap.parse_args()
    dt, B = 1e-3, args.batch
    for clearance in (True, False):         # the lanes below have no clearance: the second is their baseline
        model, params, P = kick_off(B, args.steps, dt, clearance)
        res, best = kernel_time(model, params)
        assert (res.steps == args.steps).all(), "the kernel did not take the fixed steps of a spring phase"
        kernel_ns = best / (B * args.steps) * 1e9
        print(f"kernel (core.simulate, numba), {'everything included' if clearance else 'without the clearance pair'}: "
              f"{kernel_ns:6.1f} ns per sample-step")
    zero = np.zeros((B, 3))
    y0 = np.ascontiguousarray(np.moveaxis(initial_state(params["body_cg"], zero, zero, params["stack_quaternion"],
                                                        params["stack_rate"]), 0, -1))
    ends = {}
    for L in [int(x) for x in args.lanes.split(",")]:
        run_lanes(y0.copy(), dt, 1, P, L)      # compile for this L
        best = np.inf
        for _ in range(3):
            y = y0.copy()
            t0 = time.perf_counter()
            run_lanes(y, dt, args.steps, P, L)
            best = min(best, time.perf_counter() - t0)
        ends[L] = y
        ns = best / (B * args.steps) * 1e9
        print(f"right-hand side and RK4 sums only, lanes of {L:3d}: {ns:6.1f} ns per sample-step, "
              f"{kernel_ns / ns:.2f} times the kernel without clearance")
    ref = ends[min(ends)]
    for L, y in ends.items():
        print(f"lanes of {L:3d}: largest difference of the end state from lanes of {min(ends)}: "
              f"{np.abs(y - ref).max():.1e}")
    dv = (ref[1, 3:6] - ref[0, 3:6]).T
    dv_kernel = res.y_end[:, 1, 3:6] - res.y_end[:, 0, 3:6]
    rates = np.abs(ref[:, 10:13].transpose(2, 0, 1) - res.y_end[..., 10:13]).max()
    print(f"relative velocity, this form against the kernel, largest difference: {np.abs(dv - dv_kernel).max():.1e} m/s"
          f" (of {np.abs(dv_kernel).max():.2f}); body rates: {rates:.1e} rad/s")


if __name__ == "__main__":
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "Lockstep lanes against the kernel (bench/lanes.py)")
