"""The 1976 US Standard Atmosphere (0 to 86 km geometric), a constant atmosphere and a tabulated
one (NRLMSISE-00, tabulated by ``scenario.compile_aero``), vectorised.

Geometric altitude ``z`` is converted to geopotential ``H = r0 z / (r0 + z)`` (r0 = 6356.766 km);
temperature is piecewise linear in H over the seven layers of the standard, pressure follows the
hydrostatic law layer by layer. Below 0 m the first layer is extended; above 84.852 km
geopotential (86 km geometric) the last layer is extended isothermally.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

R0 = 6_356_766.0          # m, the standard's effective Earth radius for geopotential altitude
G0 = 9.80665              # m/s^2
R_AIR = 8.31432 / 0.0289644   # J/(kg K), R* / M0 of the standard
GAMMA = 1.4

# layer bases: geopotential altitude (m), temperature (K), lapse rate (K/m)
_H = np.array([0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0])
_L = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3, 0.0])
_T = np.concatenate(([288.15], 288.15 + np.cumsum(_L[:-1] * np.diff(_H))))


def _base_pressures() -> np.ndarray:
    p = [101_325.0]
    for i in range(len(_H) - 1):
        p.append(_pressure_in_layer(p[-1], _T[i], _L[i], _H[i + 1] - _H[i]))
    return np.array(p)


def _pressure_in_layer(p_b, T_b, L, dH):
    L = np.asarray(L, float)
    safe = np.where(L == 0.0, 1.0, L)
    power = p_b * (T_b / (T_b + safe * dH)) ** (G0 / (R_AIR * safe))
    return np.where(L == 0.0, p_b * np.exp(-G0 * dH / (R_AIR * T_b)), power)


_P = _base_pressures()


def us1976(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Temperature (K), pressure (Pa), density (kg/m^3) and speed of sound (m/s) at geometric ``z (...)``."""
    z = np.asarray(z, float)
    H = R0 * z / (R0 + z)
    k = np.clip(np.searchsorted(_H, H, side="right") - 1, 0, len(_H) - 1)
    dH = H - _H[k]
    T = _T[k] + _L[k] * dH
    p = _pressure_in_layer(_P[k], _T[k], _L[k], dH)
    rho = p / (R_AIR * T)
    return T, p, rho, np.sqrt(GAMMA * R_AIR * T)


@dataclass(frozen=True)
class Tabulated:
    """Density and speed of sound against geometric altitude on the uniform grid
    ``z_i = i * step`` (m), ``i = 0 .. G - 1``: ``log_density (G,)`` (ln kg/m^3) and ``sound (G,)``
    (m/s). Between nodes the log of density and the speed of sound are linear (density falls
    exponentially, a factor e in 6-60 km: on a 250 m grid this is within 1e-4 of the model);
    outside the grid the end values hold."""

    step: int
    log_density: np.ndarray
    sound: np.ndarray


def tabulated(z: np.ndarray, table: Tabulated) -> tuple[np.ndarray, np.ndarray]:
    """Density (kg/m^3) and speed of sound (m/s) at geometric ``z (...)`` from ``table``."""
    x = np.clip(np.asarray(z, float) / table.step, 0.0, len(table.sound) - 1.0)
    i = np.minimum(np.floor(x).astype(int), len(table.sound) - 2)
    f = x - i
    lr = table.log_density[i] + f * (table.log_density[i + 1] - table.log_density[i])
    return np.exp(lr), table.sound[i] + f * (table.sound[i + 1] - table.sound[i])
