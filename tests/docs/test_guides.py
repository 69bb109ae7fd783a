"""The guides run as written: their commands in a fresh folder, their quoted output checked.

A guide's ```` ```yaml title="FILE" ```` block is written to FILE; in a ```` ```console ````
block a line ``$ command`` (continued by a trailing backslash) runs in bash, and the lines after
it, up to the next command, must appear in its output, in that order (``...`` stands for lines
not quoted). A command ending in ``&`` runs in the background, a server whose ``--port`` is
waited for, and is stopped at the end. ``>>>`` examples (the Python API guide) run as doctests.
So a number in a guide is what the code prints today.
"""

from __future__ import annotations

import contextlib
import doctest
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"
CONSOLE_GUIDES = ["getting-started.md", "guides/first-scenario.md", "guides/ground-test.md", "guides/rare-events.md",
                  "guides/launcher.md", "guides/service.md", "guides/dask-cluster.md"]
_BLOCK = re.compile(r"^```(\w+)([^\n]*)\n(.*?)^```", re.S | re.M)


def blocks(text: str) -> list[tuple[str, str, str]]:
    """(language, info after it, body) of every fenced block."""
    return [(m.group(1), m.group(2), m.group(3)) for m in _BLOCK.finditer(text)]


def commands(body: str) -> list[tuple[str, list[str]]]:
    """A console block's commands, each with the output lines quoted after it."""
    out: list[tuple[str, list[str]]] = []
    lines = body.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            cmd = line[2:]
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd[:-1].rstrip() + " " + lines[i].strip()
            out.append((cmd, []))
        elif out and line.strip():
            out[-1][1].append(line.rstrip())
        i += 1
    return out


def shown_in_order(expected: list[str], output: str) -> str | None:
    """None when every expected line (``...`` aside) is in a line of ``output``, in order; else the
    first missing. Inside a line, ``...`` stands for any text (an id, a count of workers)."""
    got = [line.rstrip() for line in output.splitlines()]
    at = 0
    for want in expected:
        if want.strip() == "...":
            continue
        pattern = re.compile(".*".join(re.escape(part) for part in want.strip().split("...")))
        while at < len(got) and not pattern.search(got[at]):
            at += 1
        if at == len(got):
            return want
        at += 1
    return None


def _env(tmp: Path) -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)
    keep = {k: v for k, v in os.environ.items() if not k.startswith("JETTISON_")}
    return {**keep, "PATH": f"{bin_dir}:{keep.get('PATH', '')}", "COLUMNS": "100"}


def _wait_for(cmd: str, server: subprocess.Popen, log: Path) -> None:
    """Until a background server answers: ``jettison serve`` on its /healthz, another (a dask
    scheduler) on its ``--port``; one without a port (a dask worker) is not waited for."""
    port = re.search(r"--port (\d+)", cmd)
    if not port:
        return
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert server.poll() is None, f"{cmd} exited:\n{log.read_text()[-3000:]}"
        try:
            if "jettison serve" in cmd:
                if httpx.get(f"http://127.0.0.1:{port.group(1)}/healthz", timeout=2).status_code == 200:
                    return
            else:
                socket.create_connection(("127.0.0.1", int(port.group(1))), timeout=2).close()
                return
        except (httpx.HTTPError, OSError):
            time.sleep(0.5)
    pytest.fail(f"{cmd} did not come up:\n{log.read_text()[-3000:]}")


@pytest.mark.parametrize("guide", CONSOLE_GUIDES)
def test_a_guide_runs_as_written(guide, tmp_path):
    text = (DOCS / guide).read_text()
    env = _env(tmp_path)
    background: list[subprocess.Popen] = []
    ran = 0
    try:
        for lang, info, body in blocks(text):
            title = re.search(r'title="([^"]+)"', info)
            if title and lang in ("yaml", "json", "python", "csv"):
                (tmp_path / title.group(1)).parent.mkdir(parents=True, exist_ok=True)
                (tmp_path / title.group(1)).write_text(body)
            if lang != "console":
                continue
            for cmd, expected in commands(body):
                ran += 1
                if cmd.rstrip().endswith("&"):
                    log = tmp_path / f"background-{len(background)}.log"
                    with open(log, "w") as out:
                        proc = subprocess.Popen(["bash", "-c", cmd.rstrip().rstrip("&")], cwd=tmp_path, env=env,
                                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
                    background.append(proc)
                    _wait_for(cmd, proc, log)
                    continue
                done = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True, timeout=600)     # in the order printed
                output = done.stdout
                assert done.returncode == 0, f"{guide}: `{cmd}` exited {done.returncode}:\n{output[-3000:]}"
                missing = shown_in_order(expected, output)
                assert missing is None, f"{guide}: `{cmd}` did not print\n  {missing}\nit printed:\n{output[-4000:]}"
    finally:
        for proc in background:          # the whole session: a server and what it started
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
    assert ran, f"{guide} has no command to run"


def test_the_python_guide_runs_as_a_doctest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for key in [k for k in os.environ if k.startswith("JETTISON_")]:
        monkeypatch.delenv(key)
    result = doctest.testfile(str(DOCS / "guides" / "python-api.md"), module_relative=False, report=True,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 5 and result.failed == 0, result


def test_commands_are_parsed_with_their_output():
    body = "$ jettison run a.yaml \\\n    -n 4\nline one\n...\n$ ls\n"
    assert commands(body) == [("jettison run a.yaml -n 4", ["line one", "..."]), ("ls", [])]
    assert shown_in_order(["b", "...", "d"], "a\nb\nc\nd\n") is None
    assert shown_in_order(["d", "b"], "a\nb\nc\nd\n") == "b"
    assert shown_in_order(['{"id":"...","status":"queued"...'], '{"id":"ab12","status":"queued","links":{}}') is None
