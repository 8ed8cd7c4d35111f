"""
A throw-away PostgreSQL server on a loopback port, for the distributed-Optuna tests.

Not pytest-postgresql (tried, 10.0): it runs initdb/pg_ctl as the current user with no option to
run them as another, and CI runs as root, which PostgreSQL refuses ("pg_ctl: cannot be run as root").
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path


def postgres_bin_dir() -> Path | None:
    """Debian's server binaries (``apt-get install postgresql``), or ``None`` when absent."""
    for candidate in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if Path(candidate, "initdb").exists() and Path(candidate, "pg_ctl").exists():
            return Path(candidate)
    initdb = shutil.which("initdb")
    return Path(initdb).parent if initdb else None


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def postgres_server() -> Iterator[str]:
    """
    Start ``initdb`` + ``pg_ctl`` in a fresh folder (as the ``postgres`` user when run as root: the
    server refuses root), listening on 127.0.0.1 only, trust authentication; yield its SQLAlchemy
    URL; stop the server and remove the folder afterwards.
    """
    bin_dir = postgres_bin_dir()
    assert bin_dir is not None, "PostgreSQL server binaries not found"
    # Not under pytest's tmp_path: that is private to root, and the server runs as postgres.
    folder = Path(tempfile.mkdtemp(prefix="gr2po-postgres-"))
    folder.chmod(0o755)
    data, sockets = folder / "data", folder / "sockets"
    data.mkdir(parents=True)
    sockets.mkdir()
    prefix: list[str] = []
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres")
        for path in (data, sockets):
            shutil.chown(path, "postgres")
        prefix = ["runuser", "-u", "postgres", "--"]
    port = _free_port()

    def run(*args: str) -> None:
        result = subprocess.run([*prefix, *args], capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"{args[0]} failed: {result.stdout}{result.stderr}")

    run(str(bin_dir / "initdb"), "-D", str(data), "--auth=trust", "-U", "postgres", "--no-sync")
    run(
        str(bin_dir / "pg_ctl"),
        "-D",
        str(data),
        "-l",
        str(folder / "server.log"),
        "-w",
        "-t",
        "60",
        "-o",
        f"-h 127.0.0.1 -p {port} -k {sockets} -c fsync=off -c max_connections=50",
        "start",
    )
    try:
        url = f"postgresql://postgres@127.0.0.1:{port}/postgres"  # the form docs/zoo.md documents
        deadline = time.time() + 30
        while time.time() < deadline:
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=1):
                break
            time.sleep(0.2)
        yield url
    finally:
        subprocess.run([*prefix, str(bin_dir / "pg_ctl"), "-D", str(data), "-m", "immediate", "stop"], capture_output=True)
        shutil.rmtree(folder, ignore_errors=True)
