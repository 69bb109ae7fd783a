"""Slow and numerous clients against a real `jettison serve` under a real descriptor limit.

With `ulimit -n 256`, 300 connections that each send half a request and wait once made /healthz
time out and failed a running campaign with EMFILE (and wrote "Too many open files" 92,195
times). Now a request must arrive whole within JETTISON_READ_TIMEOUT, connections over the cap
are closed as they are accepted, and the log is rate-limited.
"""

import os
import socket
import subprocess
import time

import httpx

from tests.helpers import BIN, free_port, kickoff_campaign

TOKEN = "slow-token"


def test_slow_clients_neither_starve_the_service_nor_its_campaigns(tmp_path):
    port = free_port()
    log = tmp_path / "serve.log"
    env = {**os.environ, "JETTISON_DATA_DIR": str(tmp_path / "data"), "JETTISON_API_TOKEN": TOKEN,
           "JETTISON_WORKERS": "1", "JETTISON_READ_TIMEOUT": "2", "JETTISON_CHUNK_SIZE": "50"}
    with open(log, "w") as out:
        server = subprocess.Popen(["bash", "-c", f"ulimit -n 256 && exec {BIN / 'jettison'} serve --port {port}"],
                                  env=env, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    slow: list[socket.socket] = []     # the body-sending one last
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{url}/healthz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline and server.poll() is None, log.read_text()[-3000:]
            time.sleep(0.3)
        auth = {"Authorization": f"Bearer {TOKEN}"}
        cid = httpx.post(f"{url}/campaigns", json=kickoff_campaign(samples=300, t_end=0.1), headers=auth,
                         timeout=30).json()["id"]
        for _ in range(300):                        # more than the process has descriptors for
            try:
                s = socket.create_connection(("127.0.0.1", port), timeout=5)
                s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")        # and never the blank line
                slow.append(s)
            except OSError:
                break
        body = socket.create_connection(("127.0.0.1", port), timeout=10)
        slow.append(body)
        body.sendall(b"POST /scenarios/validate HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + TOKEN.encode()
                     + b"\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n" + b"{" * 10)
        start = time.monotonic()
        assert httpx.get(f"{url}/healthz", timeout=10).status_code == 200      # the cap left it room
        # every slow connection is closed by the server once its read deadline passes
        for s in slow:
            s.settimeout(10)
            try:
                assert s.recv(1024) == b""
            except ConnectionResetError:
                pass
        assert time.monotonic() - start < 8
        deadline = time.monotonic() + 180
        while (st := httpx.get(f"{url}/campaigns/{cid}", headers=auth, timeout=10).json())["status"] in ("queued", "running"):
            assert time.monotonic() < deadline
            time.sleep(0.3)
        assert st["status"] == "succeeded", st.get("error")
        text = log.read_text()
        assert len(text) < 200_000 and text.count("Too many open files") < 20
    finally:
        for s in slow:
            s.close()
        server.terminate()
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
