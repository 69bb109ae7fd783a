"""The scenario document (SPEC sections 2-7) as pydantic models.

Field-level rules (types, finiteness, signs, shapes) live on the models; rules that need the
whole document (names resolve, no duplicates, step limits) live in ``scenario.validation``.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, ClassVar, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from scenario.descriptions import describe

NAME = r"^[A-Za-z0-9_.-]{1,64}$"


class Strict(BaseModel):
    # strict: a boolean or a string where a number is expected is refused (SPEC 16), in JSON and YAML alike;
    # the fields' meanings and units are written into the JSON Schema from scenario.descriptions
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True, json_schema_extra=describe)


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(pattern=NAME)]
# a scenario's name is also the folder of its outputs: not "." or "..", nothing but dots
FolderName = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]*[A-Za-z0-9_-][A-Za-z0-9_.-]*$", min_length=1, max_length=64)]
MAX_DESCRIPTION_BYTES = 64 * 1024
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


def numbers_only(v: object) -> bool:
    """True when ``v`` is a number or nested lists of numbers only: no booleans, no strings
    (numpy would read ``True`` as 1 and ``"5"`` as 5; SPEC 16 refuses both)."""
    if isinstance(v, list):
        return all(numbers_only(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _integral(v: object) -> object:
    """A count written as a float with no fraction (JSON's ``1e5``) is that integer; anything
    else goes on to the strict integer check (which refuses booleans, strings and fractions)."""
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return v


Count = Annotated[int, BeforeValidator(_integral)]


def _nonzero(v: list[float] | None) -> list[float] | None:
    if v is not None and float(np.linalg.norm(v)) == 0.0:
        raise ValueError("must have a non-zero length")
    return v


Axis = Annotated[Vec3, AfterValidator(_nonzero)]     # a direction: three numbers, not all zero


# -- stack and environment -----------------------------------------------------------------

class Quaternion(Strict):
    quaternion: Annotated[list[float], Field(min_length=4, max_length=4)]

    @field_validator("quaternion")
    @classmethod
    def _unit(cls, v: list[float]) -> list[float]:
        if float(np.linalg.norm(v)) == 0.0:
            raise ValueError("must have a non-zero length")
        return v


class Euler321(Strict):
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0


Attitude = Quaternion | Euler321


class Stack(Strict):
    position: Vec3 = [0.0, 0.0, 0.0]
    velocity: Vec3 = [0.0, 0.0, 0.0]
    attitude: Attitude = Quaternion(quaternion=[1.0, 0.0, 0.0, 0.0])
    angular_velocity: Vec3 = [0.0, 0.0, 0.0]


class GravityNone(Strict):
    model: Literal["none"]


class GravityUniform(Strict):
    model: Literal["uniform"]
    vector: Vec3


class GravityPointMass(Strict):
    model: Literal["point_mass"]
    mu: Positive


class GravityJ2(Strict):
    model: Literal["j2"]
    mu: Positive
    j2: float
    radius: Positive


Gravity = Annotated[GravityNone | GravityUniform | GravityPointMass | GravityJ2,
                    Field(discriminator="model")]


class AtmosphereNone(Strict):
    model: Literal["none"]


class AtmosphereUS1976(Strict):
    model: Literal["us1976"]


class AtmosphereConstant(Strict):
    model: Literal["constant"]
    density: NonNegative
    speed_of_sound: Positive


def _iso_date(v):
    """A UTC instant as ISO 8601 text (YAML reads an unquoted timestamp as a datetime)."""
    if isinstance(v, datetime):
        v = v.isoformat()
    if isinstance(v, str):
        try:
            datetime.fromisoformat(v)
        except ValueError:
            raise ValueError(f"{v!r} is not an ISO 8601 date and time (e.g. 2026-03-20T12:00:00)") from None
    return v


class AtmosphereNRLMSISE00(Strict):
    """NRLMSISE-00 through pymsis (``version=0``), tabulated at compile time against altitude at
    the given place and instant: the solar and geomagnetic indices are the user's, nothing is
    downloaded."""

    model: Literal["nrlmsise00"]
    f107: NonNegative                  # sfu, daily F10.7 of the previous day
    f107a: NonNegative                 # sfu, 81-day average centred on the date
    ap: NonNegative                    # daily geomagnetic Ap
    date: Annotated[str, BeforeValidator(_iso_date)]      # UTC
    latitude: Annotated[float, Field(ge=-90, le=90)] = 0.0    # deg, geodetic
    longitude: Annotated[float, Field(ge=-180, le=360)] = 0.0  # deg east


Atmosphere = Annotated[AtmosphereNone | AtmosphereUS1976 | AtmosphereConstant | AtmosphereNRLMSISE00,
                       Field(discriminator="model")]


class Environment(Strict):
    gravity: Gravity = GravityNone(model="none")
    atmosphere: Atmosphere = AtmosphereNone(model="none")
    origin_altitude: float = 0.0


# -- bodies ------------------------------------------------------------------------------

class Ring(Strict):
    name: Name
    type: Literal["ring"]
    center: Vec3
    axis: Axis
    radius: Positive
    count: Annotated[Count, Field(ge=1, le=4096)]


class Sphere(Strict):
    name: Name
    type: Literal["sphere"]
    center: Vec3
    radius: NonNegative


class Capsule(Strict):
    name: Name
    type: Literal["capsule"]
    a: Vec3
    b: Vec3
    radius: NonNegative


class Tube(Strict):
    name: Name
    type: Literal["tube"]
    a: Vec3
    b: Vec3
    radius: Positive

    @model_validator(mode="after")
    def _length(self) -> Tube:
        if np.allclose(self.a, self.b, rtol=0.0, atol=0.0):
            raise ValueError("b: a tube needs a != b")
        return self


Geometry = Annotated[Ring | Sphere | Capsule | Tube, Field(discriminator="type")]


class Reference(Strict):
    area: Positive
    length: Positive
    moment_point: Vec3


AERO_COEFFICIENTS = ("CA", "CY", "CN", "Cl", "Cm", "Cn")
FLIGHT_AXES = ("mach", "alpha_deg", "beta_deg")
POSE_AXES = ("dx", "dy", "dz", "dphi_deg", "dtheta_deg", "dpsi_deg")


class Table(Strict):
    """A coefficient grid: ``axes`` name -> breakpoints, ``coefficients`` name -> nested lists in
    axes order. ``file`` (CSV or Parquet, relative to the scenario file) is read and inlined when a
    scenario is loaded from disk (``service.tables``); a document must arrive with it inlined."""

    allowed_axes: ClassVar[tuple[str, ...]] = FLIGHT_AXES
    axes: dict[str, list[float]] | None = None
    coefficients: dict[str, list] | None = None
    file: str | None = None

    @model_validator(mode="after")
    def _grid(self) -> Table:
        if self.file is not None:
            raise ValueError("file: table files are read when a scenario is loaded from disk; "
                             "send the table inline (axes and coefficients)")
        if not self.axes or self.coefficients is None:
            raise ValueError("axes: a table needs axes and coefficients (or a file)")
        shape = []
        for name, x in self.axes.items():
            if name not in self.allowed_axes:
                raise ValueError(f"axes.{name}: unknown axis (allowed: {', '.join(self.allowed_axes)})")
            if len(x) < 1 or np.any(np.diff(x) <= 0):
                raise ValueError(f"axes.{name}: must be non-empty and strictly increasing")
            shape.append(len(x))
        for name, values in self.coefficients.items():
            if name not in AERO_COEFFICIENTS:
                raise ValueError(f"coefficients.{name}: unknown coefficient (allowed: {', '.join(AERO_COEFFICIENTS)})")
            try:
                if not numbers_only(values):
                    raise TypeError
                arr = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"coefficients.{name}: must be a complete grid of numbers") from None
            if arr.shape != tuple(shape):
                raise ValueError(f"coefficients.{name}: shape {arr.shape} does not match the axes {tuple(shape)}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"coefficients.{name}: values must be finite")
        return self


class FreeAero(Table):
    pass


class InteractionAero(Table):
    allowed_axes: ClassVar[tuple[str, ...]] = FLIGHT_AXES + POSE_AXES
    relative_to: Name


class Aero(Strict):
    reference: Reference
    free: FreeAero | None = None
    interaction: InteractionAero | None = None


def inertia_matrix(v: list) -> np.ndarray:
    """The 3x3 tensor of an inertia given as 6 entries or as a 3x3 matrix."""
    if not numbers_only(v):
        raise ValueError("entries must be numbers (not booleans or strings)")
    if len(v) == 6 and all(isinstance(x, (int, float)) for x in v):
        ixx, iyy, izz, ixy, ixz, iyz = (float(x) for x in v)
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    m = np.asarray(v, dtype=float)
    if m.shape != (3, 3):
        raise ValueError("must be [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] or a 3x3 matrix")
    return m


def check_inertia(m: np.ndarray) -> None:
    """Raise ValueError unless ``m`` is symmetric positive definite within the triangle rule."""
    if not np.all(np.isfinite(m)):
        raise ValueError("must be finite")
    if not np.allclose(m, m.T, rtol=1e-9, atol=1e-12 * np.abs(m).max()):
        raise ValueError("must be symmetric")
    ev = np.linalg.eigvalsh(m)
    if ev.min() <= 0.0:
        raise ValueError(f"must be positive definite (principal moments {ev.tolist()})")
    i1, i2, i3 = ev
    if i3 > (i1 + i2) * (1.0 + 1e-9):
        raise ValueError(f"breaks the triangle inequality (principal moments {ev.tolist()})")


def _valid_inertia(v: list) -> list:
    try:
        m = inertia_matrix(v)
    except (TypeError, ValueError) as exc:
        raise ValueError(str(exc) if isinstance(exc, ValueError) else
                         "must be [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] or a 3x3 matrix") from None
    check_inertia(m)
    return v


Inertia = Annotated[list, AfterValidator(_valid_inertia)]


class Propellant(Strict):
    """The consumable part of a body (SPEC 11): its mass, its cg fixed in the body, its inertia
    about that cg at t = 0 (scaled by its remaining mass)."""

    mass: Positive
    cg: Vec3
    inertia: Inertia


class Body(Strict):
    name: Name
    mass: Positive | None = None         # required unless fixed (scenario.validation says so by field)
    cg: Vec3 | None = None
    inertia: Inertia | None = None
    fixed: bool = False                  # SPEC 12: the ground, the inertial frame; no mass, cg or inertia
    geometry: list[Geometry] = []
    aero: Aero | None = None
    propellant: Propellant | None = None


# -- joints --------------------------------------------------------------------------------

class Release(Strict):
    at: float | None = None
    force_limit: Positive | None = None
    moment_limit: Positive | None = None
    travel_limit: Positive | None = None
    angle_limit_deg: Positive | None = None
    on_tension: bool = False     # SPEC 12: opens when its force on B along joint x turns tensile


class Free(Strict):
    translation: list[Literal["x", "y", "z"]] = []
    rotation: list[Literal["x", "y", "z"]] = []


class Misalignment(Strict):
    """B's copy of the joint relative to A's at t = 0, in the joint frame (core.misalignment)."""

    offset: Vec3 = [0.0, 0.0, 0.0]          # m
    rotation_deg: Vec3 = [0.0, 0.0, 0.0]    # deg, a rotation vector


class Joint(Strict):
    name: Name
    bodies: Annotated[list[Name], Field(min_length=2, max_length=2)]
    location: Vec3
    type: Literal["weld", "ball", "hinge", "slider", "cylindrical", "universal", "custom"]
    axis: Axis | None = None
    axis2: Axis | None = None
    free: Free | None = None
    release: Release | None = None
    misalignment: Misalignment | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Joint:
        needs_axis = {"hinge", "slider", "cylindrical", "universal"}
        if self.type in needs_axis and self.axis is None:
            raise ValueError(f"axis: required for a {self.type} joint")
        if self.type == "universal" and self.axis2 is None:
            raise ValueError("axis2: required for a universal joint")
        if self.axis is not None and self.axis2 is not None:
            a, b = np.asarray(self.axis), np.asarray(self.axis2)
            if np.linalg.norm(np.cross(a, b)) <= 1e-9 * np.linalg.norm(a) * np.linalg.norm(b):
                raise ValueError("axis2: must not be parallel to axis")
        if self.free is not None and self.type != "custom":
            raise ValueError("free: only for a custom joint")
        if self.type == "custom" and self.free is None:
            raise ValueError("free: required for a custom joint")
        if self.release is not None:
            if self.release.travel_limit is not None and not self.free_translation():
                raise ValueError("release.travel_limit: only for joints with a free translation"
                                 " (slider, cylindrical, custom)")
            if self.release.angle_limit_deg is not None and self.type != "hinge":
                raise ValueError("release.angle_limit_deg: only for hinge joints")
        if self.bodies[0] == self.bodies[1]:
            raise ValueError("bodies: a joint needs two different bodies")
        return self

    def free_translation(self) -> bool:
        return self.type in ("slider", "cylindrical") or (self.type == "custom" and bool(self.free.translation))

    def travel_axis(self) -> int:
        """The joint-frame axis of ``joint_travel``: x, or a custom joint's first free translation."""
        return "xyz".index(self.free.translation[0]) if self.type == "custom" and self.free.translation else 0


# -- force elements --------------------------------------------------------------------------

class Curve(Strict):
    """A force table against one breakpoint field (``breakpoints`` names it)."""

    breakpoints: ClassVar[str]
    pushes_only: ClassVar[bool] = False
    force: list[float]

    @model_validator(mode="after")
    def _table(self) -> Curve:
        x, name = getattr(self, self.breakpoints), self.breakpoints
        if len(x) < 1 or len(x) != len(self.force):
            raise ValueError(f"{name} and force must have the same, non-zero length")
        if np.any(np.diff(x) <= 0):
            raise ValueError(f"{name}: must be strictly increasing")
        if self.pushes_only and min(self.force) < 0:
            raise ValueError("force: a pusher only pushes (force >= 0)")
        return self


class ForceVsExtension(Curve):
    breakpoints: ClassVar[str] = "extension"
    pushes_only: ClassVar[bool] = True
    extension: list[float]


class ForceVsTime(Curve):
    breakpoints: ClassVar[str] = "time"
    pushes_only: ClassVar[bool] = True
    time: list[float]


class Thrust(Curve):
    breakpoints: ClassVar[str] = "time"
    time: list[float]


class Spring(Strict):
    name: Name
    type: Literal["spring"]
    bodies: Annotated[list[Name], Field(min_length=2, max_length=2)]
    attach: Vec3
    direction: Axis
    preload: NonNegative
    stiffness: NonNegative
    stroke: Positive
    damping: NonNegative = 0.0
    enabled: bool = True


class Pusher(Strict):
    name: Name
    type: Literal["pusher"]
    bodies: Annotated[list[Name], Field(min_length=2, max_length=2)]
    attach: Vec3
    direction: Axis
    force_vs_extension: ForceVsExtension | None = None
    force_vs_time: ForceVsTime | None = None
    stroke: Positive
    enabled: bool = True

    @model_validator(mode="after")
    def _one_table(self) -> Pusher:
        if (self.force_vs_extension is None) == (self.force_vs_time is None):
            raise ValueError("force_vs_extension: give exactly one of force_vs_extension, force_vs_time")
        return self


class BushingRelease(Strict):
    at: float | None = None
    force_limit: Positive | None = None
    moment_limit: Positive | None = None
    on_tension: bool = False     # a preloaded bushing lets go where its force along its preload turns tensile


Six = Annotated[list[NonNegative], Field(min_length=6, max_length=6)]


class Bushing(Strict):
    name: Name
    type: Literal["bushing"]
    bodies: Annotated[list[Name], Field(min_length=2, max_length=2)]
    location: Vec3
    stiffness: Six
    damping: Six = [0.0] * 6
    # N, N m: the load on B at zero deflection, A's stack axes (a separation impulse device)
    preload: Annotated[list[float], Field(min_length=6, max_length=6)] = [0.0] * 6
    release: BushingRelease | None = None
    enabled: bool = True


class StartAt(Strict):
    at: float


class StartAfter(Strict):
    after_release_of: Name
    delay: NonNegative = 0.0


class Thruster(Strict):
    name: Name
    type: Literal["thruster"]
    body: Name
    point: Vec3
    direction: Axis
    thrust: Thrust
    start: StartAt | StartAfter = StartAt(at=0.0)
    enabled: bool = True
    isp: Positive | None = None      # s: burns thrust / (isp g0) of its body's propellant (SPEC 11)


Force = Annotated[Spring | Pusher | Bushing | Thruster, Field(discriminator="type")]


# -- clearance, criteria, simulation ---------------------------------------------------------

class ClearancePair(Strict):
    name: Name
    between: Annotated[list[str], Field(min_length=2, max_length=2)]


class Criteria(Strict):
    min_clearance: float = 0.0
    joint_force_limit: dict[str, Positive] = {}


class Simulation(Strict):
    t_end: Positive
    dt: Positive
    integrator: Literal["rk4", "dopri5"] = "rk4"
    # dopri5 (SPEC 14): local error within rtol |y| + atol per component; below 1e-13 the error
    # estimate is rounding and the step would shrink without end
    rtol: Annotated[float, Field(ge=1e-13, le=0.1)] = 1e-8
    atol: Positive = 1e-9
    baumgarte_eta: NonNegative = 0.0
    history_every: Annotated[Count, Field(ge=1)] = 10


# -- dispersions and sampling (SPEC 7) -------------------------------------------------------

class _Dispersion(Strict):
    target: str
    relative: bool = False


class Normal(_Dispersion):
    distribution: Literal["normal"]
    sigma: NonNegative
    mean: float = 0.0
    truncate: Positive | None = None


class Uniform(_Dispersion):
    distribution: Literal["uniform"]
    low: float
    high: float

    @model_validator(mode="after")
    def _order(self) -> Uniform:
        if not self.low < self.high:
            raise ValueError("high: must be greater than low")
        return self


class Triangular(_Dispersion):
    distribution: Literal["triangular"]
    low: float
    mode: float
    high: float

    @model_validator(mode="after")
    def _order(self) -> Triangular:
        if not (self.low <= self.mode <= self.high and self.low < self.high):
            raise ValueError("mode: needs low <= mode <= high and low < high")
        return self


class Lognormal(_Dispersion):
    distribution: Literal["lognormal"]
    mu: float = 0.0
    sigma: Positive


class Bernoulli(_Dispersion):
    distribution: Literal["bernoulli"]
    p: Annotated[float, Field(ge=0, le=1)]


class Choice(_Dispersion):
    distribution: Literal["choice"]
    values: Annotated[list[float], Field(min_length=1)]
    weights: list[NonNegative] | None = None

    @model_validator(mode="after")
    def _weights(self) -> Choice:
        if self.weights is not None and (len(self.weights) != len(self.values) or sum(self.weights) <= 0):
            raise ValueError("weights: one non-negative weight per value, not all zero")
        return self


Dispersion = Annotated[Normal | Uniform | Triangular | Lognormal | Bernoulli | Choice,
                       Field(discriminator="distribution")]


class Correlation(Strict):
    targets: Annotated[list[str], Field(min_length=2, max_length=2)]
    rho: float

    @field_validator("rho")
    @classmethod
    def _rho(cls, v: float) -> float:
        if not -1.0 < v < 1.0:
            raise ValueError("|rho| must be < 1")
        return v


class Sampling(Strict):
    method: Literal["random", "lhs", "sobol", "subset"] = "random"
    samples: Annotated[Count, Field(ge=1)] = 1000       # subset: samples per level
    seed: Annotated[Count, Field(ge=0)] = 0
    # subset: the fraction of a level kept as seeds (default 0.1; absent for the other methods, so
    # their documents, hashes and chunk folders are what they were)
    p0: Annotated[float, Field(gt=0.0, lt=1.0)] | None = None

    @property
    def seed_fraction(self) -> float:
        return 0.1 if self.p0 is None else self.p0


class Sensitivity(Strict):
    """Variance-based (Sobol') indices from Saltelli's design of ``samples`` base rows."""

    method: Literal["sobol"] = "sobol"
    samples: Annotated[Count, Field(ge=2)] = 1024


class Scenario(Strict):
    name: FolderName
    description: str = ""

    @field_validator("description")
    @classmethod
    def _description(cls, v: str) -> str:
        if len(v.encode()) > MAX_DESCRIPTION_BYTES:
            raise ValueError(f"at most {MAX_DESCRIPTION_BYTES} bytes (it is copied into every output file)")
        return v
    stack: Stack = Stack()
    environment: Environment = Environment()
    bodies: Annotated[list[Body], Field(min_length=1)]
    joints: list[Joint] = []
    forces: list[Force] = []
    clearance: list[ClearancePair] = []
    criteria: Criteria = Criteria()
    simulation: Simulation
    dispersions: list[Dispersion] = []
    correlations: list[Correlation] = []
    sampling: Sampling = Sampling()
    sensitivity: Sensitivity | None = None
