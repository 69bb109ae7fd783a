"""Fixtures of the engine tests."""

import pytest


@pytest.fixture(params=("numpy", "numba"))
def engine(request):
    """Each test that reads no history runs on both engines (a history sample is always numpy's)."""
    return request.param
