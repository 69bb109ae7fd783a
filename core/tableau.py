"""Butcher tableaux, written once for both engines (as scipy's ``rk.py`` keeps RK23 and RK45 as
constants behind one stepper).

``A`` is square and strictly lower-triangular so that numba reads it as a uniform tuple; a zero
coefficient of ``a`` is skipped by both steppers, so RK4's tableau costs three stage updates.
"""

from __future__ import annotations

from typing import NamedTuple


class Tableau(NamedTuple):
    c: tuple[float, ...]                 # (s,) stage times as fractions of the step
    a: tuple[tuple[float, ...], ...]     # (s, s) stage weights, strictly lower-triangular
    b: tuple[float, ...]                 # (s,) weights of the step's end
    order: int


RK4 = Tableau(
    c=(0.0, 0.5, 0.5, 1.0),
    a=((0.0, 0.0, 0.0, 0.0),
       (0.5, 0.0, 0.0, 0.0),
       (0.0, 0.5, 0.0, 0.0),
       (0.0, 0.0, 1.0, 0.0)),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    order=4,
)
