"""Dependencies: the settings, the store and the runner of the running app, and the auth check."""

from __future__ import annotations

import hmac
import json
from typing import Annotated

from fastapi import Depends, Request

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
