"""A real `natprog serve` process, for the tests that need one (fault injection, fuzzing, the
server's own log): started, stopped, or killed with SIGKILL (no shutdown code runs: as a
power cut or the OOM killer) and started again on the same database."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from contextlib import suppress
from pathlib import Path

import httpx
import psutil

NATPROG = Path(sys.executable).with_name("natprog")
ADMIN_TOKEN = "fault-admin-token"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """`natprog serve --migrate` on `url` with its data and logs in `workdir`.

    `admin_token=None` leaves the server to make its own token (in `data_dir`); `env` adds
    or overrides settings, `args` adds options to `natprog serve` (e.g. `--demo`)."""

    def __init__(
        self,
        url: str,
        workdir: Path,
        *,
        workers: int = 2,
        admin_token: str | None = ADMIN_TOKEN,
        env: dict[str, str] | None = None,
        args: Sequence[str] = (),
    ) -> None:
        self.url = url
        self.workdir = workdir
        self.data_dir = workdir / "data"
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.args = list(args)
        self.env = {
            **os.environ,
            "DATABASE_URL": url,
            "NATPROG_WORKERS": str(workers),
            "NATPROG_EMBEDDINGS": "0",
            "NATPROG_PUBLIC_URL": self.base,
            "NATPROG_DATA_DIR": str(self.data_dir),
            **(env or {}),
        }
        if admin_token is None:
            self.env.pop("NATPROG_ADMIN_TOKEN", None)
        else:
            self.env["NATPROG_ADMIN_TOKEN"] = admin_token
        self.proc: subprocess.Popen[bytes] | None = None
        self.starts = 0

    def start(self, timeout: float = 60.0) -> None:
        self.starts += 1
        cmd = [str(NATPROG), "serve", "--migrate", "--host", "127.0.0.1", "--port", str(self.port)]
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(
                [*cmd, *self.args],
                cwd=self.workdir,
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"the server exited:\n{self.log()}"
            with suppress(httpx.HTTPError):
                if httpx.get(f"{self.base}/api/health", timeout=2).status_code == 200:
                    return
            time.sleep(0.1)
        raise AssertionError(f"the server was not healthy after {timeout} s:\n{self.log()}")

    @property
    def log_path(self) -> Path:
        """The output of the latest start."""
        return self.workdir / f"server-{self.starts}.log"

    def log(self) -> str:
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-30:])

    def workers(self) -> list[psutil.Process]:
        assert self.proc is not None
        kids = psutil.Process(self.proc.pid).children(recursive=True)
        return [k for k in kids if "resource_tracker" not in " ".join(k.cmdline())]

    def kill(self) -> None:
        """SIGKILL to the server and everything it started (its process group)."""
        assert self.proc is not None
        with suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.kill()
