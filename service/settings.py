"""Service settings, read from the environment (prefix ``JETTISON_``) when the service starts."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, ValidationError
from pydantic_settings import BaseSettings, SettingsConfigDict


class SettingsError(ValueError):
    """A ``JETTISON_*`` variable the settings refuse, each named with what was wrong."""


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="JETTISON_")

    data_dir: Path = Field(Path("jettison-data"), description="the database (jettison.sqlite) and campaigns/<id>/ folders")
    scheduler: str | None = Field(None, description="dask scheduler address; None starts a local cluster")
    workers: int | None = Field(None, ge=1, description="local cluster worker processes (default: one per core)")
    api_token: str | None = Field(None, description="bearer token every route but /healthz requires")
    max_samples: int = Field(10_000_000, ge=1, description="samples of one campaign at most")
    max_steps: int = Field(1_000_000, ge=1, description="t_end / dt at most")
    max_request_bytes: int = Field(4_000_000, ge=1, description="a request body or scenario file at most (bytes)")
    max_concurrent: int = Field(1, ge=1, description="campaigns run at once; the others wait queued")
    max_work: float = Field(2e13, gt=0, description="simulations x steps x (bodies + elements + clearance points)")
    max_bodies: int = Field(100, ge=1, description="bodies of a scenario at most")
    max_elements: int = Field(500, ge=1, description="joints + forces")
    max_points: int = Field(10_000, ge=1, description="clearance points in all")
    max_history_bytes: float = Field(4e9, gt=0, description="memory the histories of a campaign may take (bytes)")
    chunk_size: int = Field(1024, ge=1, description="samples per task at most")
    chunk_memory: int = Field(256 * 2**20, ge=2**20, description="bytes a chunk may hold; cuts chunk_size for large scenarios")
    read_timeout: float = Field(10.0, gt=0, le=3600, description="seconds a request may take to arrive whole")
    max_connections: int = Field(512, ge=1, description="HTTP connections at once (kept below the descriptor limit)")
    offload_jobs: int = Field(2, ge=1, description="child processes building statistics and reports at once")
    # mutual TLS to an external dask cluster (``tls://`` scheduler addresses): all three, or none
    dask_tls_ca_file: Path | None = Field(None, description="CA certificate the cluster's certificates are signed by")
    dask_tls_cert: Path | None = Field(None, description="this client's certificate")
    dask_tls_key: Path | None = Field(None, description="this client's private key")

    @classmethod
    def from_env(cls) -> Settings:
        """The settings of the environment; :class:`SettingsError` naming each variable at fault."""
        try:
            return cls()
        except ValidationError as exc:
            lines = [f"JETTISON_{'_'.join(str(p) for p in e['loc']).upper()}: {e['msg']}"
                     + (f" (got {e['input']!r})" if isinstance(e.get("input"), str) else "") for e in exc.errors()]
            raise SettingsError("invalid settings:\n" + "\n".join(f"  {line}" for line in lines)) from None

    def limits(self) -> dict[str, float]:
        """The limits every reader of a scenario applies (``scenario.validation.validate``)."""
        return {k: getattr(self, k) for k in ("max_steps", "max_samples", "max_work", "max_bodies", "max_elements",
                                               "max_points", "max_history_bytes")}

    @property
    def dask_tls(self) -> tuple[Path, Path, Path] | None:
        """The CA, certificate and key files for the dask client, or None without TLS."""
        files = (self.dask_tls_ca_file, self.dask_tls_cert, self.dask_tls_key)
        if not any(files):
            return None
        if not all(files):
            missing = [n for n, f in zip(("JETTISON_DASK_TLS_CA_FILE", "JETTISON_DASK_TLS_CERT", "JETTISON_DASK_TLS_KEY"),
                                         files, strict=True) if not f]
            raise ValueError(f"dask TLS needs all three files; missing {', '.join(missing)}")
        return files  # type: ignore[return-value]
