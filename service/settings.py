"""Service settings, read from the environment (prefix ``JETTISON_``) when the service starts."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="JETTISON_")

    data_dir: Path = Path("jettison-data")
    scheduler: str | None = Field(None, description="dask scheduler address; None starts a local cluster")
    workers: int | None = Field(None, ge=1, description="local cluster worker processes (default: one per core)")
    api_token: str | None = Field(None, description="bearer token every route but /healthz requires")
    max_samples: int = Field(10_000_000, ge=1)
    max_steps: int = Field(1_000_000, ge=1)
    max_request_bytes: int = Field(4_000_000, ge=1)
    max_concurrent: int = Field(1, ge=1, description="campaigns run at once; the others wait queued")
    chunk_size: int = Field(1024, ge=1)
