"""A dask cluster nobody else can use (SPEC 16): a dask client runs any code on the workers.

The local cluster listens on the loopback interface only (scheduler, workers, dashboard), read
from the kernel's own table of listening sockets; an external cluster with mutual TLS accepts a
client that holds a certificate signed by its CA and refuses one without, or with another CA's.
"""

import gc
import shutil
import socket
import subprocess
from pathlib import Path

import pytest
from distributed import Client
from distributed.security import Security

from tests.helpers import BIN, scheduler
from workers.cluster import connect


def listening() -> dict[int, set[str]]:
    """Port -> the local addresses a TCP socket listens on (IPv4 and IPv6), from /proc/net."""
    out: dict[int, set[str]] = {}
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            if state != "0A":                       # LISTEN
                continue
            addr, port = local.split(":")
            if width == 8:
                ip = socket.inet_ntoa(bytes.fromhex(addr)[::-1])
            else:
                ip = socket.inet_ntop(socket.AF_INET6, b"".join(bytes.fromhex(addr[i:i + 8])[::-1] for i in range(0, 32, 8)))
            out.setdefault(int(port, 16), set()).add(ip)
    return out


def port_of(address: str) -> int:
    return int(address.rsplit(":", 1)[1])


def test_local_cluster_listens_on_loopback_only():
    with connect(n_workers=1) as client:
        info = client.scheduler_info()
        ports = [port_of(client.scheduler.address), *(port_of(w) for w in info["workers"])]
        ports += [p for p in info["services"].values()]            # the dashboard / HTTP routes
        table = listening()
        for port in ports:
            assert table.get(port) and table[port] <= {"127.0.0.1", "::1"}, (port, table.get(port))


def refused_without_certificate(port: int, ca: Path) -> bool:
    """A TLS client that trusts the cluster's CA but shows no certificate of its own: the
    scheduler ends the connection (at the handshake, or with TLS 1.3 at the first read)."""
    import ssl
    ctx = ssl.create_default_context(cafile=str(ca))
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=10) as raw, \
                ctx.wrap_socket(raw, server_hostname="127.0.0.1") as conn:
            conn.sendall(b"\0" * 8)
            return conn.recv(1) == b""
    except (ssl.SSLError, ConnectionError):
        return True


def make_ca(folder: Path, name: str) -> tuple[Path, Path, Path]:
    """A CA and a certificate it signs for 127.0.0.1 (used by both ends, as dask's mutual TLS does)."""
    folder.mkdir()
    ca, ca_key, key, csr, cert, ext = (folder / n for n in ("ca.pem", "ca.key", "key.pem", "req.csr", "cert.pem", "ext.cnf"))
    ext.write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")

    def ssl(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True)

    ssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", ca_key, "-out", ca, "-days", "2", "-subj", f"/CN={name}-ca")
    ssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", csr, "-subj", "/CN=localhost")
    ssl("x509", "-req", "-in", csr, "-CA", ca, "-CAkey", ca_key, "-CAcreateserial", "-out", cert, "-days", "2",
        "-extfile", ext)
    return ca, cert, key


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command to make certificates")
def test_external_cluster_with_mutual_tls_refuses_clients_without_the_certificate(tmp_path):
    ca, cert, key = make_ca(tmp_path / "ours", "jettison")
    other = make_ca(tmp_path / "theirs", "intruder")
    tls = ["--tls-ca-file", ca, "--tls-cert", cert, "--tls-key", key]
    address, first = scheduler("--protocol", "tls", *tls, scheme="tls")
    port = int(address.rsplit(":", 1)[1])
    procs = [first]
    try:
        procs.append(subprocess.Popen([BIN / "dask", "worker", address, "--nthreads", "1", "--no-dashboard",
                                       "--host", "127.0.0.1", *tls], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with connect(address, tls=(ca, cert, key)) as client:
            client.wait_for_workers(1, timeout=60)
            assert client.submit(pow, 2, 10).result(timeout=60) == 1024
        # A client that failed to start is closed by its __del__, and once the garbage collector ran
        # it inside the next client's start, which holds the lock that close waits for (dask
        # 2026.11: LoopRunner's class-wide lock): the suite hung. Each is collected at once here.
        with pytest.raises(TypeError, match="TLS expects"):      # no TLS settings at all: dask won't try
            Client(address, timeout="5s")
        gc.collect()
        assert refused_without_certificate(port, ca)           # TLS, the right CA, no client certificate
        with pytest.raises((OSError, TimeoutError)):            # plain TCP to the TLS port
            Client(f"tcp://127.0.0.1:{port}", timeout="5s")
        gc.collect()
        intruder = Security(tls_ca_file=str(other[0]), tls_client_cert=str(other[1]), tls_client_key=str(other[2]),
                            require_encryption=True)
        with pytest.raises((OSError, TimeoutError)):            # a certificate of another CA
            Client(address, timeout="5s", security=intruder)
        gc.collect()
    finally:
        for p in reversed(procs):
            p.kill()
            p.wait(30)


def test_tls_settings_need_all_three_files(tmp_path):
    from service.settings import Settings
    assert Settings(data_dir=tmp_path).dask_tls is None
    with pytest.raises(ValueError, match="missing JETTISON_DASK_TLS_KEY"):
        _ = Settings(data_dir=tmp_path, dask_tls_ca_file=tmp_path / "ca", dask_tls_cert=tmp_path / "c").dask_tls


def test_the_local_cluster_refuses_a_local_process_without_its_certificate():
    """Loopback keeps other machines out, not the other users of this one: the local cluster speaks
    TLS with a certificate made for it alone, so a plain TCP client and a TLS client without the
    certificate are refused, while the cluster's own client computes."""
    from distributed import Client
    with connect(n_workers=1) as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        assert client.submit(sum, [1, 2]).result() == 3
        with pytest.raises(Exception):         # noqa: B017 - dask raises OSError or TimeoutError by protocol
            Client(address.replace("tls://", "tcp://"), timeout="3s")
        port = port_of(address)
        import ssl
        ctx = ssl.create_default_context()
        ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE      # accept any server, show no certificate
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=10) as raw, ctx.wrap_socket(raw) as conn:
                conn.sendall(b"\0" * 8)
                assert conn.recv(1) == b""
        except (ssl.SSLError, ConnectionError):
            pass
