"""What every field of a scenario means, and its unit: the words of the JSON Schema.

``scenario.schema`` gives each model's fields their types and rules; this module gives them a
meaning and a unit (``"1"`` for a pure number), written into the schema by :func:`describe` (the
models' ``json_schema_extra``), so that ``jettison validate --schema``, ``GET /scenarios/schema``
and the docs' scenario reference, generated from that schema, say the same. Fields are looked up
by model and then by the model's bases (a dispersion's ``target`` is ``_Dispersion``'s). A short
example of each element is part of its model's schema (``examples``); the tests validate every one.
"""

from __future__ import annotations

from typing import Any

NAME = ("", "its name: unique in its list, the key of every output column about it ([A-Za-z0-9_.-], 1-64)")
TWO_BODIES = ("", "the two bodies [A, B] it joins (names of `bodies`)")
ENABLED = ("", "false: the element does nothing (a dispersed bernoulli models one that fails to act)")
POINT = "m"

FIELDS: dict[str, dict[str, tuple[str, str]]] = {
    "Scenario": {
        "name": ("", "the scenario's name: the default output folder out/<name>; at least one character other than '.'"),
        "description": ("", "free text, at most 64 KiB (copied into every output file's metadata)"),
        "stack": ("", "the rigid motion of the whole assembled stack at t = 0"),
        "environment": ("", "gravity, atmosphere and the altitude origin"),
        "bodies": ("", "the rigid bodies; each body frame coincides with the stack frame at t = 0"),
        "joints": ("", "the constraints between bodies (CFE joints) and how they release"),
        "forces": ("", "springs, pushers, bushings and thrusters"),
        "clearance": ("", "pairs of geometry items that must not touch; their minimum distance is reported"),
        "criteria": ("", "what counts as a recontact and as an overload"),
        "simulation": ("", "the time span, integrator and output rate"),
        "dispersions": ("", "the dispersed inputs of a campaign (sample 0 is always the nominal)"),
        "correlations": ("", "rank correlations between dispersed inputs (Gaussian copula)"),
        "sampling": ("", "the sampling design, its sample count and seed"),
        "sensitivity": ("", "optional: variance-based (Sobol') indices of every metric to every dispersed input"),
    },
    "Stack": {
        "position": ("m", "inertial position of the stack frame's origin at t = 0"),
        "velocity": ("m/s", "inertial velocity of the stack frame's origin at t = 0"),
        "attitude": ("", "attitude of the stack frame (body to inertial): a quaternion or 3-2-1 angles"),
        "angular_velocity": ("rad/s", "angular velocity of the stack, stack-frame components (p, q, r)"),
    },
    "Quaternion": {"quaternion": ("1", "[w, x, y, z], scalar first, body to inertial; normalised when read")},
    "Euler321": {
        "roll_deg": ("deg", "roll about x, applied last of the 3-2-1 sequence"),
        "pitch_deg": ("deg", "pitch about y, applied second"),
        "yaw_deg": ("deg", "yaw about z, applied first"),
    },
    "Environment": {
        "gravity": ("", "the gravity model, by `model`"),
        "atmosphere": ("", "the atmosphere model, by `model` (aerodynamics needs one other than none)"),
        "origin_altitude": ("m", "altitude of the inertial origin with none or uniform gravity (altitude = this + r.up)"),
    },
    "GravityNone": {"model": ("", "none: no gravity")},
    "GravityUniform": {"model": ("", "uniform: a constant field"),
                       "vector": ("m/s^2", "the gravity acceleration, inertial components")},
    "GravityPointMass": {"model": ("", "point_mass: the Earth as a point, inertial origin at its centre"),
                         "mu": ("m^3/s^2", "gravitational parameter (3.986004418e14 for the Earth)")},
    "GravityJ2": {"model": ("", "j2: point mass plus the J2 oblateness term, z the spin axis"),
                  "mu": ("m^3/s^2", "gravitational parameter"),
                  "j2": ("1", "second zonal harmonic (1.08263e-3 for the Earth)"),
                  "radius": ("m", "equatorial radius of the J2 term (6378137 for the Earth)")},
    "AtmosphereNone": {"model": ("", "none: vacuum, no aerodynamic loads")},
    "AtmosphereUS1976": {"model": ("", "us1976: the 1976 US standard atmosphere at the geometric altitude of each CG")},
    "AtmosphereConstant": {"model": ("", "constant: the same air at every altitude"),
                           "density": ("kg/m^3", "air density"),
                           "speed_of_sound": ("m/s", "speed of sound, for the Mach number")},
    "AtmosphereNRLMSISE00": {
        "model": ("", "nrlmsise00: the NRLMSISE-00 model (pymsis) tabulated against altitude at one place and instant"),
        "f107": ("sfu", "daily F10.7 solar flux of the previous day"),
        "f107a": ("sfu", "81-day average F10.7, centred on the date"),
        "ap": ("1", "daily geomagnetic Ap index"),
        "date": ("", "the instant, ISO 8601 UTC (e.g. 2026-03-20T12:00:00)"),
        "latitude": ("deg", "geodetic latitude of the place"),
        "longitude": ("deg", "longitude of the place, east"),
    },
    "Body": {
        "name": NAME,
        "mass": ("kg", "mass at t = 0, propellant included (not for a fixed body)"),
        "cg": ("m", "centre of gravity at t = 0, stack coordinates, propellant included"),
        "inertia": ("kg m^2", "inertia about the cg at t = 0, stack axes: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] or a 3x3 "
                              "matrix; symmetric, positive definite, within the triangle inequalities"),
        "fixed": ("", "true: the ground (a test stand); it never moves and has no mass, cg or inertia"),
        "geometry": ("", "body-fixed shapes for the clearance pairs (ring, sphere, capsule, tube)"),
        "aero": ("", "optional aerodynamic tables of the body"),
        "propellant": ("", "optional consumable part of the body, burnt by its thrusters with an isp"),
    },
    "Propellant": {
        "mass": ("kg", "propellant mass at t = 0 (less than the body's)"),
        "cg": ("m", "the propellant's cg, fixed in the body, stack coordinates"),
        "inertia": ("kg m^2", "its inertia about its own cg at t = 0; scales with the mass that remains"),
    },
    "Ring": {"name": NAME, "type": ("", "ring: points on a circle (a nozzle exit, a skirt edge)"),
             "center": (POINT, "the circle's centre"), "axis": ("1", "the circle's axis (any length but zero)"),
             "radius": ("m", "the circle's radius"),
             "count": ("1", "points on the circle, 1-4096: point k at angle 2 pi k / count from the first of y, z, x "
                            "not parallel to the axis")},
    "Sphere": {"name": NAME, "type": ("", "sphere (radius 0: a point)"), "center": (POINT, "its centre"),
               "radius": ("m", "its radius")},
    "Capsule": {"name": NAME, "type": ("", "capsule: the points within radius of the segment a-b"),
                "a": (POINT, "one end of the axis segment"), "b": (POINT, "the other end"),
                "radius": ("m", "its radius")},
    "Tube": {"name": NAME, "type": ("", "tube: an open thin-walled cylinder (a skirt, an interstage)"),
             "a": (POINT, "centre of one end"), "b": (POINT, "centre of the other end"),
             "radius": ("m", "the wall's radius; clearance is signed by the side of the wall an item started on")},
    "Aero": {"reference": ("", "reference area, length and moment point"),
             "free": ("", "the body's own coefficients against its flight state"),
             "interaction": ("", "increments due to a nearby body, against its flight state and the relative pose")},
    "Reference": {"area": ("m^2", "reference area S"), "length": ("m", "reference length L"),
                  "moment_point": (POINT, "where the force acts and about which the moments are given")},
    "Table": {
        "axes": ("1", "breakpoints by axis name, strictly increasing (angles in deg, pose offsets in m)"),
        "coefficients": ("1", "coefficient grids by name (CA, CY, CN, Cl, Cm, Cn), nested in the axes' order"),
        "file": ("", "a CSV or Parquet table beside the scenario file, read and inlined when the file is loaded"),
    },
    "InteractionAero": {"relative_to": ("", "the body whose flight state and relative pose the table is against")},
    "Release": {
        "at": ("s", "scheduled separation command"),
        "force_limit": ("N", "releases when the constraint force's magnitude exceeds it"),
        "moment_limit": ("N m", "releases when the constraint moment's magnitude exceeds it"),
        "travel_limit": ("m", "slider, cylindrical: releases when the travel along the axis reaches it"),
        "angle_limit_deg": ("deg", "hinge: releases when the hinge angle reaches it"),
        "on_tension": ("", "releases when its force on B along the joint's x axis turns tensile (a contact that only pushes)"),
    },
    "Free": {"translation": ("", "free translations of a custom joint, joint-frame axes x, y, z"),
             "rotation": ("", "free rotations of a custom joint, joint-frame axes x, y, z")},
    "Misalignment": {"offset": ("m", "B's copy of the joint relative to A's at t = 0, joint frame"),
                     "rotation_deg": ("deg", "B's copy's rotation relative to A's at t = 0, a rotation vector, joint frame")},
    "Joint": {
        "name": NAME, "bodies": TWO_BODIES,
        "location": (POINT, "the joint point, fixed in A and in B"),
        "type": ("", "weld | ball | hinge | slider | cylindrical | universal | custom: what it leaves free"),
        "axis": ("1", "hinge, slider, cylindrical: the free axis; universal: the first axis (fixed in A); "
                      "custom: the joint frame's x"),
        "axis2": ("1", "universal: the second axis (fixed in B); custom: the joint frame's y (made perpendicular)"),
        "free": ("", "custom: the free axes of the joint frame"),
        "release": ("", "when it lets go: the first condition met releases it; no release: never"),
        "misalignment": ("", "B's copy of the joint displaced from A's at t = 0 (a rail's misalignment)"),
    },
    "Curve": {"force": ("N", "force at each breakpoint, linear between them, held beyond the ends")},
    "ForceVsExtension": {"extension": ("m", "breakpoints: the extension along the direction")},
    "ForceVsTime": {"time": ("s", "breakpoints: time since t = 0")},
    "Thrust": {"time": ("s", "breakpoints: time since the thruster's start")},
    "Spring": {
        "name": NAME, "type": ("", "spring: a compression kick-off spring between A and B"), "bodies": TWO_BODIES,
        "attach": (POINT, "A's seat and B's push point, coincident at t = 0"),
        "direction": ("1", "line of action, fixed in A: pushes B along +direction and A along -direction"),
        "preload": ("N", "force at the installed length"),
        "stiffness": ("N/m", "force lost per metre of extension"),
        "stroke": ("m", "extension beyond which the spring no longer touches B"),
        "damping": ("N s/m", "on the extension rate while in contact"),
        "enabled": ENABLED,
    },
    "Pusher": {
        "name": NAME, "type": ("", "pusher: an actuator with a tabulated force (a pneumatic jack)"), "bodies": TWO_BODIES,
        "attach": (POINT, "A's seat and B's push point, coincident at t = 0"),
        "direction": ("1", "line of action, fixed in A"),
        "force_vs_extension": ("", "its force against extension (or force_vs_time)"),
        "force_vs_time": ("", "its force against time (or force_vs_extension)"),
        "stroke": ("m", "extension at which it stops pushing"),
        "enabled": ENABLED,
    },
    "BushingRelease": {
        "at": ("s", "scheduled release"), "force_limit": ("N", "releases when its force's magnitude exceeds it"),
        "moment_limit": ("N m", "releases when its moment's magnitude exceeds it"),
        "on_tension": ("", "releases where its force along its preload turns tensile"),
    },
    "Bushing": {
        "name": NAME, "type": ("", "bushing: a stiff 6-DOF spring-damper holding A and B until its release"),
        "bodies": TWO_BODIES, "location": (POINT, "the bushing's point"),
        "stiffness": ("N/m, N m/rad", "three translational (N/m), then three rotational (N m/rad) stiffnesses, A's axes"),
        "damping": ("N s/m, N m s/rad", "three translational, then three rotational dampings"),
        "preload": ("N, N m", "the load on B at zero deflection, A's stack axes (a separation impulse device)"),
        "release": ("", "when it lets go"),
        "enabled": ENABLED,
    },
    "StartAt": {"at": ("s", "start time")},
    "StartAfter": {"after_release_of": ("", "the joint whose release starts it"),
                   "delay": ("s", "time after that release")},
    "Thruster": {
        "name": NAME, "type": ("", "thruster: thrust on one body (retro or separation motor, tail-off)"),
        "body": ("", "the body it acts on"), "point": (POINT, "its nozzle exit"),
        "direction": ("1", "thrust direction, body-fixed"),
        "thrust": ("", "net thrust against time since its start"),
        "start": ("", "when it starts: at a time, or after a joint's release"),
        "enabled": ENABLED,
        "isp": ("s", "optional specific impulse: it burns thrust / (isp g0) kg/s of its body's propellant"),
    },
    "ClearancePair": {"name": NAME,
                      "between": ("", "two geometry items on different bodies, as body.item")},
    "Criteria": {
        "min_clearance": ("m", "a sample whose clearance_min is below this is a recontact"),
        "joint_force_limit": ("N", "joint (or bushing) name -> force limit; exceeding it is an overload"),
    },
    "Simulation": {
        "t_end": ("s", "end of the simulated time"),
        "dt": ("s", "rk4's fixed step (dopri5 chooses its own)"),
        "integrator": ("", "rk4 (fixed step) or dopri5 (error-controlled Runge-Kutta 5(4))"),
        "rtol": ("1", "dopri5: relative error per step and state component"),
        "atol": ("1", "dopri5: absolute error per step, in each component's SI unit"),
        "baumgarte_eta": ("1/s", "constraint stabilisation rate: g'' + 2 eta g' + eta^2 g = 0 when > 0"),
        "history_every": ("1", "steps between recorded history points"),
    },
    "_Dispersion": {
        "target": ("", "the path of a numeric scalar: list items by name, entries by index "
                       "(bodies.payload.cg[1], forces.spring_1.stiffness, bodies.b.aero.free.scale)"),
        "relative": ("", "true: the parameters are fractions of the nominal value"),
    },
    "Normal": {"distribution": ("", "normal"), "sigma": ("target's", "standard deviation"),
               "mean": ("target's", "mean offset from the nominal"),
               "truncate": ("1", "optional truncation, in sigmas either side")},
    "Uniform": {"distribution": ("", "uniform"), "low": ("target's", "lowest offset"),
                "high": ("target's", "highest offset")},
    "Triangular": {"distribution": ("", "triangular"), "low": ("target's", "lowest offset"),
                   "mode": ("target's", "most likely offset"), "high": ("target's", "highest offset")},
    "Lognormal": {"distribution": ("", "lognormal: the value is nominal x exp(N(mu, sigma)) with relative, "
                                       "nominal + exp(N(mu, sigma)) without"),
                  "mu": ("1", "mean of the underlying normal"), "sigma": ("1", "standard deviation of the underlying normal")},
    "Bernoulli": {"distribution": ("", "bernoulli, on a boolean (enabled, on_tension)"),
                  "p": ("1", "chance of the opposite of the nominal value")},
    "Choice": {"distribution": ("", "choice among values"), "values": ("target's", "the offsets to choose from"),
               "weights": ("1", "optional relative weights, one per value")},
    "Correlation": {"targets": ("", "two dispersion targets"), "rho": ("1", "their correlation, |rho| < 1")},
    "Sampling": {
        "method": ("", "random | lhs (Latin hypercube) | sobol (scrambled Sobol' sequence) | subset (subset simulation)"),
        "samples": ("1", "samples of the campaign (subset: samples per level)"),
        "seed": ("1", "the seed: the same scenario, seed and method give the same rows"),
        "p0": ("1", "subset: the fraction of a level kept as seeds of the next (default 0.1)"),
    },
    "Sensitivity": {"method": ("", "sobol: Saltelli's design, Jansen's estimators"),
                    "samples": ("1", "base rows of the design: samples x (dispersions + 2) simulations")},
}

