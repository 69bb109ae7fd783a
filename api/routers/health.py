from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=None)
def healthz(request: Request) -> dict | JSONResponse:
    """Liveness, the database's health and the dask cluster's worker count (no token needed);
    503 while the database cannot keep new campaigns (the service then refuses them too) or
    has refused a campaign's outcome (a full disk: the runner retries until it is recorded); it
    names the campaigns recovered at start from their folders, which the database had lost."""
    client = request.app.state.client
    workers = len(client.scheduler_info(n_workers=-1).get("workers", {})) if client is not None else 0
    store = getattr(request.app.state, "store", None)
    runner = getattr(request.app.state, "runner", None)
    problem = store.problem() if store is not None else None
    if problem is None and runner is not None:
        problem = runner.problem()
    if problem is not None:
        return JSONResponse({"status": "unhealthy", "detail": problem, "workers": workers}, status_code=503)
    recovered = list(getattr(runner, "recovered", []) or [])
    if recovered:      # said until the next restart: the operator should know the database lost them
        return {"status": "ok", "workers": workers, "recovered": len(recovered),
                "detail": f"{len(recovered)} campaign(s) missing from the database were registered again from"
                          f" their folders at start, e.g. {recovered[0]}"}
    return {"status": "ok", "workers": workers}
