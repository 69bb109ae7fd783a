"""Small scenario documents for the tests, and a runner from document to core result."""

from __future__ import annotations

import copy
import math
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil

from campaign.compute import InProcess
from core.simulate import Result, simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load_document, validate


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


def run(doc: dict, overrides=None, batch: int = 1, history=(0,), engine: str = "auto") -> tuple[Result, object, object]:
    """Validate, compile and simulate ``doc``; history samples always run on the numpy path, so a
    test of the kernel passes ``history=()``."""
    sc = validate(doc)
    model, params = compile_scenario(sc, overrides, batch)
    return simulate(model, params, history_samples=list(history), engine=engine), model, params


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


def kickoff_campaign(samples: int = 400, seed: int = 7, p_fail: float = 0.1, method: str = "random",
                     t_end: float = 0.3, dispersions: list | None = None) -> dict:
    """A campaign whose answer is known: recontact exactly when the kick-off spring fails.

    A 100 N thruster on b pushes it towards a; the weld releases at 0.02 s (normal, sigma 2 ms).
    With its 2000 N spring, b leaves at about 1.6 m/s and cannot come back within ``t_end``; with
    the spring failed (bernoulli ``p_fail``) b closes the 5 mm gap at 0.25 m/s^2 and overlaps a
    by about 5 mm at 0.3 s. The release time, a normal input, is also the metric
    ``joint_release_time.j``.
    """
    weld = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld", "release": {"at": 0.02}}
    spring = {"name": "kick", "type": "spring", "bodies": ["a", "b"], "attach": [0.0, 0.0, 0.0], "direction": [1, 0, 0],
              "preload": 2000.0, "stiffness": 5000.0, "stroke": 0.1}
    thrust = {"name": "push_back", "type": "thruster", "body": "b", "point": [1.2, 0.1, -0.05],
              "direction": [-1, 0, 0], "thrust": {"time": [0.0, 10.0], "force": [100.0, 100.0]}}
    doc = two_bodies([weld], [spring, thrust], t_end=t_end, history_every=10)
    doc["bodies"][0]["geometry"] = [{"name": "face", "type": "sphere", "center": [-0.5, 0, 0], "radius": 0.5}]
    doc["bodies"][1]["geometry"] = [{"name": "base", "type": "sphere", "center": [0.505, 0, 0], "radius": 0.5}]
    doc["clearance"] = [{"name": "gap", "between": ["b.base", "a.face"]}]
    doc["criteria"] = {"min_clearance": 0.0, "joint_force_limit": {"j": 1.0e6}}
    doc["dispersions"] = dispersions if dispersions is not None else [
        {"target": "forces.kick.enabled", "distribution": "bernoulli", "p": p_fail},
        {"target": "joints.j.release.at", "distribution": "normal", "sigma": 0.002, "truncate": 3},
        {"target": "bodies.b.mass", "distribution": "normal", "sigma": 0.02, "relative": True},
    ]
    doc["sampling"] = {"method": method, "samples": samples, "seed": seed}
    return doc


class Counting(InProcess):
    """An in-process chunk runner that records what it was asked to compute."""

    def __init__(self):
        self.ranges, self.tasks = [], []

    def chunks(self, plan, ranges):
        self.ranges.extend(ranges)
        return super().chunks(plan, ranges)

    def map(self, fn, plan, tasks, keys):
        self.tasks.extend(keys)
        return super().map(fn, plan, tasks, keys)


def sphere_gap(beta: float, samples: int = 1000, seed: int = 1, method: str = "subset", sigma: float = 0.1,
               extra: list | None = None) -> dict:
    """Two still spheres whose surface gap is ``1 + dx`` m, ``dx`` normal with ``sigma``: the
    minimum clearance is linear in one normal input, so P(clearance_min < 1 - beta sigma) is
    Phi(-beta) exactly. Body b's mass is dispersed too and does nothing (nothing moves)."""
    def ball(name: str, x: float) -> dict:
        return body(name, 100.0, [x, 0.0, 0.0], [10.0, 10.0, 10.0, 0, 0, 0],
                    geometry=[{"name": "s", "type": "sphere", "center": [x, 0.0, 0.0], "radius": 0.5}])

    return {"name": "sphere-gap", "bodies": [ball("a", 0.0), ball("b", 2.0)],
            "clearance": [{"name": "gap", "between": ["a.s", "b.s"]}],
            "criteria": {"min_clearance": 1.0 - beta * sigma},
            "simulation": {"t_end": 0.002, "dt": 0.001},
            "dispersions": [{"target": "bodies.b.geometry.s.center[0]", "distribution": "normal", "sigma": sigma},
                            {"target": "bodies.b.mass", "distribution": "normal", "sigma": 1.0}, *(extra or [])],
            "sampling": {"method": method, "samples": samples, "seed": seed}}


