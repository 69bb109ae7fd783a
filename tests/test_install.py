"""The install users and the Docker image make, without Docker (no engine here) and without the
checkout on the path: the Dockerfile's build command makes the wheel from a clean copy of the
sources, its install command puts that wheel alone into a fresh venv, and the tests run the
installed ``jettison`` from an unrelated folder, as a user who does not own the install (when the
suite runs as root), with the install's files made read-only.

An editable install hides packaging mistakes (a wheel once shipped without ``core.fused`` and
``api.routers``), so nothing here imports from the checkout.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pwd
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pyarrow.parquet as pq
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
# the Dockerfile's two RUN commands, with its /wheels folder; the test runs them as written, less
# --no-cache-dir (the image drops pip's cache to stay small; here it saves the same downloads)
BUILD = "pip install --no-cache-dir build && python -m build --wheel --outdir /wheels ."
INSTALL = "pip install --no-cache-dir /wheels/*.whl"
USER = "jettison-install-test"
TOP = ("core", "scenario", "campaign", "workers", "service", "api", "jettison")


@dataclass
class Install:
    base: Path
    wheel: Path
    venv: Path
    site: Path
    home: Path
    uid: int | None

    def env(self, **extra: str) -> dict[str, str]:
        keep = {k: v for k, v in os.environ.items()
                if k not in ("PYTHONPATH", "VIRTUAL_ENV", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "JETTISON_API_TOKEN")
                and not k.startswith("JETTISON_")}
        return {**keep, "HOME": str(self.home), "PATH": f"{self.venv / 'bin'}:{os.environ['PATH']}", **extra}

    def run(self, *cmd: str, cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess:
        return subprocess.run(list(cmd), cwd=cwd or self.home, env=self.env(**env), capture_output=True, text=True,
                              timeout=600, user=self.uid, group=self.uid and pwd.getpwuid(self.uid).pw_gid)

    def files(self) -> list[str]:
        return sorted(str(p.relative_to(self.site)) for p in self.site.rglob("*"))


def sources(dest: Path) -> None:
    """The files ``COPY . .`` takes into the build stage: the checkout less what git ignores."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split("\0")
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)


def shell(command: str, wheels: Path, venv: Path, cwd: Path) -> None:
    command = command.replace("/wheels", str(wheels)).replace(" --no-cache-dir", "")
    env = {**os.environ, "PATH": f"{venv / 'bin'}:{os.environ['PATH']}"}
    env.pop("PYTHONPATH", None)
    done = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, f"{command}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


def test_the_tested_commands_are_the_dockerfiles():
    docker = (ROOT / "Dockerfile").read_text()
    assert f"RUN {BUILD}" in docker and f"RUN {INSTALL}" in docker
    assert docker.index("\nUSER jettison") < docker.index("\nRUN jettison warmup")     # the user's own cache
    final = docker.split("\nFROM ")[-1]            # the image's own stage holds no source folder
    assert "COPY --from=build /wheels /wheels" in final and "COPY . ." not in final
    assert "\nUSER jettison" in final


def other_user() -> int | None:
    """A user who does not own the install, as in the image (root here can make one), or None."""
    if os.geteuid() != 0 or not shutil.which("useradd"):
        return None
    try:
        return pwd.getpwnam(USER).pw_uid
    except KeyError:
        subprocess.run(["useradd", "--no-create-home", USER], check=True)
        return pwd.getpwnam(USER).pw_uid


def interpreter(uid: int | None) -> str:
    """A Python >= 3.11 that user ``uid`` may run: this one, else the system's (this one may live
    in root's home folder, which other users cannot enter)."""
    for candidate in filter(None, (sys.executable, "/usr/bin/python3", shutil.which("python3"))):
        try:
            if subprocess.run([candidate, "-c", "import sys, venv; assert sys.version_info >= (3, 11)"],
                              capture_output=True, user=uid).returncode == 0:
                return candidate
        except OSError:
            continue
    pytest.skip("no Python >= 3.11 that the test user may run")