EXAMPLES: dict[str, dict[str, Any]] = {
    "Body": {"name": "payload", "mass": 1000.0, "cg": [2.5, 0.0, 0.0], "inertia": [500.0, 800.0, 800.0, 0.0, 0.0, 0.0],
             "geometry": [{"name": "nozzle", "type": "ring", "center": [2.0, 0, 0], "axis": [1, 0, 0],
                           "radius": 0.6, "count": 16}]},
    "Joint": {"name": "interface_ring", "bodies": ["upper_stage", "payload"], "location": [1.5, 0, 0],
              "type": "weld", "release": {"at": 0.05}},
    "Spring": {"name": "spring_1", "type": "spring", "bodies": ["upper_stage", "payload"], "attach": [1.5, 1.0, 0],
               "direction": [1, 0, 0], "preload": 5000.0, "stiffness": 5.0e4, "stroke": 0.1},
    "Pusher": {"name": "pusher", "type": "pusher", "bodies": ["interstage", "vehicle"], "attach": [0.5, 0, 0],
               "direction": [1, 0, 0], "force_vs_extension": {"extension": [0, 0.1, 0.3], "force": [8.0e4, 7.0e4, 6.0e4]},
               "stroke": 0.3},
    "Bushing": {"name": "bolts", "type": "bushing", "bodies": ["upper_stage", "payload"], "location": [1.5, 0, 0],
                "stiffness": [1e8, 1e8, 1e8, 1e7, 1e7, 1e7], "damping": [1e4, 1e4, 1e4, 1e3, 1e3, 1e3],
                "release": {"at": 0.05}},
    "Thruster": {"name": "retro_1", "type": "thruster", "body": "upper_stage", "point": [0.5, 0.8, 0],
                 "direction": [-1, 0, 0], "thrust": {"time": [0, 0.05, 0.6, 0.7], "force": [0, 2.0e4, 2.0e4, 0]},
                 "start": {"after_release_of": "interface_ring", "delay": 0.01}},
    "ClearancePair": {"name": "nozzle_vs_skirt", "between": ["payload.nozzle", "upper_stage.skirt"]},
    "Simulation": {"t_end": 2.0, "dt": 1.0e-3, "integrator": "rk4", "history_every": 10},
    "Normal": {"target": "forces.spring_1.stiffness", "distribution": "normal", "sigma": 0.05, "relative": True},
    "Uniform": {"target": "bodies.payload.cg[1]", "distribution": "uniform", "low": -0.01, "high": 0.01},
    "Bernoulli": {"target": "forces.spring_1.enabled", "distribution": "bernoulli", "p": 0.001},
    "Sampling": {"method": "lhs", "samples": 1000, "seed": 1},
    "Aero": {"reference": {"area": 1.2, "length": 1.2, "moment_point": [1.0, 0, 0]},
             "free": {"axes": {"mach": [5.0, 7.0], "alpha_deg": [-4.0, 4.0]},
                      "coefficients": {"CA": [[0.3, 0.3], [0.28, 0.28]], "CN": [[-0.2, 0.2], [-0.18, 0.18]]}}},
}


def describe(schema: dict[str, Any], cls: type) -> None:
    """pydantic's ``json_schema_extra`` hook: each property's ``description`` and ``unit``, the
    model's docstring as its description, and its example."""
    known: dict[str, tuple[str, str]] = {}
    for base in reversed(cls.__mro__):
        known.update(FIELDS.get(base.__name__, {}))
    for name, prop in schema.get("properties", {}).items():
        if name in known:
            unit, text = known[name]
            prop["description"] = text
            if unit:
                prop["unit"] = unit
    if cls.__name__ in EXAMPLES:
        schema["examples"] = [EXAMPLES[cls.__name__]]
