from fastapi import APIRouter

from api.deps import SCENARIO_BODY, DocumentDep, SettingsDep
from api.schemas import ValidationOut, errors
from scenario.schema import Scenario
from scenario.validation import validate_located

router = APIRouter(prefix="/scenarios", tags=["scenarios"], responses=errors())


@router.post("/validate", responses=errors(413), openapi_extra=SCENARIO_BODY)
def validate_scenario(settings: SettingsDep, body: DocumentDep) -> ValidationOut:
    """Check a scenario document (JSON, or YAML with ``Content-Type: application/yaml``); 422 lists
    every problem with its field path (and its line, for YAML)."""
    sc = validate_located(body.doc, body.lines, **settings.limits())
    return ValidationOut(valid=True, name=sc.name, samples=sc.sampling.samples, bodies=len(sc.bodies), joints=len(sc.joints))


@router.get("/schema")
def schema() -> dict:
    """The JSON Schema of a scenario document."""
    return Scenario.model_json_schema()
