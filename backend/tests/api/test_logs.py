"""The server's log holds no Prolific IDs and no admin token (issue 8, defect 10): checked
on the real `natprog serve --demo`, whose output is a file here, as under docker or systemd."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

from natprog.api.logs import scrub


def test_scrub_blanks_identifiers_and_keeps_the_rest() -> None:
    assert (
        scrub("/study/e1?PROLIFIC_PID=abc123&STUDY_ID=s9&SESSION_ID=x7&lang=de")
        == "/study/e1?PROLIFIC_PID=…&STUDY_ID=…&SESSION_ID=…&lang=de"
    )
    assert scrub("/api/health") == "/api/health"
    assert scrub("/x?prolific_pid=a&token=t") == "/x?prolific_pid=…&token=…"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_real_server_log_has_no_pid_and_no_admin_token(tmp_path: Path) -> None:
    port = _free_port()
    log = tmp_path / "server.log"
    env = {
        **os.environ,
        "DATABASE_URL": f"sqlite:///{tmp_path / 'natprog.db'}",
        "NATPROG_DATA_DIR": str(tmp_path),
        "NATPROG_EMBEDDINGS": "0",
        "NATPROG_WORKERS": "1",
    }
    env.pop("NATPROG_ADMIN_TOKEN", None)
    natprog = Path(sys.executable).with_name("natprog")
    with log.open("w") as out:
        server = subprocess.Popen(
            [str(natprog), "serve", "--migrate", "--demo", "--port", str(port)],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
        )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, log.read_text()
            assert server.poll() is None, log.read_text()
            time.sleep(0.2)
        r = httpx.get(f"{base}/study/e1?PROLIFIC_PID=pid5eCret42&STUDY_ID=st9&SESSION_ID=se77")
        assert r.status_code == 200
    finally:
        server.terminate()
        server.wait(timeout=30)
    text = log.read_text()
    token = (tmp_path / "admin_token").read_text().strip()
    assert "GET /study/e1?PROLIFIC_PID=…&STUDY_ID=…&SESSION_ID=… HTTP/1.1" in text, text
    assert "pid5eCret42" not in text and "se77" not in text
    assert token and token not in text
    assert f"admin token:     in {tmp_path / 'admin_token'}" in text
