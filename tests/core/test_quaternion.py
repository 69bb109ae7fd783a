"""Quaternion kernels against scipy's Rotation (an independent implementation)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from core import quaternion as quat

finite = st.floats(-1.0, 1.0, allow_nan=False)
quats = arrays(np.float64, (4,), elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3)


def scipy_of(q):
    return Rotation.from_quat(q, scalar_first=True)


@given(st.lists(quats, min_size=1, max_size=8), st.lists(quats, min_size=1, max_size=8))
@settings(max_examples=60, deadline=None)
def test_matrix_and_product_match_scipy(qs, ps):
    n = min(len(qs), len(ps))
    q = quat.normalize(np.array(qs[:n]))
    p = quat.normalize(np.array(ps[:n]))
    np.testing.assert_allclose(quat.to_matrix(q), scipy_of(q).as_matrix(), atol=1e-12)
    prod = quat.multiply(p, q)
    np.testing.assert_allclose(quat.to_matrix(prod), (scipy_of(p) * scipy_of(q)).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(prod, axis=-1), 1.0, atol=1e-12)


@given(arrays(np.float64, (5, 3), elements=st.floats(-80.0, 80.0)))
@settings(max_examples=60, deadline=None)
def test_euler321_matches_scipy_intrinsic_zyx(deg):
    roll, pitch, yaw = np.radians(deg).T
    q = quat.from_euler321(roll, pitch, yaw)
    ref = Rotation.from_euler("ZYX", np.stack((yaw, pitch, roll), axis=1))
    np.testing.assert_allclose(quat.to_matrix(q), ref.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat.to_euler321(q), np.stack((roll, pitch, yaw), axis=1), atol=1e-9)


@given(quats)
@settings(max_examples=60, deadline=None)
def test_rotation_vector_and_angle(q):
    q = quat.normalize(q)
    rv = scipy_of(q).as_rotvec()
    # at exactly pi the axis sign is arbitrary: compare the rotations, not the vectors
    ours = Rotation.from_rotvec(quat.rotation_vector(q)).as_matrix()
    np.testing.assert_allclose(ours, scipy_of(q).as_matrix(), atol=1e-9)
    np.testing.assert_allclose(quat.angle(q), np.linalg.norm(rv), atol=1e-10)


def test_kinematic_derivative_is_body_rate():
    """dq/dt = q [0, w]/2 with body rates: a finite step equals q * exp(w h / 2)."""
    q = quat.normalize(np.array([[0.9, 0.1, -0.3, 0.2]]))
    w = np.array([[0.3, -0.2, 0.5]])
    h = 1e-6
    exact = (scipy_of(q) * Rotation.from_rotvec(w * h)).as_quat(scalar_first=True)
    np.testing.assert_allclose(q + h * quat.derivative(q, w), exact, atol=1e-12)
