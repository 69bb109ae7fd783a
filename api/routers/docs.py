"""``/openapi.json`` and ``/docs``, open to all (they describe the API and hold no data), with the
bearer scheme declared so that the docs page can authorize its calls."""

from fastapi import APIRouter, FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse


def router(app: FastAPI) -> APIRouter:
    r = APIRouter(include_in_schema=False)

    @r.get("/openapi.json")
    def openapi() -> dict:
        schema = app.openapi()            # built once and cached by FastAPI; declared once here
        schema.setdefault("components", {}).setdefault("securitySchemes", {})["bearer"] = {
            "type": "http", "scheme": "bearer", "description": "JETTISON_API_TOKEN, when the service sets one"}
        schema["security"] = [{"bearer": []}]
        for path in ("/healthz",):
            for op in schema.get("paths", {}).get(path, {}).values():
                op["security"] = []
        return schema

    @r.get("/docs", response_class=HTMLResponse)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title="Jettison API")

    return r
