from fastapi import APIRouter, Request

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz(request: Request) -> dict:
    """Liveness and the dask cluster's worker count (no token needed)."""
    client = request.app.state.client
    workers = len(client.scheduler_info(n_workers=-1).get("workers", {})) if client is not None else 0
    return {"status": "ok", "workers": workers}
