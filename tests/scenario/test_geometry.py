"""SPEC 5's ring rule, end to end: ring points as the compiled clearance rows hold them."""

from __future__ import annotations

import numpy as np
import pytest

from scenario.compile import compile_scenario
from scenario.validation import validate
from tests.helpers import two_bodies


def ring_rows(axis, count=4):
    """The ring's points in the ring-vs-sphere clearance rows (one row per ring point)."""
    doc = two_bodies()
    doc["bodies"][0]["geometry"] = [{"name": "ring", "type": "ring", "center": [2.0, 0.5, -1.0], "axis": axis,
                                     "radius": 0.6, "count": count}]
    doc["bodies"][1]["geometry"] = [{"name": "ball", "type": "sphere", "center": [5.0, 0.0, 0.0], "radius": 0.1}]
    doc["clearance"] = [{"name": "c", "between": ["a.ring", "b.ball"]}]
    _, params = compile_scenario(validate(doc), None, 1)
    return params["cl_ps_p"][0]


@pytest.mark.parametrize("axis, e1", [
    ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),          # y is the first stack axis not parallel to x
    ([0.0, 3.0, 0.0], [0.0, 0.0, 1.0]),          # along y: z comes next
    ([0.0, 0.0, -2.0], [0.0, 1.0, 0.0]),
    ([1.0, 1.0, 0.0], [-0.5, 0.5, 0.0]),         # oblique: y made perpendicular to the axis
])
def test_ring_points_start_at_e1_and_turn_towards_axis_cross_e1(axis, e1):
    """Point k at angle 2 pi k / count about the axis from e1, turning towards axis x e1 (SPEC 5)."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    e1 = np.asarray(e1) / np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    centre = np.array([2.0, 0.5, -1.0])
    want = [centre + 0.6 * (np.cos(t) * e1 + np.sin(t) * e2) for t in 2 * np.pi * np.arange(4) / 4]
    np.testing.assert_allclose(ring_rows(axis), want, rtol=0, atol=1e-15)
