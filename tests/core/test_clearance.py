"""Clearance kernels: brute-force sampling bounds, closed-form tube cases, rigid invariance."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from core.clearance import point_segment, point_tube, segment_segment, tube_side

coords = arrays(np.float64, (3,), elements=st.floats(-3.0, 3.0))


def brute(p1, q1, p2, q2, n=401):
    s = np.linspace(0, 1, n)[:, None]
    a = p1 + s * (q1 - p1)
    b = p2 + s * (q2 - p2)
    return np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))


@given(coords, coords, coords, coords)
@settings(max_examples=80, deadline=None)
def test_segment_distance_bounded_by_sampling(p1, q1, p2, q2):
    """The exact distance is below every sampled pair and within one sample spacing of it."""
    d = segment_segment(p1, q1, p2, q2)
    b = brute(p1, q1, p2, q2)
    spacing = (np.linalg.norm(q1 - p1) + np.linalg.norm(q2 - p2)) / 400
    assert d <= b + 1e-9
    assert d >= b - spacing - 1e-9
    assert abs(d - segment_segment(p2, q2, p1, q1)) < 1e-9           # symmetric


@given(coords, coords, coords, arrays(np.float64, (3,), elements=st.floats(-3, 3)))
@settings(max_examples=80, deadline=None)
def test_distances_invariant_under_rigid_motion(p, a, b, rotvec):
    R = Rotation.from_rotvec(rotvec).as_matrix()
    shift = np.array([10.0, -4.0, 2.5])
    move = lambda x: R @ x + shift  # noqa: E731
    assert abs(point_segment(p, a, b) - point_segment(move(p), move(a), move(b))) < 1e-9
    if np.linalg.norm(b - a) > 1e-3:
        r = np.array(1.0)
        side = tube_side(p, a, b, r)
        assert abs(point_tube(p, a, b, r, side) - point_tube(move(p), move(a), move(b), r, side)) < 1e-9


def test_tube_cases_of_the_spec():
    """Inside within the length: radius - radial distance; past an end: distance to the rim;
    a point that crossed the wall inside the length: negative."""
    a, b, r = np.zeros(3), np.array([2.0, 0, 0]), np.array(1.0)
    inside = np.array([1.0, 0.3, 0.4])
    side = tube_side(inside, a, b, r)
    assert point_tube(inside, a, b, r, side) == np.float64(1.0 - 0.5)
    past = np.array([2.3, 0.6, 0.0])
    assert np.isclose(point_tube(past, a, b, r, side), np.hypot(0.3, 0.4))
    crossed = np.array([1.0, 1.2, 0.0])
    assert np.isclose(point_tube(crossed, a, b, r, side), -0.2)
    outside_side = tube_side(np.array([1.0, 1.5, 0.0]), a, b, r)
    assert np.isclose(point_tube(np.array([1.0, 1.5, 0.0]), a, b, r, outside_side), 0.5)


def test_segments_meeting_end_to_end_nearly_parallel_touch():
    """Hypothesis's case (a CI run): two segments sharing the end (1, 0, 0) at 2e-9 rad took the
    parallel branch's s = 0 and came out 3.0e-9 m apart; they touch. Both engines."""
    from core.fused.distance import segment_segment as fused
    p1, q1 = np.full(3, 2.14867006e-09), np.array([1.0, 0.0, 0.0])
    p2, q2 = np.array([1.0, 0.0, 0.0]), np.zeros(3)
    assert segment_segment(p1, q1, p2, q2) == 0.0
    assert fused(tuple(p1), tuple(q1), tuple(p2), tuple(q2)) == 0.0
    # collinear with a gap: the gap, from either end
    assert segment_segment(np.zeros(3), np.array([1.0, 0, 0]), np.array([1.5, 0, 0]), np.array([3.0, 0, 0])) == 0.5
