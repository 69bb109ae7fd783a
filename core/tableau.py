"""Butcher tableaux, written once for both engines (as scipy's ``rk.py`` keeps RK23 and RK45 as
constants behind one stepper).

``A`` is square and strictly lower-triangular so that numba reads it as a uniform tuple; a zero
coefficient of ``a`` is skipped by both steppers, so RK4's tableau costs three stage updates.

An embedded pair (``DOPRI5``) adds ``e``, the error weights of the s stages and of the derivative
at the step's end (its first-same-as-last stage, the next step's k1), and ``dense``, the weights of
its continuous extension: ``y(t0 + theta h) = y0 + h sum_j K_j sum_k dense[j][k] theta^(k+1)``.
The coefficients are scipy's ``RK45`` (Dormand and Prince 1980; the dense output of Shampine 1986).
"""

from __future__ import annotations

from typing import NamedTuple


class Tableau(NamedTuple):
    c: tuple[float, ...]                 # (s,) stage times as fractions of the step
    a: tuple[tuple[float, ...], ...]     # (s, s) stage weights, strictly lower-triangular
    b: tuple[float, ...]                 # (s,) weights of the step's end
    order: int
    e: tuple[float, ...] = ()            # (s + 1,) error weights, the last on the end derivative
    dense: tuple[tuple[float, ...], ...] = ()   # (s + 1, 4) continuous extension


RK4 = Tableau(
    c=(0.0, 0.5, 0.5, 1.0),
    a=((0.0, 0.0, 0.0, 0.0),
       (0.5, 0.0, 0.0, 0.0),
       (0.0, 0.5, 0.0, 0.0),
       (0.0, 0.0, 1.0, 0.0)),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    order=4,
)


DOPRI5 = Tableau(
    c=(0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0),
    a=((0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
       (1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0),
       (3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0),
       (44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0),
       (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0),
       (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0)),
    b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
    order=5,
    e=(-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40),
    dense=((1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432),
           (0.0, 0.0, 0.0, 0.0),
           (0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799),
           (0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072),
           (0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632),
           (0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844),
           (0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423)),
)

TABLEAUX = {"rk4": RK4, "dopri5": DOPRI5}

# the step-size controller of Hairer, Norsett and Wanner (II.4), with scipy's RK45 constants
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0

# SPEC 16 bounds a scenario's work by t_end / dt steps before it is queued; dopri5's steps are not
# dt, so a sample may try at most this many (accepted or rejected) before it fails: the bound
# then holds within this factor (the kick-off at rtol 1e-10 took 1.5 t_end / dt)
ATTEMPTS_PER_DT, ATTEMPTS_FLOOR = 10, 1000


def max_attempts(t_end: float, dt: float) -> int:
    """The steps, accepted or rejected, a dopri5 sample may try."""
    return int(ATTEMPTS_PER_DT * t_end / dt) + ATTEMPTS_FLOOR
