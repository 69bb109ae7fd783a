"""Request and response schemas of the REST API (apart from the domain models)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from service.lifecycle import Status
from service.store import Campaign


class Progress(BaseModel):
    done: int
    failed: int
    total: int


class Accepted(BaseModel):
    id: str
    status: Status
    links: dict[str, Any]


class CampaignOut(BaseModel):
    id: str
    name: str
    status: Status
    progress: Progress
    created_at: str
    started_at: str | None
    finished_at: str | None
    headline: dict[str, Any] | None
    error: str | None = None
    links: dict[str, Any]


class CampaignPage(BaseModel):
    items: list[CampaignOut]
    total: int
    limit: int
    offset: int


class ProblemOut(BaseModel):
    field: str
    message: str
    line: int | None = None          # the line of the field in a YAML body


class ErrorOut(BaseModel):
    detail: str
    problems: list[ProblemOut] = []


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI responses: the error shape under each of ``codes`` (and the 401, 422 and 500 every
    route behind the token may give), so that a client, and schemathesis, can check them."""
    return {code: {"model": ErrorOut} for code in sorted({401, 422, 500, *codes})}


class ValidationOut(BaseModel):
    valid: bool
    name: str
    samples: int
    bodies: int
    joints: int


def links(c: Campaign) -> dict[str, Any]:
    base = f"/campaigns/{c.id}"
    out: dict[str, Any] = {"self": base, "cancel": f"{base}/cancel"}
    if c.status is Status.succeeded:
        out["tables"] = {t: f"{base}/{t}.parquet" for t in c.tables}
    return out


def campaign_out(c: Campaign) -> CampaignOut:
    return CampaignOut(id=c.id, name=c.name, status=c.status, progress=Progress(done=c.done, failed=c.failed, total=c.total),
                       created_at=c.created_at, started_at=c.started_at, finished_at=c.finished_at,
                       headline=c.headline, error=c.error, links=links(c))
