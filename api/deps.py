"""Dependencies: the settings, the store and the runner of the running app, and the auth check."""

from __future__ import annotations

import hmac
import json
from typing import Annotated

from fastapi import Depends, Request

from api.errors import TooLarge, Unauthorized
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


def require_token(request: Request) -> None:
    """With ``JETTISON_API_TOKEN`` set, ``Authorization: Bearer <token>`` (compared in constant time)."""
    token = request.app.state.settings.api_token
    if not token:
        return
    scheme, _, given = request.headers.get("authorization", "").partition(" ")
    if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), token.encode()):
        raise Unauthorized("a valid bearer token is required (Authorization: Bearer <token>)")


class BodyLimit:
    """ASGI middleware answering 413 to a body over ``limit`` bytes, declared or streamed."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            return await _too_large(self.limit, send)
        seen = 0

        async def counted():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise TooLarge(f"request body over the limit of {self.limit} bytes")
            return message

        return await self.app(scope, counted, send)


async def _too_large(limit: int, send) -> None:
    body = json.dumps({"detail": f"request body over the limit of {limit} bytes", "problems": []}).encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
