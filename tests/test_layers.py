"""Dependencies point one way: the import graph of the installed packages, read from their sources.

From the bottom: the engine (``core``); the scenario (schema, validation, compile into the
engine's model); the campaign (sampling, chunks, tables, statistics, reports); execution
(``workers``, the only dask importer); the service (store, runner, lifecycle, settings); the
interfaces (``api``, the ``jettison`` command line, ``service.client``). A module imports only
its own layer and those below it, lazily imported modules (inside functions) included.
"""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

TOP = ("core", "scenario", "campaign", "workers", "service", "api", "jettison")
LAYERS = {"core": 0, "scenario": 1, "campaign": 2, "workers": 3, "service": 4,
          "service.client": 5, "api": 5, "jettison": 5}
NAMES = {0: "engine", 1: "scenario", 2: "campaign", 3: "execution", 4: "service", 5: "interfaces"}
# third-party packages confined to the modules that own them
OWNERS = {"dask": ("workers",), "distributed": ("workers",),
          "fastapi": ("api",), "starlette": ("api",), "uvicorn": ("jettison.cli", "jettison.serving"),
          "httpx": ("service.client", "jettison.cli"), "matplotlib": ("campaign.figures", "campaign.report"),
          "yaml": ("scenario",), "pydantic": ("scenario", "service.settings", "api"),
          "pydantic_settings": ("service.settings",),
          # the Python API hands out the tables as Arrow tables and DataFrames: those types are its contract
          "pyarrow": ("campaign", "jettison.analysis"), "pandas": ("scenario.tablefiles", "campaign", "jettison.analysis")}


def modules() -> dict[str, Path]:
    """Every module of the installed packages, by dotted name (as ``import`` finds them)."""
    found = {}
    for top in TOP:
        for root in importlib.util.find_spec(top).submodule_search_locations:
            for path in Path(root).rglob("*.py"):
                parts = (top, *path.relative_to(root).with_suffix("").parts)
                found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The modules ``name`` imports: ``from a import b`` is ``a.b`` when that is a module."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                out.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base)
    return out


def layer(module: str) -> int | None:
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in LAYERS:
            return LAYERS[".".join(parts[:n])]
    return None


def owned_by(module: str, owners: tuple[str, ...]) -> bool:
    return any(module == o or module.startswith(o + ".") for o in owners)


def test_every_layer_imports_only_layers_below_it():
    found = modules()
    assert {"core.fused", "api.routers", "campaign.chunk", "workers.cluster", "jettison.cli"} <= set(found)
    upward = []
    for name, path in sorted(found.items()):
        for target in sorted(imports(name, path, set(found))):
            if (t := layer(target)) is not None and t > layer(name):
                upward.append(f"{name} ({NAMES[layer(name)]}) imports {target} ({NAMES[t]})")
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_third_party_packages_stay_in_the_modules_that_own_them():
    found = modules()
    strays = [f"{name} imports {target}"
              for name, path in sorted(found.items()) for target in sorted(imports(name, path, set(found)))
              if (top := target.split(".")[0]) in OWNERS and not owned_by(name, OWNERS[top])]
    assert not strays, "\n".join(strays)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The reader of the graph itself: a lazy upward import inside a function is found."""
    path = tmp_path / "chunk.py"
    path.write_text("def f():\n    from service import runner\n    from . import sampling\n")
    found = imports("campaign.chunk", path, {"service.runner", "campaign.sampling"})
    assert found == {"service.runner", "campaign.sampling"}
    assert layer("service.runner") > layer("campaign.chunk") and layer("service.client") == layer("api")


LIGHT = {
    "jettison --help": "from jettison.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass",
    "import service.client": "import service.client",
    "jettison status": "from jettison.cli import main\nmain(['status', 'f' * 32, '--server', 'http://127.0.0.1:9'])",
    "jettison cancel": "from jettison.cli import main\nmain(['cancel', 'f' * 32, '--server', 'http://127.0.0.1:9'])",
    "jettison download": "from jettison.cli import main\nmain(['download', 'f' * 32, '--server', 'http://127.0.0.1:9'])",
}


@pytest.mark.parametrize("what", list(LIGHT))
def test_command_line_and_client_load_neither_numba_nor_dask(what):
    code = LIGHT[what] + "\nimport sys\nprint(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    loaded = set(out.stdout.splitlines()[-1].split()) if out.stdout.strip() else set()
    assert "service.client" in loaded or "jettison.cli" in loaded, out.stderr
    heavy = sorted(m for m in loaded if m.split(".")[0] in ("numba", "llvmlite", "dask", "distributed"))
    assert not heavy, f"{what} loads {heavy[:5]}"
