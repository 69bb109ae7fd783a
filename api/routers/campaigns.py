import re
import threading
from typing import Annotated

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import FileResponse

from api.deps import SCENARIO_BODY, DocumentDep, RunnerDep, SettingsDep, StoreDep
from api.errors import NotReady
from api.schemas import Accepted, CampaignOut, CampaignPage, campaign_out, errors, links
from campaign.columns import scenario_meta
from campaign.driver import planned
from campaign.folder import OPTIONAL_TABLES, TABLES
from scenario.validation import validate_located, with_sampling
from service.lifecycle import Status
from service.runner import campaign_dir
from service.store import NotFound

router = APIRouter(prefix="/campaigns", tags=["campaigns"], responses=errors())
_ID = re.compile(r"[0-9a-f]{32}")
ERRORS = errors(404, 409)


def _checked(cid: str) -> str:
    if not _ID.fullmatch(cid):          # ids are uuid4 hex: nothing else reaches the store or the disk
        raise NotFound(f"no campaign {cid!r}")
    return cid


@router.post("", status_code=202, responses=errors(409, 413, 503), openapi_extra=SCENARIO_BODY)
def submit(response: Response, settings: SettingsDep, store: StoreDep, runner: RunnerDep, body: DocumentDep,
           samples: Annotated[int | None, Query(ge=1, le=2**53, description="sample count (overrides sampling.samples)")] = None,
           seed: Annotated[int | None, Query(ge=0, le=2**53, description="seed (overrides sampling.seed)")] = None,
           idempotency_key: Annotated[str | None, Header(min_length=1, max_length=200)] = None) -> Accepted:
    """Queue a campaign (a scenario as JSON, or as YAML with ``Content-Type: application/yaml``);
    the same ``Idempotency-Key`` with the same body returns the same campaign."""
    sc = validate_located(with_sampling(body.doc, samples, seed), body.lines, **settings.limits())
    request = sc.model_dump(mode="json", exclude_none=True)
    sha = scenario_meta(sc, "")["scenario_sha256"]
    c, _ = store.create(sc.name, request, sha, planned(sc), idempotency_key)
    runner.poke()
    response.headers["Location"] = f"/campaigns/{c.id}"
    return Accepted(id=c.id, status=c.status, links=links(c))


# The two polling routes read SQLite on the event loop: an indexed WAL read takes well under a
# millisecond and never waits for the writer, while a hop to the thread pool costs a GIL convoy
# (tens of threads) when the workers keep the cores busy.
@router.get("")
async def list_campaigns(store: StoreDep, limit: Annotated[int, Query(ge=1, le=500)] = 50,
                   offset: Annotated[int, Query(ge=0, le=2**53)] = 0, status: Status | None = None) -> CampaignPage:
    items, total = store.list(limit, offset, status)
    return CampaignPage(items=[campaign_out(c) for c in items], total=total, limit=limit, offset=offset)


@router.get("/{cid}", responses=ERRORS)
async def get_campaign(cid: str, store: StoreDep) -> CampaignOut:
    return campaign_out(store.get(_checked(cid)))


# one lock per campaign whose report is being drawn: a second request for it waits for the first,
# requests for other reports don't
_DRAWING: dict[str, threading.Lock] = {}
_DRAWING_GUARD = threading.Lock()


@router.get("/{cid}/report.html", response_class=FileResponse, responses=errors(404, 409, 503))
def report(cid: str, store: StoreDep, settings: SettingsDep, runner: RunnerDep) -> FileResponse:
    """The self-contained HTML report of a succeeded campaign, drawn in a child process on first
    request (its figures are bounded: ``campaign.report.MAX_ITEMS`` pairs and joints), then kept."""
    c = store.get(_checked(cid))
    if c.status is not Status.succeeded:
        raise NotReady(f"campaign {cid} is {c.status}; its report is drawn when it succeeds")
    folder = campaign_dir(settings, cid)
    with _DRAWING_GUARD:
        lock = _DRAWING.setdefault(cid, threading.Lock())
    with lock:
        if not (folder / "report.html").exists():
            runner.offload.run("campaign.report:build", folder)   # matplotlib: in the child only
    with _DRAWING_GUARD:
        _DRAWING.pop(cid, None)
    return FileResponse(folder / "report.html", media_type="text/html")



@router.get("/{cid}/{table}.parquet", response_class=FileResponse, responses=ERRORS)
def download(cid: str, table: str, store: StoreDep, settings: SettingsDep) -> FileResponse:
    """One table of SPEC 8 (or ``sobol``, SPEC 15), streamed from disk; 409 until the campaign has succeeded."""
    c = store.get(_checked(cid))
    if table not in TABLES + OPTIONAL_TABLES:
        raise NotFound(f"no table {table!r}; tables are {', '.join(TABLES + OPTIONAL_TABLES)}")
    if table not in c.tables:
        raise NotFound(f"campaign {cid} has no {table} table (its scenario asks for no Sobol' indices)")
    if c.status is not Status.succeeded:
        raise NotReady(f"campaign {cid} is {c.status}; its tables are written when it succeeds")
    return FileResponse(campaign_dir(settings, cid) / f"{table}.parquet", media_type="application/vnd.apache.parquet",
                        filename=f"{table}.parquet")


@router.post("/{cid}/cancel", status_code=202, responses=ERRORS)
def cancel(cid: str, store: StoreDep, runner: RunnerDep) -> CampaignOut:
    """Cancel a queued campaign at once, or stop a running one at its next chunk."""
    c = store.cancel(_checked(cid))
    runner.poke()
    return campaign_out(c)


@router.delete("/{cid}", status_code=204, responses=ERRORS)
def delete(cid: str, store: StoreDep, runner: RunnerDep) -> Response:
    """Forget a campaign and its files (a running one is stopped first)."""
    store.get(_checked(cid))
    store.mark_deleted(cid)
    runner.poke()
    return Response(status_code=204)
