"""Engine throughput: samples per second per core, against scipy's solve_ivp one sample at a time.

    python bench/engine.py [--sizes 1,1000,10000] [--baseline 3] [--engines numba,numpy]
                           [--integrators-batch 10000]

Scenario: examples/stage_skirt.yaml (two bodies, weld released at 0.05 s, four kick-off springs,
2 s). The baseline integrates the same right-hand side one sample at a time with DOP853
(rtol 1e-9), stopping at every event with solve_ivp's terminal events; the reference is the
same driver at rtol 1e-13. Each batch size runs on each engine of ``core.simulate`` (the compiled
kernel ``numba``, whose compilation or cache load is done once before timing, and the numpy
reference path). Accuracy is reported for the separation velocity and the upper
stage's tip-off rate q_end. Peak memory is the process's max RSS after each batch size. Last,
examples/lea_hypersonic.yaml runs with its aero tables and without an atmosphere (no aero
loads), same batch, on each engine: the ratio per step is the cost of the aerodynamics; and
examples/launcher_separation.yaml with and without its propellant: the cost of variable mass.

Integrators: the dispersed stage_skirt batch on the kernel with rk4 at its 1 ms and with dopri5
at rtol 1e-6, 1e-8 and 1e-10 (dt 0.05 s, the largest step while anything acts): samples/s, the
ratio to the baseline, evaluations of the right-hand side per sample (counted on the numpy path,
20 samples, rejected steps and event trials included), and the nominal's separation velocity and
clearance minimum against rk4 at dt 1e-5.
"""

from __future__ import annotations

import sys
from pathlib import Path

# run as a script, this folder would come first on sys.path and bench/campaign.py would shadow
# the `campaign` package (as in bench/campaign.py)
if __name__ == "__main__":
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import argparse
import resource
import time

import numpy as np
from scipy.integrate import solve_ivp

import core.simulate as simulate_module
from campaign.sampling import Design
from core import events
from core.bodies import initial_state
from core.dynamics import Mode, point_separation, rhs
from core.simulate import simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load, load_document, validate

PAST_ROOT = 1e-12       # of an event column (margins of order 1): about 1e-13 s on the kick-off


def solve_ivp_run(model, params, rtol: float) -> np.ndarray:
    """One sample, event by event: returns the end state (N, 13)."""
    N = model.n_body
    zero = np.zeros((1, 3))     # the engines' frame (core.bodies.inertial); the metrics do not depend on it
    y = initial_state(params["body_cg"], zero, zero,
                      params["stack_quaternion"], params["stack_rate"])[0]
    lay = events.layout(model, params)
    mode = Mode(np.ones((1, model.n_joint), bool), params["spring_enabled"].copy(), params["pusher_enabled"].copy(),
                params["bushing_enabled"].copy(), np.full((1, 0), np.inf), np.zeros((1, 0), bool),
                params["stack_position"].copy(), np.zeros((1, N), bool))
    t = 0.0
    release = params["joint_release_at"][0]
    while t < model.t_end - 1e-12:
        nxt = min([model.t_end] + [r for r, e in zip(release, mode.joint_engaged[0], strict=True) if e and r > t + 1e-12])

        def f(tt, yy):
            return rhs(np.array([tt]), yy.reshape(1, N, 13), mode, model, params, want_aux=False)[0].ravel()

        def column(e):
            def g(tt, yy):
                aux = rhs(np.array([tt]), yy.reshape(1, N, 13), mode, model, params)[2]
                # a hair past the root, as the engines end a cut step (the "hi" side of their
                # bracket): at the located state the column is then negative, and toggled it agrees;
                # located a hair short, the toggled column was due at once and flipped back
                return events.values(aux, mode, params, model, lay)[0, e] + PAST_ROOT
            g.terminal, g.direction = True, -1
            return g

        cols = [e for e in range(lay.n) if not lay.kink[e]]
        sol = solve_ivp(f, (t, nxt), y.ravel(), method="DOP853", rtol=rtol, atol=rtol * 1e-3,
                        events=[column(e) for e in cols])
        y, t = sol.y[:, -1].reshape(N, 13).copy(), sol.t[-1]
        y[:, 6:10] /= np.linalg.norm(y[:, 6:10], axis=-1, keepdims=True)
        fired = np.zeros((1, lay.n), bool)
        for e, te in zip(cols, sol.t_events, strict=True):
            fired[0, e] = len(te) > 0
        events.apply(fired, mode, lay)
        if abs(t - nxt) < 1e-12:
            mode.joint_engaged[0] &= ~(release <= t + 1e-12)
        for _ in range(lay.n + 1):
            # columns that crossed together with the terminal one are negative at its root, where
            # solve_ivp sees no crossing left: apply them now (core.simulate._settle)
            aux = rhs(np.array([t]), y.reshape(1, N, 13), mode, model, params)[2]
            due = (events.values(aux, mode, params, model, lay) < 0.0) & ~lay.kink
            if not due.any():
                break
            events.apply(due, mode, lay)
    return y


