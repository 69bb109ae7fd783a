"""Shared fixtures: one real dask cluster (two single-threaded worker processes) for the session."""

import pytest


@pytest.fixture(scope="session")
def client():
    from workers.cluster import connect
    with connect(n_workers=2) as c:
        yield c
