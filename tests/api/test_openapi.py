"""schemathesis against the app's own OpenAPI document, served by a real uvicorn: no 5xx anywhere,
and every answer, errors included, conforms to what the document declares (SPEC 16): its status is
documented for the route, its content type and body match (the errors' ``detail`` and
``problems``), its headers too (405's ``Allow`` lists every method of the path)."""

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
def test_every_answer_conforms_to_the_document(case, server):
    # a scenario is a JSON object to the document (its rules are SPEC 2-16, not a JSON Schema), so
    # an object the schema allows may still be refused with 422: that check is not ours to pass
    case.call_and_validate(base_url=server, headers={"Authorization": f"Bearer {TOKEN}"},
                           excluded_checks=[schemathesis.checks.positive_data_acceptance])
