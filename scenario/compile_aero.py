"""The aerodynamic part of compilation (called by ``scenario.compile``): tables and multipliers.

Without an atmosphere (``environment.atmosphere: none``) a scenario's aero tables apply no loads.
Altitude comes from ``origin_altitude`` along ``up = -g/|g|`` (``-z`` of the inertial frame with no
gravity), or from the geocentric radius minus the Earth radius (the j2 ``radius``, else the
equatorial radius of WGS 84) with point_mass/j2 gravity.
"""

from __future__ import annotations

from datetime import UTC, datetime
from functools import lru_cache

import numpy as np

from core.aero import COEFFICIENTS, AeroModel, Table
from core.atmosphere import GAMMA, R_AIR, Tabulated
from scenario.schema import Scenario

EARTH_RADIUS = 6_378_137.0


# NRLMSISE-00 is tabulated from the ground to 1000 km every 250 m (4001 points, 5 ms of pymsis)
MSIS_STEP, MSIS_TOP = 250, 1_000_000


@lru_cache(maxsize=8)      # a campaign compiles its scenario once per chunk: pymsis runs once
def nrlmsise00(atm) -> Tabulated:
    """NRLMSISE-00 (pymsis, ``version=0``) at ``atm``'s place, instant and indices, tabulated
    against geometric altitude; the speed of sound is ``sqrt(gamma R T)`` with the model's
    temperature and the air constants of ``core.atmosphere`` (above about 90 km the mean molar
    mass falls and this under-estimates it, by 10 % at 200 km: Mach numbers there matter little)."""
    import pymsis  # only for a scenario that asks for it

    z = np.arange(0, MSIS_TOP + MSIS_STEP, MSIS_STEP, dtype=float)
    when = datetime.fromisoformat(atm.date)
    if when.tzinfo is not None:
        when = when.astimezone(UTC).replace(tzinfo=None)
    out = pymsis.calculate(np.datetime64(when), atm.longitude,
                           atm.latitude, z / 1000.0, f107s=atm.f107, f107as=atm.f107a, aps=[[atm.ap] * 7], version=0)
    out = np.asarray(out).reshape(len(z), -1)
    rho, temperature = out[:, pymsis.Variable.MASS_DENSITY], out[:, pymsis.Variable.TEMPERATURE]
    return Tabulated(MSIS_STEP, np.log(rho), np.sqrt(GAMMA * R_AIR * temperature))


def table(t) -> Table | None:
    if t is None:
        return None
    shape = tuple(len(x) for x in t.axes.values())
    values = np.zeros(shape + (6,))
    for k, c in enumerate(COEFFICIENTS):
        if c in t.coefficients:
            values[..., k] = np.asarray(t.coefficients[c], float)
    return Table(tuple(t.axes), tuple(np.asarray(x, float) for x in t.axes.values()), values)


def compile_aero(sc: Scenario, V, P: dict, body_index: dict[str, int]) -> AeroModel | None:
    """Fill the ``aero_*`` parameters of ``P`` and return the static tables (None: no aero loads)."""
    env = sc.environment
    bodies = [b for b in sc.bodies if b.aero is not None and (b.aero.free or b.aero.interaction)]
    if env.atmosphere.model == "none" or not bodies:
        return None
    base = [f"bodies.{b.name}.aero" for b in bodies]
    named = list(zip(base, bodies, strict=True))
    P["aero_area"] = np.stack([V.num(f"{p}.reference.area", b.aero.reference.area) for p, b in named], -1)
    P["aero_length"] = np.stack([V.num(f"{p}.reference.length", b.aero.reference.length) for p, b in named], -1)
    P["aero_point"] = np.stack([V.vec(f"{p}.reference.moment_point", b.aero.reference.moment_point) for p, b in named], 1)
    P["aero_free_scale"] = np.stack([V.num(f"{p}.free.scale", 1.0) for p in base], -1)
    P["aero_coef_scale"] = np.stack([np.stack([V.num(f"{p}.free.{c}.scale", 1.0) for c in COEFFICIENTS], -1)
                                     for p in base], 1)
    P["aero_inter_scale"] = np.stack([V.num(f"{p}.interaction.scale", 1.0) for p in base], -1)
    P["origin_altitude"] = V.num("environment.origin_altitude", env.origin_altitude)
    g = env.gravity
    if g.model == "uniform":
        gv = P["gravity_vector"]
        P["aero_up"] = -gv / np.linalg.norm(gv, axis=-1, keepdims=True)
    else:
        P["aero_up"] = np.tile([0.0, 0.0, -1.0], (V.B, 1))
    radial = g.model in ("point_mass", "j2")
    P["aero_earth_radius"] = P["gravity_radius"] if g.model == "j2" else np.full(V.B, EARTH_RADIUS)
    if env.atmosphere.model == "constant":
        P["atm_density"] = V.num("environment.atmosphere.density", env.atmosphere.density)
        P["atm_sound"] = V.num("environment.atmosphere.speed_of_sound", env.atmosphere.speed_of_sound)
    return AeroModel(
        table=nrlmsise00(env.atmosphere) if env.atmosphere.model == "nrlmsise00" else None,
        bodies=np.array([body_index[b.name] for b in bodies], int),
        free=tuple(table(b.aero.free) for b in bodies),
        interaction=tuple(table(b.aero.interaction) for b in bodies),
        relative_to=np.array([body_index[b.aero.interaction.relative_to] if b.aero.interaction else -1
                              for b in bodies], int),
        atmosphere=env.atmosphere.model, radial=radial)