def build() -> Path:
    """The wheel of a clean copy of the sources, installed alone into a fresh venv, read-only, with
    a home for the test user: the folder that holds them, outside pytest's temporary folders,
    which only their owner may enter."""
    base = Path(tempfile.mkdtemp(prefix="jettison-install-"))
    base.chmod(0o755)
    src, wheels, home = base / "src", base / "wheels", base / "home"
    try:
        for d in (src, wheels, home):
            d.mkdir()
        sources(src)
        subprocess.run([sys.executable, "-m", "venv", base / "build-venv"], check=True)
        shell(BUILD, wheels, base / "build-venv", src)
        uid = other_user()
        venv = base / "venv"
        subprocess.run([interpreter(uid), "-m", "venv", venv], check=True)
        shell(INSTALL, wheels, venv, base)
        if uid is not None:
            os.chown(home, uid, pwd.getpwuid(uid).pw_gid)
        for p in [site_of(venv), *site_of(venv).rglob("*")]:   # a read-only install, as a wheel in a system folder
            p.chmod(stat.S_IMODE(p.lstat().st_mode) & ~0o222) if not p.is_symlink() else None
        # the image's build step: the kernel compiled into the user's cache, said as it compiles
        warm = subprocess.run([str(venv / "bin" / "jettison"), "warmup"], cwd=home, capture_output=True, text=True,
                              timeout=1200, user=uid, group=uid and pwd.getpwuid(uid).pw_gid,
                              env={**{k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR",
                                                                                     "XDG_CACHE_HOME")},
                                   "HOME": str(home)})
        (base / "warmup.txt").write_text(f"{warm.returncode}\n{warm.stdout}{warm.stderr}")
    except BaseException:
        remove(base)
        raise
    return base


def site_of(venv: Path) -> Path:
    return next((venv / "lib").glob("python*/site-packages"))


def remove(base: Path) -> None:
    if (base / "venv").is_dir():
        for p in [site_of(base / "venv"), *site_of(base / "venv").rglob("*")]:
            if not p.is_symlink():
                p.chmod(stat.S_IMODE(p.lstat().st_mode) | 0o200)
    shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="session")