def metrics(model, params, y):
    """Separation velocity and the upper stage's tip-off rate q of end states ``(B, N, 13)``."""
    y = y.reshape((-1,) + y.shape[-2:])
    _, rate = point_separation(y, model.joint_body_a, model.joint_body_b, params["joint_location"], params["body_cg"])
    return rate[:, 0], y[:, 1, 11]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1,1000,10000")
    ap.add_argument("--baseline", type=int, default=3, help="samples run through solve_ivp")
    ap.add_argument("--engines", default="numba,numpy")
    ap.add_argument("--aero-batch", type=int, default=1000, help="batch of the aero on/off comparison")
    ap.add_argument("--propellant-batch", type=int, default=200, help="batch of the variable-mass comparison")
    ap.add_argument("--integrators-batch", type=int, default=10000, help="batch of the integrator comparison (0: skip)")
    args = ap.parse_args()
    sc = load(examples.path("stage_skirt.yaml"))
    model1, params1 = compile_scenario(sc, batch=1)
    ref = solve_ivp_run(model1, params1, 1e-13)
    v_ref, q_ref = metrics(model1, params1, ref)
    t0 = time.perf_counter()
    for _ in range(args.baseline):
        base = solve_ivp_run(model1, params1, 1e-9)
    base_rate = args.baseline / (time.perf_counter() - t0)
    v_b, q_b = metrics(model1, params1, base)
    print(f"reference (DOP853 rtol 1e-13): separation velocity {v_ref[0]:.12g} m/s, tip-off q {q_ref[0]:.12g} rad/s")
    print(f"baseline solve_ivp DOP853 rtol 1e-9: {base_rate:8.2f} samples/s;"
          f" rel. error v {abs(v_b[0] / v_ref[0] - 1):.2e}, q {abs(q_b[0] / q_ref[0] - 1):.2e}")
    engines = args.engines.split(",")
    if "numba" in engines:
        simulate(model1, params1, engine="numba")          # compile, or load the cache, untimed
    for B in (int(s) for s in args.sizes.split(",")):
        model, params = compile_scenario(sc, batch=B)
        for engine in engines:
            t0 = time.perf_counter()
            res = simulate(model, params, engine=engine)
            rate = B / (time.perf_counter() - t0)
            v, q = metrics(model, params, res.y_end)
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            print(f"jettison {engine:5s} B={B:>7}: {rate:9.1f} samples/s ({rate / base_rate:7.1f}x baseline);"
                  f" rel. error v {np.abs(v / v_ref - 1).max():.2e}, q {np.abs(q / q_ref - 1).max():.2e};"
                  f" peak RSS {rss:.0f} MiB")
    if args.integrators_batch:
        integrators(sc, args.integrators_batch, base_rate, v_ref[0], q_ref[0])
    for engine in engines:
        aero_cost(args.aero_batch, engine)
        propellant_cost(args.propellant_batch, engine)


INTEGRATORS = {"rk4 dt 1 ms": {"integrator": "rk4"},
               **{f"dopri5 rtol {r:g}": {"integrator": "dopri5", "rtol": r, "atol": 1e-3 * r, "dt": 0.05}
                  for r in (1e-6, 1e-8, 1e-10)}}


