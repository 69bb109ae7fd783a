from typing import Any

from fastapi import APIRouter, Body

from api.deps import SettingsDep
from api.schemas import ValidationOut, errors
from scenario.schema import Scenario
from scenario.validation import validate

router = APIRouter(prefix="/scenarios", tags=["scenarios"], responses=errors())


@router.post("/validate", responses=errors(413))
def validate_scenario(settings: SettingsDep,
                      doc: dict[str, Any] = Body(..., description="a scenario document (SPEC 2)")) -> ValidationOut:
    """Check a scenario document; 422 lists every problem with its field path."""
    sc = validate(doc, **settings.limits())
    return ValidationOut(valid=True, name=sc.name, samples=sc.sampling.samples, bodies=len(sc.bodies), joints=len(sc.joints))


@router.get("/schema")
def schema() -> dict:
    """The JSON Schema of a scenario document."""
    return Scenario.model_json_schema()
