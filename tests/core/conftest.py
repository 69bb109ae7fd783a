"""Fixtures of the engine tests."""

import pytest


@pytest.fixture(params=("numpy", "numba"))
def engine(request):
    """Each test that takes it runs on both engines (the kernel records histories too)."""
    return request.param