def mixed(spring: dict | None, pusher: str | None, bushing: bool, thruster: str | None, aero: bool,
          gravity: bool, dt: float, history_every: int, release: float, misalignment: dict | None = None) -> dict:
    """The LEA example's two bodies with a chosen set of elements (its weld, aero tables, pusher),
    the weld misaligned by ``misalignment`` when given."""
    doc = load_document(examples.path("lea_hypersonic.yaml"))
    for key in ("dispersions", "correlations", "sampling"):
        doc.pop(key, None)
    doc["simulation"] = {"t_end": 0.1, "dt": dt, "history_every": history_every}
    doc["joints"][0]["release"] = {"at": release}
    if misalignment is not None:
        doc["joints"][0]["misalignment"] = misalignment
    if not aero:
        doc["environment"]["atmosphere"] = {"model": "none"}
    if not gravity:
        doc["environment"]["gravity"] = {"model": "none"}
    forces = []
    if pusher == "extension":
        forces.append(doc["forces"][0])
    elif pusher == "time":
        by_time = {k: v for k, v in doc["forces"][0].items() if k != "force_vs_extension"}
        forces.append({**by_time, "force_vs_time": {"time": [0.0, 0.03, 0.08], "force": [5.0e4, 4.0e4, 0.0]}})
    if spring is not None:
        forces.append({"name": "kick", "type": "spring", "bodies": ["interstage", "vehicle"], **spring})
    if bushing:
        forces.append({"name": "ring", "type": "bushing", "bodies": ["interstage", "vehicle"], "location": [0.0, 0.1, 0.0],
                       "stiffness": [2e6, 2e6, 2e6, 2e5, 2e5, 2e5], "damping": [2e3, 2e3, 2e3, 2e2, 2e2, 2e2],
                       "release": {"at": release + 0.01}})
    if thruster is not None:
        start = {"at": 0.02} if thruster == "at" else {"after_release_of": "interface", "delay": 0.005}
        forces.append({"name": "retro", "type": "thruster", "body": "interstage", "point": [-1.2, 0.2, 0.0],
                       "direction": [-1.0, 0.05, 0.0], "start": start,
                       "thrust": {"time": [0.0, 0.01, 0.05, 0.06], "force": [0.0, 2.0e4, 2.0e4, 0.0]}})
    doc["forces"] = forces
    return doc