def integrators(sc, B: int, base_rate: float, v_ref: float, q_ref: float) -> None:
    """The kernel's rate, evaluations per sample and error for each integrator (module docstring)."""
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["sampling"]["samples"] = max(B, doc["sampling"]["samples"])
    drawn = Design.of(validate(doc)).inputs(np.arange(B))

    def variant(sim: dict):
        return validate({**doc, "simulation": {**doc["simulation"], **sim}})

    fine_model, fine_params = compile_scenario(variant({"integrator": "rk4", "dt": 1e-5}))
    fine = simulate(fine_model, fine_params, engine="numba")
    v_fine, cl_fine = fine.separation_velocity_end[0, 0], fine.clearance_min[0, 0]
    for label, sim in INTEGRATORS.items():
        one = variant(sim)
        model, params = compile_scenario(one, drawn, B)
        simulate(model, params.take(np.arange(1)), engine="numba")     # compile, or load the cache, untimed
        t0 = time.perf_counter()
        res = simulate(model, params, engine="numba")
        rate = B / (time.perf_counter() - t0)
        calls = evaluations(one, {k: v[:20] for k, v in drawn.items()}, 20)
        nominal = simulate(*compile_scenario(one), engine="numba")
        v, q = metrics(*compile_scenario(one), nominal.y_end)
        print(f"{label:18s} B={B}: {rate:8.0f} samples/s ({rate / base_rate:6.0f}x baseline), {calls:6.0f}"
              f" evaluations/sample, {res.steps.mean():6.1f} steps; nominal v {abs(v[0] / v_ref - 1):.1e}"
              f" q {abs(q[0] / q_ref - 1):.1e} rel. to DOP853 1e-13; against rk4 dt 1e-5: v"
              f" {abs(nominal.separation_velocity_end[0, 0] - v_fine):.1e} m/s, clearance"
              f" {abs(nominal.clearance_min[0, 0] - cl_fine):.1e} m")


def evaluations(sc, drawn: dict, n: int) -> float:
    """Right-hand-side evaluations per sample of ``n`` samples on the numpy path."""
    calls = [0]
    real = simulate_module.rhs

    def counting(t, y, *a, **k):
        calls[0] += len(y)
        return real(t, y, *a, **k)

    simulate_module.rhs = counting
    try:
        simulate(*compile_scenario(sc, drawn, n), engine="numpy")
    finally:
        simulate_module.rhs = real
    return calls[0] / n


def aero_cost(B: int, engine: str) -> None:
    """examples/lea_hypersonic.yaml with its tables against the same scenario without atmosphere."""
    doc = load_document(examples.path("lea_hypersonic.yaml"))
    off = {**doc, "environment": {**doc["environment"], "atmosphere": {"model": "none"}}}
    step_cost("lea_hypersonic", "aerodynamics", off, doc, B, engine)


def propellant_cost(B: int, engine: str) -> None:
    """examples/launcher_separation.yaml against the same scenario whose bodies carry no propellant
    and whose thrusters burn none (the same thrust tables): the cost of variable mass."""
    doc = load_document(examples.path("launcher_separation.yaml"))
    fixed = {**doc, "bodies": [{k: v for k, v in b.items() if k != "propellant"} for b in doc["bodies"]],
             "forces": [{k: v for k, v in f.items() if k != "isp"} for f in doc["forces"]],
             "dispersions": [d for d in doc["dispersions"] if "propellant" not in d["target"] and "isp" not in d["target"]],
             "correlations": doc.get("correlations", [])}
    step_cost("launcher_separation", "variable mass", fixed, doc, B, engine)


def step_cost(name: str, what: str, without: dict, with_: dict, B: int, engine: str, repeat: int = 3) -> None:
    """Time per step of a scenario with a feature against the same scenario without it, same
    batch: the best of ``repeat`` runs of each, alternating (this machine's speed drifts by tens of
    per cent between runs a few seconds apart)."""
    rates: dict[str, float] = {}
    steps: dict[str, float] = {}
    cases = {}
    for label, doc in (("without", without), ("with", with_)):
        model, params = compile_scenario(validate(doc), batch=B)
        simulate(model, params.take(np.arange(1)), engine=engine)    # compile, or load the cache, untimed
        cases[label] = (model, params)
    for _ in range(repeat):
        for label, (model, params) in cases.items():
            t0 = time.perf_counter()
            res = simulate(model, params, engine=engine)
            rates[label] = max(rates.get(label, 0.0), B / (time.perf_counter() - t0))
            steps[label] = res.steps.mean()
    for label in cases:
        print(f"{name} {engine} {what} {label}, B={B}: {rates[label]:.1f} samples/s (best of {repeat};"
              f" {int(steps[label])} steps per sample)")
    per_step = (rates["without"] * steps["without"]) / (rates["with"] * steps["with"])
    print(f"{what} cost ({engine}): a step with it takes {per_step:.2f}x the step without")


if __name__ == "__main__":
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "Engine throughput and accuracy (bench/engine.py)")
