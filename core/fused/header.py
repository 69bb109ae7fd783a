"""The kernel's header, generated from declarations (as MuJoCo derives ``jnt_qposadr`` from the model).

Every element declares what it keeps in the kernel's buffers (``core.fused.layout``): per-sample
parameter fields (``p``, with their shapes and units), topology ints (``s``), scratch (``w``),
mode (``m``), aux (``a``) and event columns (``e``), plus counts (``n``). A declaration returns
the header slots of its fields: ``st[slot]`` holds the field's address (or the count) in a run.

Slots are numbered by the owner's place in ``OWNERS`` and the declaration's order inside its
module, never by import order: the compiled kernel bakes the slots in, and its cache must find
the same numbers in every process.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

# owners of header slots, in slot order; an element adds its name here
OWNERS = ("bodies", "run", "gravity", "springs", "pushers", "joints", "bushings", "thrusters", "aero",
          "clearance", "power", "solve", "propellant")
PER_OWNER = 40
N_ST = PER_OWNER * len(OWNERS)
KINDS = ("n", "p", "s", "w", "m", "a", "e")


@dataclass(frozen=True)
class Dims:
    """A model's sizes, the letters of the shapes in declarations: bodies ``N``, springs ``S``,
    pushers ``P``, joints ``L``, bushings ``U``, thrusters ``T``, aero bodies ``A``, pusher and
    thruster table lengths ``K``, ``KT``, clearance rows ``R``, clearance pairs ``C``, the most
    axes of an aero table ``X`` and the aero table block's length ``TAB``."""

    N: int
    S: int
    P: int
    L: int
    U: int
    T: int
    A: int
    K: int
    KT: int
    R: int
    C: int
    X: int
    TAB: int

    def shape(self, spec: tuple[str | int, ...]) -> tuple[int, ...]:
        """A declared shape, its letters replaced by these sizes: ``("S", 3)`` -> ``(S, 3)``."""
        return tuple(getattr(self, d) if isinstance(d, str) else d for d in spec)


Size = Callable[[Dims], int]


def _none(d: Dims) -> int:
    return 0


@dataclass(frozen=True)
class Slot:
    """One declared field. ``key`` names it: the params key of a ``p`` field, the ``Model``
    attribute of an ``s`` field, a label otherwise. ``shape`` is a ``p`` field's shape after the
    batch axis; ``size`` the length of a ``w``/``m``/``a`` block or an event group (or a count's
    value); ``get`` computes a count (``(model, dims) -> int``), a derived ``p`` field
    (``(model, params, dims) -> (B, ...)``) or an ``s`` field (``(model, dims, address) -> ints``,
    ``address`` where its ints will start in ``st``); ``optional`` ``p`` fields read zeros when absent."""

    index: int
    owner: str
    kind: str
    key: str
    shape: tuple[str | int, ...] = ()
    unit: str = ""
    size: Size = _none
    get: Callable[..., Any] | None = None
    optional: bool = False
    kink: bool = False


REGISTRY: dict[int, Slot] = {}
_used: dict[str, int] = {}


def _declare(owner: str, kind: str, key: str, **fields: Any) -> int:
    if owner not in OWNERS:
        raise ValueError(f"header owner {owner!r} is not in OWNERS {OWNERS}")
    if kind not in KINDS:
        raise ValueError(f"header kind {kind!r} is not one of {KINDS}")
    for slot in REGISTRY.values():
        if slot.owner == owner and slot.kind == kind and slot.key == key:
            return slot.index       # a module imported twice (reload) declares the same slots
    n = _used.get(owner, 0)
    if n == PER_OWNER:
        raise ValueError(f"header owner {owner!r} declares more than {PER_OWNER} slots")
    _used[owner] = n + 1
    index = PER_OWNER * OWNERS.index(owner) + n
    REGISTRY[index] = Slot(index, owner, kind, key, **fields)
    return index


def count(owner: str, key: str, get: Callable[[Any, Dims], int]) -> int:
    """A count or setting of the model, ``st[slot] = get(model, dims)``."""
    return _declare(owner, "n", key, get=get)


def param(owner: str, key: str, shape: tuple[str | int, ...], unit: str, optional: bool = False,
          get: Callable[..., Any] | None = None) -> int:
    """A per-sample field ``params[key] (B, *shape)`` (or ``get(model, params, dims)``)."""
    return _declare(owner, "p", key, shape=shape, unit=unit, optional=optional, get=get)


def topology(owner: str, key: str, get: Callable[..., Any] | None = None) -> int:
    """Ints shared by every sample: ``getattr(model, key)`` or ``get(model, dims, address)``, raveled."""
    return _declare(owner, "s", key, get=get)


def block(owner: str, kind: str, key: str, size: Size) -> int:
    """A block of ``size(dims)`` floats of the work (``w``), mode (``m``) or aux (``a``) buffer."""
    if kind not in ("w", "m", "a"):
        raise ValueError(f"block kind {kind!r} is not w, m or a")
    return _declare(owner, kind, key, size=size)


def events(owner: str, key: str, size: Size, kink: bool = False) -> int:
    """A group of ``size(dims)`` event columns (``core.events``); kink columns fire on a sign
    change, mode columns when they turn strictly negative."""
    return _declare(owner, "e", key, size=size, kink=kink)


def slots(kind: str) -> list[Slot]:
    """The declared slots of one kind, in slot order."""
    return [REGISTRY[i] for i in sorted(REGISTRY) if REGISTRY[i].kind == kind]


def total(kind: str, dims: Dims) -> int:
    """The length of the ``w``, ``m`` or ``a`` buffer, or the number of event columns."""
    return sum(s.size(dims) for s in slots(kind))


def event_groups(dims: Dims) -> tuple[dict[str, slice], np.ndarray]:
    """Every event group's columns, by key, and the kink mask ``(E,)`` of the event array."""
    groups, kink, start = {}, [], 0
    for s in slots("e"):
        n = s.size(dims)
        groups[s.key] = slice(start, start + n)
        kink += [s.kink] * n
        start += n
    return groups, np.asarray(kink, bool)


def check(params: dict, dims: Dims) -> None:
    """Every declared parameter field present with its declared shape, else a ValueError that
    names it (the engine's entry check: ``Params`` is typed by these declarations)."""
    batch = None
    for s in slots("p"):
        if s.get is not None:
            continue
        if s.key not in params:
            if s.optional:
                continue
            raise ValueError(f"params[{s.key!r}] is missing: the model declares it ({s.owner}, {s.unit})")
        shape = np.shape(params[s.key])
        batch = shape[0] if batch is None and shape else batch
        want = (batch,) + dims.shape(s.shape)
        if shape != want:
            raise ValueError(f"params[{s.key!r}] has shape {shape}, the model declares {want} "
                             f"(B, {', '.join(map(str, s.shape))}) in {s.unit}")
