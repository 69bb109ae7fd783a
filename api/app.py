"""``create_app(settings)``: the FastAPI application of SPEC 9."""

from __future__ import annotations

from contextlib import ExitStack, asynccontextmanager
from pathlib import Path

from fastapi import FastAPI

from api import errors
from api.deps import Gate
from api.routers import campaigns, docs, health, scenarios
from core import __version__ as VERSION
from service.runner import Runner
from service.settings import Settings
from service.store import Store


def create_app(settings: Settings | None = None, client=None) -> FastAPI:
    """The app; its lifespan opens the store, the dask client (``client`` or one from the settings)
    and the runner, which resumes unfinished campaigns."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        from workers.cluster import connect
        with ExitStack() as stack:
            store = Store(Path(settings.data_dir) / "jettison.sqlite", campaigns=Path(settings.data_dir) / "campaigns")
            stack.callback(store.close)
            app.state.client = client or stack.enter_context(connect(settings.scheduler, settings.workers,
                                                                                      settings.dask_tls))
            app.state.store = store
            app.state.runner = Runner(store, settings, app.state.client)
            app.state.runner.start()
            stack.callback(app.state.runner.stop)
            yield

    app = FastAPI(title="Jettison", version=VERSION, lifespan=lifespan, docs_url=None, openapi_url=None,
                  description="Monte-Carlo stage-separation campaigns: submit, watch, download Parquet tables.")
    app.state.settings = settings
    app.state.client = client
    errors.install(app)
    app.include_router(health.router)
    app.include_router(campaigns.router)
    app.include_router(scenarios.router)
    app.include_router(docs.router(app))
    # SPEC 9/16: the token on every route but /healthz, /docs and /openapi.json, checked before
    # the body is read; then the body limit
    app.add_middleware(Gate, token=settings.api_token, limit=settings.max_request_bytes)
    return app
