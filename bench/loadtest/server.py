"""The server under test: `natprog serve` on a fresh database, and seeding its library."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import httpx
import psutil

from api_setup import committed_rows
from loadtest.settings import ADMIN_TOKEN, NATPROG, PG_ADMIN, PG_URL
from natprog.systems.examples import explosive_library


def free_port() -> int:
    """A port that is free on loopback now (the server binds it a moment later)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def fresh_database(kind: str, workdir: Path) -> Iterator[str]:
    """A new, empty database of `kind` (the server migrates it), dropped or deleted afterwards.

    Postgres gets a uniquely named database so that two runs, or a crashed earlier run, never
    share one; it is dropped WITH (FORCE) in case a connection outlives the server.
    """
    if kind == "sqlite":
        yield f"sqlite:///{workdir / 'natprog.db'}"
        return
    import psycopg

    name = f"natprog_bench_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield PG_URL.format(name=name)
    finally:
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


class Server:
    """`natprog serve --migrate` in its own process group, its log in a file.

    Its own process group, so that Ctrl-C in this terminal reaches only this script, which
    then stops the server in order (SIGINT: uvicorn's graceful shutdown, which stops the
    worker pool) rather than everything dying at once.
    """

    def __init__(self, url: str, workdir: Path, *, workers: int, embeddings: bool) -> None:
        self.url = url
        self.workdir = workdir
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log_path = workdir / "server.log"
        self.env = {
            **os.environ,
            "DATABASE_URL": url,
            "NATPROG_ADMIN_TOKEN": ADMIN_TOKEN,
            "NATPROG_WORKERS": str(workers),
            "NATPROG_EMBEDDINGS": "1" if embeddings else "0",
            "NATPROG_PUBLIC_URL": self.base,
            "NATPROG_DATA_DIR": str(workdir / "data"),
        }
        self.proc: subprocess.Popen[bytes] | None = None
        # psutil objects, not pids: they remember the creation time, so a pid reused by
        # another process after the child exited is never signalled.
        self.seen_children: dict[int, psutil.Process] = {}
        self.db_name = None if url.startswith("sqlite") else url.rsplit("/", 1)[1]

    def start(self, timeout: float = 90.0) -> float:
        """Start and wait for /api/health to say ok; returns the seconds it took."""
        t0 = time.monotonic()
        cmd = ["serve", "--migrate", "--host", "127.0.0.1", "--port", str(self.port)]
        self.proc = self.spawn(cmd, self.log_path)
        return self.wait_ready(t0, timeout)

    def spawn(self, args: list[str], log_path: Path) -> subprocess.Popen[bytes]:
        """`natprog <args>` in a process group of its own, its output in `log_path`."""
        with log_path.open("wb") as log:
            return subprocess.Popen(
                [str(NATPROG), *args],
                cwd=self.workdir,  # ./data and anything relative stays in the temporary dir
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )

    def exited(self) -> str | None:
        """Why the run cannot go on (a process exited), or None."""
        assert self.proc is not None
        if self.proc.poll() is not None:
            return f"the server exited with {self.proc.returncode}"
        return None

    def healthy(self, health: dict[str, Any]) -> bool:
        """Whether /api/health's answer means ready."""
        return health.get("status") == "ok"

    def wait_ready(self, t0: float, timeout: float) -> float:
        """Poll /api/health until `healthy`; the seconds since `t0`."""
        deadline = t0 + timeout
        while time.monotonic() < deadline:
            if (why := self.exited()) is not None:
                raise RuntimeError(f"{why}:\n{self.tail()}")
            with suppress(httpx.HTTPError):
                r = httpx.get(f"{self.base}/api/health", timeout=2.0)
                if r.status_code == 200 and self.healthy(r.json()):
                    return time.monotonic() - t0
            time.sleep(0.2)
        raise RuntimeError(f"the server was not healthy after {timeout:.0f} s:\n{self.tail()}")

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def children(self) -> list[psutil.Process]:
        try:
            kids = psutil.Process(self.pid).children(recursive=True)
        except psutil.Error:
            return []
        for kid in kids:
            self.seen_children.setdefault(kid.pid, kid)
        return kids

    def tail(self, lines: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no server log)"

    def stop(self) -> None:
        """SIGINT and up to 10 s for a graceful exit; then SIGKILL to its process group; then
        any worker seen during the run that is still alive, by its pid."""
        if self.proc is None:
            return
        self.children()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                print("the server did not stop within 10 s of SIGINT: killing it", flush=True)
                with suppress(ProcessLookupError):
                    os.killpg(self.pid, signal.SIGKILL)
                self.proc.wait(5.0)
        left = [kid for kid in self.seen_children.values() if kid.is_running()]
        # The resource tracker and the workers exit on their own once the server has gone;
        # give them a moment before killing what is left.
        _, alive = psutil.wait_procs(left, timeout=3.0)
        for child in alive:
            print(f"killing leftover server child {child.pid}", flush=True)
            with suppress(psutil.Error):
                child.kill()


def explosive_entries() -> list[dict[str, Any]]:
    """natprog.systems.examples' explosive NP library, as committed library rows.

    Under the all-A book each simple item can be made "with a spare" of any other, so a
    search for bread, bed or clock never runs out of new states and runs until it is
    cancelled or times out: the long search a Cancel button is for.
    """
    out = []
    for i, entry in enumerate(explosive_library().entries):
        data = entry.to_json(i)
        data.pop("id", None)
        out.append(data)
    return out


def seed_library(url: str, session_id: int, entries: list[dict[str, Any]]) -> None:
    """Give a probe's chain a committed library, as if earlier generations had built it.

    Written straight into the database (the API has no way to do it, by design), the way
    backend/tests/api seed theirs.
    """
    from natprog.db import make_engine, session_factory
    from natprog.db.models import StudySession

    engine = make_engine(url)
    try:
        with session_factory(engine)() as db:
            session = db.get(StudySession, session_id)
            assert session is not None
            db.add_all(committed_rows(session, entries, system="np", generation=0))
            db.commit()
    finally:
        engine.dispose()


# -- what is measured -----------------------------------------------------------------------
