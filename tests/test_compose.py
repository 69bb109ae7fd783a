"""docker-compose.yml and the Dockerfile, checked by parsing (no Docker engine here).

The same topology (scheduler, two workers, the API on the scheduler) runs as plain processes in
tests/api/test_processes.py.
"""

import importlib
from pathlib import Path

import yaml

from jettison.cli import parser
from service.settings import Settings

ROOT = Path(__file__).resolve().parents[1]


def compose():
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def test_services_commands_ports_and_volumes():
    c = compose()
    assert set(c["services"]) == {"scheduler", "worker", "api"}
    s, w, a = (c["services"][k] for k in ("scheduler", "worker", "api"))
    assert s["command"][:2] == ["dask", "scheduler"] and s["expose"] == ["8786"]
    published = {name for name, svc in c["services"].items() if svc.get("ports")}
    assert published == {"api"}                       # the scheduler stays on the compose network
    assert w["command"][:3] == ["dask", "worker", "tcp://scheduler:8786"] and w["deploy"]["replicas"] >= 2
    preload = w["command"][w["command"].index("--preload") + 1]     # a module of the image with dask's hook
    assert callable(importlib.import_module(preload).dask_setup)
    assert a["command"][:2] == ["jettison", "serve"] and "8000:8000" in a["ports"]
    assert a["environment"]["JETTISON_SCHEDULER"] == "tcp://scheduler:8786"
    assert "${JETTISON_API_TOKEN" in a["environment"]["JETTISON_API_TOKEN"]     # from the environment
    assert "data:/data" in a["volumes"] and "data:/data" in w["volumes"] and "data" in c["volumes"]
    assert a["environment"]["JETTISON_DATA_DIR"] == "/data"
    for svc in (s, a):
        assert svc["healthcheck"]["test"][0] == "CMD"
    assert a["depends_on"]["scheduler"]["condition"] == "service_healthy"


def test_commands_exist_and_environment_names_are_settings():
    a = compose()["services"]["api"]
    args = parser().parse_args(a["command"][1:])
    assert args.command == "serve" and args.port == 8000 and args.host == "0.0.0.0"
    names = {f"JETTISON_{k.upper()}" for k in Settings.model_fields}
    assert set(a["environment"]) <= names
    docker = (ROOT / "Dockerfile").read_text()
    assert "jettison" in docker.splitlines()[-1]      # the image's install step: tests/test_install.py


def test_the_scheduler_and_workers_quiet_dask_as_the_local_cluster_does():
    import copy

    import dask.config

    from workers.cluster import QUIET
    c = compose()["services"]
    for name in ("scheduler", "worker"):          # as dask itself reads the DASK_* variables
        env = dask.config.collect_env({k: str(v) for k, v in c[name]["environment"].items()})
        merged = dask.config.update(copy.deepcopy(dask.config.config), env)
        assert {k: dask.config.get(k, config=merged) for k in QUIET} == QUIET, name