def installed(tmp_path_factory):
    """One install for the run. The test processes of pytest-xdist share it: the first to need it
    builds it under a lock while the others wait (the build takes about a minute; the kernel is
    compiled by the first tests in the install's home), and the last to finish removes it."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    shared = tmp_path_factory.getbasetemp().parent if worker else tmp_path_factory.getbasetemp()
    where, users = shared / "install-path", shared / "install-users"
    me = users / (worker or "main")
    with locked(shared / "install.lock"):
        if not where.is_file():          # none yet, or removed by the last user before this one
            where.write_text(str(build()))
        base = Path(where.read_text())
        users.mkdir(exist_ok=True)
        me.touch()
    try:
        yield Install(base, next((base / "wheels").glob("*.whl")), base / "venv", site_of(base / "venv"),
                      base / "home", other_user())
    finally:
        with locked(shared / "install.lock"):
            me.unlink()
            if not any(users.iterdir()):
                remove(base)
                where.unlink()


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Held by one test process at a time."""
    with open(path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def test_wheel_holds_every_package_and_the_examples_and_nothing_generic(installed):
    names = zipfile.ZipFile(installed.wheel).namelist()
    packages = {str(p.parent.relative_to(ROOT)).replace("/", ".") for top in TOP for p in (ROOT / top).rglob("__init__.py")}
    assert {"core.fused", "api.routers", "jettison.examples"} <= packages
    for package in packages:
        assert f"{package.replace('.', '/')}/__init__.py" in names, f"wheel lacks {package}"
    examples = sorted(p.name for p in (ROOT / "jettison" / "examples").glob("*.yaml"))
    assert examples and all(f"jettison/examples/{e}" in names for e in examples)
    assert "jettison/examples/ground_test_measured.csv" in names      # `jettison calibrate` in the README
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == set(TOP), f"top-level names in the wheel: {sorted(tops)}"


def test_warmup_compiles_once_and_runs_find_it(installed):
    """The image's ``jettison warmup`` on a fresh install compiles the kernel, saying so; a run after
    it loads the cache and says nothing of compiling."""
    code, _, said = (installed.base / "warmup.txt").read_text().partition("\n")
    assert code == "0", said
    assert "compiling the simulation kernel (once per installation" in said and "done in" in said
    assert "simulation kernel compiled; cached in" in said
    installed.run("jettison", "examples", "--out", "ex")
    done = installed.run("jettison", "run", "ex/stage_skirt.yaml", "-n", "10", "--workers", "1", "--out", "warm")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "compiling" not in done.stderr and "P(recontact" in done.stdout


def test_examples_and_a_campaign_from_an_unrelated_folder(installed):
    before = installed.files()
    done = installed.run("jettison", "examples", "--out", "ex")
    assert done.returncode == 0, done.stderr
    assert (installed.home / "ex" / "stage_skirt.yaml").is_file()
    done = installed.run("jettison", "run", "ex/stage_skirt.yaml", "-n", "60", "--chunk-size", "30",
                         "--workers", "1", "--out", "campaign")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert "P(recontact" in done.stdout
    samples = pq.read_table(installed.home / "campaign" / "samples.parquet")
    assert samples.num_rows == 60 and samples.column("sample").to_pylist() == list(range(60))
    # the README's calibration command, on the written examples
    done = installed.run("jettison", "calibrate", "ex/ground_test.yaml", "ex/ground_test_measured.csv",
                         "--param", "bodies.vehicle.mass", "--param", "forces.pusher.force_vs_extension.force[0]",
                         "--out", "calibration")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    fitted = pq.read_table(installed.home / "calibration" / "calibration.parquet").column("fitted").to_pylist()
    assert abs(fitted[0] - 1230.0) < 3.0 and abs(fitted[1] - 7.6e4) < 300.0     # the values the file was made with
    assert installed.files() == before                 # nothing written into the install
    caches = list((installed.home / ".cache" / "jettison").glob("kernel-*/**/*.nbi"))
    assert caches, "the kernel was not cached in the user's cache folder"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_service_path_from_the_install(installed):
    """serve, submit and wait, download, and a table read back, all from the installed commands."""
    installed.run("jettison", "examples", "--out", "ex")
    # stage_skirt, not payload_kickoff: the campaign reruns a sample on the numpy path for its
    # histories, and payload_kickoff's 10 s weld hold takes minutes there
    doc = yaml.safe_load((installed.home / "ex" / "stage_skirt.yaml").read_text())
    doc["sampling"] = {**doc.get("sampling", {}), "samples": 40, "seed": 3}
    scenario = installed.home / "small.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    os.chmod(scenario, 0o644)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = installed.env(JETTISON_DATA_DIR=str(installed.home / "data"), JETTISON_WORKERS="1",
                        JETTISON_API_TOKEN="install-test")
    log = installed.base / "serve.log"
    with open(log, "w") as out:
        server = subprocess.Popen(["jettison", "serve", "--port", str(port)], cwd=installed.home, env=env,
                                  stdout=out, stderr=subprocess.STDOUT, user=installed.uid,
                                  group=installed.uid and pwd.getpwuid(installed.uid).pw_gid)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{url}/healthz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.5)
        else:
            pytest.fail("the installed service did not come up:\n" + log.read_text()[-3000:])
        done = installed.run("jettison", "submit", "small.yaml", "--server", url, "--wait",
                             JETTISON_API_TOKEN="install-test")
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:] + log.read_text()[-3000:]
        cid = done.stdout.split()[1]
        done = installed.run("jettison", "download", cid, "--server", url, "--out", "dl",
                             JETTISON_API_TOKEN="install-test")
        assert done.returncode == 0, done.stderr
        table = pq.read_table(installed.home / "dl" / "samples.parquet")
        assert table.num_rows == 40 and set(table.column("status").to_pylist()) <= {"ok", "failed"}
        assert pq.read_table(installed.home / "dl" / "summary.parquet").num_rows > 0
    finally:
        server.terminate()
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
