"""Domain errors to HTTP statuses, in one place (``HTTPException`` appears nowhere else)."""

from __future__ import annotations

import logging
import re

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from scenario.problems import ScenarioError
from scenario.validation import format_path
from service.lifecycle import InvalidTransition
from service.store import IdempotencyConflict, NotFound, Unavailable

log = logging.getLogger("jettison.api")


class NotReady(Exception):
    """The campaign's tables are not written yet."""


def _json(status: int, detail: str, problems: list[dict] | None = None, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail, "problems": problems or []}, status_code=status, headers=headers)


PLAIN = {NotFound: 404, NotReady: 409, InvalidTransition: 409, IdempotencyConflict: 409, Unavailable: 503}


def _plain(status: int):
    async def handler(_: Request, exc: Exception) -> JSONResponse:
        return _json(status, str(exc))
    return handler


def allowed(request: Request) -> list[str]:
    """Every method the API document gives this path (Starlette's 405 names only the first
    route's, and ``GET /campaigns`` and ``POST /campaigns`` are two routes)."""
    app = request.app
    table = getattr(app.state, "allowed_methods", None)
    if table is None:        # path templates of the document as patterns, built once
        table = app.state.allowed_methods = [
            (re.compile(re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(path)) + "$"), {m.upper() for m in ops})
            for path, ops in app.openapi()["paths"].items()]
    return sorted({m for pattern, methods in table if pattern.match(request.url.path) for m in methods})


def install(app: FastAPI) -> None:
    @app.exception_handler(ScenarioError)
    async def _scenario(_: Request, exc: ScenarioError):
        return _json(422, "invalid scenario", [{"field": p.path, "message": p.message, **({"line": p.line} if p.line else {})}
                                               for p in exc.problems])

    @app.exception_handler(RequestValidationError)
    async def _request(_: Request, exc: RequestValidationError):
        problems = [{"field": format_path(list(e["loc"])), "message": e["msg"]} for e in exc.errors()]
        return _json(422, "invalid request", problems)

    for exc_type, status in PLAIN.items():
        app.add_exception_handler(exc_type, _plain(status))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        # unknown routes, wrong methods, malformed requests: the same JSON shape as the rest
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 400:       # FastAPI's only 400: a body it cannot decode (not UTF-8 JSON)
            return _json(422, "invalid request", [{"field": "body", "message": "the body is not a JSON document"}])
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(allowed(request))
        return _json(exc.status_code, str(exc.detail), headers=headers or None)

    @app.exception_handler(Exception)
    async def _internal(_: Request, exc: Exception):
        log.exception("unhandled error", exc_info=exc)
        return _json(500, f"internal error ({type(exc).__name__}); the service log has the details")
