"""The app served by a real uvicorn in a thread of the test process, on the session's dask cluster."""

import threading
import time
from contextlib import contextmanager

import httpx
import uvicorn

from api.app import create_app
from tests.helpers import free_port


@contextmanager
def served(settings, client, extend=None):
    """Base URL of ``create_app(settings, client)`` listening on a free loopback port
    (``extend(app)`` may add routes first)."""
    port = free_port()
    app = create_app(settings, client=client)
    if extend is not None:
        extend(app)
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="critical"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.02)
    try:
        yield url
    finally:
        srv.should_exit = True
        thread.join(30)


def http(url: str) -> httpx.Client:
    return httpx.Client(base_url=url, timeout=30)
