"""How much work a scenario asks for, bounded before anything is queued (SPEC 16).

The estimate is ``simulations x steps x (bodies + joints + forces + clearance points)``, the steps
``t_end / dt`` with rk4 and the most a dopri5 sample may try (``core.tableau.max_attempts``): a step
of the engine costs about one unit per body, element and clearance point, and a scenario over
``max_work`` (default 2e13, about a day of this machine's two cores) is refused with its
estimate, as is one with more bodies, elements or clearance points than the limits allow, or whose
histories (the nominal's and the five worst samples', every ``history_every`` steps) would take
more memory than ``max_history_bytes`` (``JETTISON_MAX_HISTORY_BYTES``, default 4 GB).
Simulations are the samples, plus the Sobol' design's; subset simulation is counted with the
levels it needs to reach a probability of 1e-6 (it stops earlier on a likelier event).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.tableau import max_attempts
from scenario.problems import Problem
from scenario.schema import Ring, Scenario

SUBSET_DEPTH = 1e-6
# bytes one sample holds while its chunk runs (parameters, engine state, temporaries): measured
# with tracemalloc on stage_skirt with nozzle rings of 16 to 4096 points, about 0.5 kB a point
# and 11 kB for the rest, here with margin (``tests/campaign/test_campaign.py`` checks it holds)
POINT_BYTES = 600
ELEMENT_BYTES = 2000
SAMPLE_BYTES = 4000
CHUNK_MEMORY = 256 * 2**20      # bytes a chunk may hold by default (``JETTISON_CHUNK_MEMORY``)
# bytes one history point of one sample takes, from the engine's record to the written table:
# measured (peak RSS) 1.2 kB a point on two bodies, one joint, one spring and a pair, 6.1 kB with
# four thrusters, here with margin
HISTORY_BYTES = 2000
HISTORY_ELEMENT_BYTES = 700
HISTORY_SAMPLES = 6             # a campaign records the nominal and its five worst samples
HISTORY_PIECE_BYTES = 256 * 2**20   # the histories are run and written in pieces of about this much


@dataclass(frozen=True)
class Limits:
    max_steps: int = 1_000_000
    max_samples: int = 10_000_000
    max_work: float = 2e13
    max_bodies: int = 100
    max_elements: int = 500
    max_points: int = 10_000
    max_history_bytes: float = 4e9


def clearance_points(sc: Scenario) -> int:
    """Points the clearance checks evaluate per step: a ring's count, one for any other item."""
    items = {(b.name, g.name): g for b in sc.bodies for g in b.geometry}
    total = 0
    for pair in sc.clearance:
        for ref in pair.between:
            g = items.get(tuple(ref.split(".", 1)))
            total += g.count if isinstance(g, Ring) else 1
    return total


def simulations(sc: Scenario) -> int:
    s = sc.sampling
    if s.method == "subset":
        levels = math.ceil(math.log(SUBSET_DEPTH) / math.log(s.seed_fraction))
        n = s.samples + levels * (s.samples - round(s.seed_fraction * s.samples))
    else:
        n = s.samples
    return n + (sc.sensitivity.samples * (len(sc.dispersions) + 2) if sc.sensitivity else 0)


def work(sc: Scenario) -> float:
    sim = sc.simulation
    # dopri5 samples are held to core.tableau.max_attempts steps, accepted or rejected
    steps = sim.t_end / sim.dt if sim.integrator == "rk4" else float(max_attempts(sim.t_end, sim.dt))
    return simulations(sc) * steps * (len(sc.bodies) + len(sc.joints) + len(sc.forces) + clearance_points(sc))


def sample_bytes(sc: Scenario) -> int:
    """An upper estimate of the memory one sample of ``sc`` holds while its chunk runs."""
    return (SAMPLE_BYTES + ELEMENT_BYTES * (len(sc.bodies) + len(sc.joints) + len(sc.forces))
            + POINT_BYTES * clearance_points(sc))


def chunk_rows(sc: Scenario, chunk_size: int, memory: float = CHUNK_MEMORY) -> int:
    """``chunk_size``, cut so that a chunk of ``sc`` holds at most ``memory`` bytes (one sample at least):
    ten 4096-point rings once cost 5 GB in a chunk of 1024."""
    return max(1, min(chunk_size, int(memory // sample_bytes(sc))))


def history_points(sc: Scenario) -> int:
    """History points of one sample: every ``history_every`` steps of ``dt`` (dopri5 records at
    the same times), and t_end."""
    sim = sc.simulation
    return int(sim.t_end / (sim.dt * sim.history_every)) + 2


def sample_history_bytes(sc: Scenario) -> float:
    """An upper estimate of the memory one sample's history takes."""
    per_point = HISTORY_BYTES + HISTORY_ELEMENT_BYTES * (len(sc.bodies) + len(sc.joints) + len(sc.forces)
                                                         + len(sc.clearance))
    return float(history_points(sc) * per_point)


def history_bytes(sc: Scenario) -> float:
    """An upper estimate of the memory the histories of a campaign of ``sc`` take, all at once."""
    return HISTORY_SAMPLES * sample_history_bytes(sc)


def size_problems(sc: Scenario, limits: Limits) -> list[Problem]:
    out = []
    if len(sc.bodies) > limits.max_bodies:
        out.append(Problem("bodies", f"{len(sc.bodies)} bodies is over the limit of {limits.max_bodies}"))
    if len(sc.joints) + len(sc.forces) > limits.max_elements:
        out.append(Problem("forces", f"{len(sc.joints)} joints + {len(sc.forces)} forces is over the limit of"
                                     f" {limits.max_elements} elements"))
    if (p := clearance_points(sc)) > limits.max_points:
        out.append(Problem("clearance", f"{p} clearance points is over the limit of {limits.max_points}"))
    if (w := work(sc)) > limits.max_work:
        out.append(Problem("sampling.samples", f"the work estimate {w:.3g} (simulations x steps x (bodies + elements"
                                               f" + clearance points)) is over the limit of {limits.max_work:.3g}"))
    if (h := history_bytes(sc)) > limits.max_history_bytes:
        out.append(Problem("simulation.history_every", f"{history_points(sc):.3g} history points a sample would take"
                                                       f" about {h / 1e9:.3g} GB, over the limit of"
                                                       f" {limits.max_history_bytes / 1e9:.3g} GB: record fewer"
                                                       " (a larger history_every)"))
    return out
