"""A real `natprog serve` process for the fault-injection tests: started, killed with
SIGKILL (no shutdown code runs: as a power cut or the OOM killer), and started again on the
same database."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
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
    def __init__(self, url: str, workdir: Path, *, workers: int = 2) -> None:
        self.url = url
        self.workdir = workdir
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            "DATABASE_URL": url,
            "NATPROG_ADMIN_TOKEN": ADMIN_TOKEN,
            "NATPROG_WORKERS": str(workers),
            "NATPROG_EMBEDDINGS": "0",
            "NATPROG_PUBLIC_URL": self.base,
            "NATPROG_DATA_DIR": str(workdir / "data"),
        }
        self.proc: subprocess.Popen[bytes] | None = None
        self.starts = 0

    def start(self, timeout: float = 60.0) -> None:
        self.starts += 1
        log = (self.workdir / f"server-{self.starts}.log").open("wb")
        cmd = [str(NATPROG), "serve", "--migrate", "--host", "127.0.0.1", "--port", str(self.port)]
        self.proc = subprocess.Popen(
            cmd,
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

    def log(self) -> str:
        path = self.workdir / f"server-{self.starts}.log"
        return "\n".join(path.read_text(errors="replace").splitlines()[-30:])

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
