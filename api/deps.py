"""Dependencies: the settings, the store and the runner of the running app, and the auth check."""

from __future__ import annotations

import hmac
import json
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Request

from scenario import yamldoc
from scenario.problems import Problem, ScenarioError
from service.runner import Runner
from service.settings import Settings
from service.store import Store


def settings(request: Request) -> Settings:
    return request.app.state.settings


def store(request: Request) -> Store:
    return request.app.state.store


def runner(request: Request) -> Runner:
    return request.app.state.runner


SettingsDep = Annotated[Settings, Depends(settings)]
StoreDep = Annotated[Store, Depends(store)]
RunnerDep = Annotated[Runner, Depends(runner)]


# routes anyone may call: the health check and the API's description (it holds no data)
OPEN_PATHS = frozenset({"/healthz", "/docs", "/openapi.json"})
UNAUTHORIZED = "a valid bearer token is required (Authorization: Bearer <token>)"


def token_ok(token: str | None, authorization: str) -> bool:
    """``Authorization: Bearer <token>`` when a token is set, compared in constant time."""
    if not token:
        return True
    scheme, _, given = authorization.partition(" ")
    return scheme.lower() == "bearer" and hmac.compare_digest(given.strip().encode(), token.encode())


class Gate:
    """ASGI middleware in front of every route: the bearer token first (before any byte of the
    body is read), then the body limit, declared or streamed (chunked bodies are counted as they
    arrive and answered 413 over the limit, never handed on half read)."""

    def __init__(self, app, token: str | None, limit: int):
        self.app, self.token, self.limit = app, token, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        if scope["path"] not in OPEN_PATHS and not token_ok(self.token, headers.get(b"authorization", b"").decode("latin-1")):
            return await _answer(send, 401, UNAUTHORIZED, [(b"www-authenticate", b"Bearer")])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            return await _answer(send, 413, f"request body over the limit of {self.limit} bytes")
        if scope["method"] in ("GET", "HEAD", "DELETE", "OPTIONS"):
            return await self.app(scope, receive, send)
        messages, seen = [], 0
        while True:                        # at most ``limit`` bytes are held before the app sees them
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request":
                break
            seen += len(message.get("body", b""))
            if seen > self.limit:
                return await _answer(send, 413, f"request body over the limit of {self.limit} bytes")
            if not message.get("more_body"):
                break

        async def replay():
            return messages.pop(0) if messages else await receive()

        return await self.app(scope, replay, send)


async def _answer(send, status: int, detail: str, extra: list | None = None) -> None:
    body = json.dumps({"detail": detail, "problems": []}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                            *(extra or [])]})
    await send({"type": "http.response.body", "body": body})


# a scenario arrives as JSON or as YAML, read as the CLI reads a file (scenario.yamldoc)
YAML_TYPES = frozenset({"application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml"})
SCENARIO_BODY = {"requestBody": {"required": True, "description": "a scenario document, as JSON or YAML", "content": {
    "application/json": {"schema": {"type": "object", "description": "a scenario document"}},
    "application/yaml": {"schema": {"type": "string", "description": "a scenario document in YAML"}}}}}


@dataclass(frozen=True)
class Document:
    """A request's scenario document and, for YAML, the line of each field (``scenario.yamldoc``)."""

    doc: Any
    lines: dict[str, int]


async def document(request: Request) -> Document:
    """The body as a document: YAML for a YAML content type, else JSON; 422 naming ``body`` when
    it is neither (the size limit was applied by :class:`Gate` before)."""
    raw = await request.body()
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    what = "a YAML" if kind in YAML_TYPES else "a JSON"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError([Problem("body", f"the body is not {what} document (not UTF-8 text)")]) from None
    lines: dict[str, int] = {}
    if kind in YAML_TYPES:
        try:
            doc = yamldoc.load(text, request.app.state.settings.max_request_bytes, lines)
        except yamldoc.DocumentTooLarge as exc:
            raise ScenarioError([Problem("body", str(exc))]) from None
        except (yamldoc.YAMLError, RecursionError) as exc:
            raise ScenarioError([Problem("body", f"the body is not {what} document: {exc}")]) from None
    else:
        try:
            doc = yamldoc.load_json(text)
        except (ValueError, RecursionError) as exc:
            why = str(exc) if str(exc).startswith("duplicate key") else ""
            raise ScenarioError([Problem("body", "the body is not a JSON document" + (f": {why}" if why else ""))]) from None
    if not isinstance(doc, dict):
        raise ScenarioError([Problem("body", "must be a scenario document (a mapping of its sections)")])
    return Document(doc, lines)


DocumentDep = Annotated[Document, Depends(document)]
