"""A small HTTP client of the service, for the ``submit``, ``status``, ``download`` and ``cancel`` commands."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

from campaign.folder import OPTIONAL_TABLES, TABLES
from scenario.problems import Problem, ScenarioError

DEFAULT_SERVER = "http://127.0.0.1:8000"
FINISHED = {"succeeded", "failed", "cancelled"}


class ServiceError(Exception):
    """The server answered with an error (its status and detail are in the message)."""


class Client:
    def __init__(self, server: str | None = None, token: str | None = None, timeout: float = 30.0):
        self.server = (server or os.environ.get("JETTISON_SERVER") or DEFAULT_SERVER).rstrip("/")
        token = token or os.environ.get("JETTISON_API_TOKEN")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=self.server, headers=headers, timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _check(self, r: httpx.Response) -> httpx.Response:
        if r.status_code == 422:
            body = r.json()
            raise ScenarioError([Problem(p["field"], p["message"]) for p in body.get("problems", [])]
                                or [Problem("", body.get("detail", "invalid request"))])
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail", r.text)
            except ValueError:
                detail = r.text
            raise ServiceError(f"{r.request.method} {r.request.url.path}: {r.status_code} {detail}")
        return r

    def submit(self, doc: dict[str, Any], idempotency_key: str | None = None, samples: int | None = None,
               seed: int | None = None) -> dict[str, Any]:
        """Queue ``doc``; ``samples`` and ``seed`` override its ``sampling`` (query parameters)."""
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        query = {k: v for k, v in (("samples", samples), ("seed", seed)) if v is not None}
        return self._check(self.http.post("/campaigns", json=doc, headers=headers, params=query)).json()

    def status(self, cid: str) -> dict[str, Any]:
        return self._check(self.http.get(f"/campaigns/{cid}")).json()

    def cancel(self, cid: str) -> dict[str, Any]:
        return self._check(self.http.post(f"/campaigns/{cid}/cancel")).json()

    def wait(self, cid: str, every: float = 1.0, on_status: Callable[[dict], None] | None = None) -> dict[str, Any]:
        while True:
            st = self.status(cid)
            if on_status:
                on_status(st)
            if st["status"] in FINISHED:
                return st
            time.sleep(every)

    def download(self, cid: str, out: str | Path, tables: tuple[str, ...] = TABLES + OPTIONAL_TABLES,
                 report: bool = True) -> list[Path]:
        """Stream each table to ``out/<table>.parquet`` (temporary name, then rename), then the
        campaign's ``report.html`` (drawn by the server on first request); an optional table the
        campaign does not hold (404) is skipped. ``out`` is made only once the server answers with
        a table."""
        out = Path(out)
        written = []
        names = [f"{t}.parquet" for t in tables] + (["report.html"] if report else [])
        optional = {f"{t}.parquet" for t in OPTIONAL_TABLES}
        for name in names:
            target = out / name
            tmp = target.with_name(f".{target.name}.part")
            with self.http.stream("GET", f"/campaigns/{cid}/{name}") as r:
                if r.status_code == 404 and name in optional:
                    r.read()
                    continue
                if r.status_code >= 400:
                    r.read()
                    self._check(r)
                out.mkdir(parents=True, exist_ok=True)        # only once the server has the campaign
                with open(tmp, "wb") as f:
                    for block in r.iter_bytes():
                        f.write(block)
            tmp.replace(target)
            written.append(target)
        return written
