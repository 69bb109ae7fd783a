"""schemathesis against the app's own OpenAPI document, served by a real uvicorn: no 5xx anywhere."""

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from api.app import create_app
from service.settings import Settings
from tests.api.conftest import served

TOKEN = "fuzz-token"
SETTINGS = dict(api_token=TOKEN, max_samples=200, max_request_bytes=200_000)

# the document does not depend on the lifespan, so it is read without starting the app
schema = schemathesis.openapi.from_dict(create_app(Settings(**SETTINGS)).openapi())


@pytest.fixture(scope="module")
def server(tmp_path_factory, client):
    with served(Settings(data_dir=tmp_path_factory.mktemp("fuzz"), **SETTINGS), client) as url:
        yield url


@schema.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case, server):
    response = case.call(base_url=server, headers={"Authorization": f"Bearer {TOKEN}"})
    assert response.status_code < 500, response.text
