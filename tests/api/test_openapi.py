"""schemathesis against the app's own OpenAPI document, served by a real uvicorn: no 5xx anywhere."""

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from service.settings import Settings
from tests.api.conftest import served

TOKEN = "fuzz-token"


@pytest.fixture(scope="module")
def server(tmp_path_factory, client):
    settings = Settings(data_dir=tmp_path_factory.mktemp("fuzz"), api_token=TOKEN, max_samples=200,
                        max_request_bytes=200_000)
    with served(settings, client) as url:
        yield url


@pytest.fixture
def web_schema(server):
    return schemathesis.openapi.from_url(f"{server}/openapi.json")


schema = schemathesis.pytest.from_fixture("web_schema")


@schema.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    response = case.call(headers={"Authorization": f"Bearer {TOKEN}"})
    assert response.status_code < 500, response.text