# shared by the process tests (workers, api, install)
BIN = Path(sys.executable).parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scheduler(*options: str, scheme: str = "tcp") -> tuple[str, subprocess.Popen]:
    """A `dask scheduler` process (with ``options``) listening on a free loopback port:
    ``(address, process)``.

    Start workers only once it listens: a worker started beside it once bound the port picked
    for the scheduler (a worker listens on a random port), the scheduler exited, and the client
    waited on the worker for ever."""
    for _ in range(3):
        port = free_port()
        proc = subprocess.Popen([BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                 "--no-dashboard", *options], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                mine = {c.laddr.port for c in psutil.Process(proc.pid).net_connections("tcp") if c.status == psutil.CONN_LISTEN}
            except psutil.Error:
                mine = set()
            if port in mine:
                return f"{scheme}://127.0.0.1:{port}", proc
            time.sleep(0.1)
        proc.kill()                   # it lost the port to another process, or never came up
        proc.wait()
    raise RuntimeError("no dask scheduler came up on a free port in 3 tries")


# documents shared by the engine, scenario and api tests
WELD = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld"}


def thruster(name, point, direction, force, on="b", start=0.0):
    return {"name": name, "type": "thruster", "body": on, "point": point, "direction": direction,
            "thrust": {"time": [0.0, 10.0], "force": [force, force]}, "start": {"at": start}}


def bushing(release: dict | None = None, name: str = "bu", location=(0.0, 0.0, 0.0),
            stiffness=(1.0e5, 1.0e5, 1.0e5, 2e5, 2e5, 2e5), damping=(0.0,) * 6) -> dict:
    item = {"name": name, "type": "bushing", "bodies": ["a", "b"], "location": list(location),
            "stiffness": list(stiffness), "damping": list(damping)}
    return item if release is None else dict(item, release=release)


FREEDOM_CASES = {
    # type / extra fields: (free translation axes, free rotation axes) in the joint frame
    "weld": ({}, [], []),
    "ball": ({}, [], [0, 1, 2]),
    "hinge": ({"axis": [1, 0, 0]}, [], [0]),
    "slider": ({"axis": [1, 0, 0]}, [0], []),
    "cylindrical": ({"axis": [1, 0, 0]}, [0], [0]),
    "custom": ({"free": {"translation": ["y"], "rotation": ["z"]}}, [1], [2]),
}


def one_body(free=None, interaction=None, velocity=(0.0, 0.0, 0.0), attitude=None, rate=(0.0, 0.0, 0.0),
             atmosphere=None, t_end=0.1, history_every=1, second=False):
    doc = two_bodies(t_end=t_end, history_every=history_every)
    body = doc["bodies"][1]
    body["aero"] = {"reference": {"area": 1.5, "length": 2.0, "moment_point": [1.5, 0.0, 0.0]}}
    if free is not None:
        body["aero"]["free"] = free
    if interaction is not None:
        body["aero"]["interaction"] = interaction
    if not second:
        doc["bodies"] = [body]
    doc["stack"] = {"position": [0, 0, 0], "velocity": list(velocity),
                    "attitude": attitude or {"quaternion": [1, 0, 0, 0]}, "angular_velocity": list(rate)}
    doc["environment"] = {"gravity": {"model": "none"},
                          "atmosphere": atmosphere or {"model": "constant", "density": 0.05, "speed_of_sound": 300.0}}
    return doc


BASE = two_bodies(
    [{"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "weld", "release": {"at": 0.01}}],
    [{"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [0, 0.5, 0], "direction": [1, 0, 0],
      "preload": 100.0, "stiffness": 1000.0, "stroke": 0.1}],
    clearance=[], dispersions=[{"target": "bodies.b.mass", "distribution": "normal", "sigma": 1.0}],
)
BASE["bodies"][0]["geometry"] = [{"name": "skirt", "type": "tube", "a": [-1, 0, 0], "b": [0, 0, 0], "radius": 1.0}]
BASE["bodies"][1]["geometry"] = [{"name": "ring", "type": "ring", "center": [-0.5, 0, 0], "axis": [1, 0, 0],
                                  "radius": 0.5, "count": 8}]
BASE["clearance"] = [{"name": "pair", "between": ["b.ring", "a.skirt"]}]


# the rejections of SPEC 10, each (label, mutation, field path, message text)
CASES = [
    ("unknown field", lambda d: d["bodies"][0].update(colour="red"), "bodies[0].colour", "unknown field"),
    ("wrong type", lambda d: d["bodies"][1].update(mass="heavy"), "bodies[1].mass", "number"),
    ("non-finite", lambda d: d["bodies"][1].update(mass=math.inf), "bodies[1].mass", "finite"),
    ("non-positive mass", lambda d: d["bodies"][1].update(mass=0.0), "bodies[1].mass", "greater than 0"),
    ("inertia not PD", lambda d: d["bodies"][0].update(inertia=[1, 1, 1, 2, 0, 0]), "bodies[0].inertia",
     "positive definite"),
    ("triangle", lambda d: d["bodies"][0].update(inertia=[10, 1, 1, 0, 0, 0]), "bodies[0].inertia", "triangle"),
    ("unresolved body", lambda d: d["joints"][0].update(bodies=["a", "c"]), "joints[0].bodies[1]", "unknown body 'c'"),
    ("duplicate", lambda d: d["bodies"][1].update(name="a"), "bodies[1].name", "duplicate name"),
    ("zero axis", lambda d: d["joints"][0].update(type="hinge", axis=[0, 0, 0]), "joints[0].axis", "non-zero"),
    ("table order", lambda d: d["forces"].append(
        {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
         "stroke": 0.3, "force_vs_extension": {"extension": [0, 0.2, 0.1], "force": [1, 2, 3]}}),
     "forces[1].force_vs_extension.extension", "strictly increasing"),
    ("table shape", lambda d: d["forces"].append(
        {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
         "stroke": 0.3, "force_vs_extension": {"extension": [0, 0.1], "force": [1, 2, 3]}}),
     "forces[1].force_vs_extension", "same"),
    ("dispersion path", lambda d: d["dispersions"].append(
        {"target": "bodies.b.masss", "distribution": "normal", "sigma": 1.0}), "dispersions[1].target",
     "bodies.b.mass"),
    ("dispersion not numeric", lambda d: d["dispersions"].append(
        {"target": "forces.s.enabled", "distribution": "normal", "sigma": 1.0}), "dispersions[1].target", "boolean"),
    ("rho", lambda d: d.update(correlations=[{"targets": ["bodies.b.mass", "bodies.b.mass"], "rho": 1.0}]),
     "correlations[0].rho", "< 1"),
    ("dt", lambda d: d["simulation"].update(dt=0.0), "simulation.dt", "greater than 0"),
    ("clearance ref", lambda d: d["clearance"][0].update(between=["b.nozzle", "a.skirt"]),
     "clearance[0].between[0]", "unknown geometry item 'nozzle'"),
    ("thruster ref", lambda d: d["forces"].append(
        {"name": "t", "type": "thruster", "body": "b", "point": [0, 0, 0], "direction": [1, 0, 0],
         "thrust": {"time": [0, 1], "force": [1, 1]}, "start": {"after_release_of": "nope"}}),
     "forces[1].start.after_release_of", "unknown joint"),
]
