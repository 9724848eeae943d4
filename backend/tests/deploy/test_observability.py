"""`GET /metrics` (Prometheus) and JSON logs, on the real app."""

from __future__ import annotations

import json
import logging
import logging.config
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from fastapi.testclient import TestClient
from redis import Redis

from natprog.api.main import create_app
from natprog.cli.logging_config import uvicorn_log_config
from tests.api.conftest import ADMIN, make_settings
from tests.dbs import fresh_database


def sample(text: str, name: str, **labels: str) -> float | None:
    """The value of one sample in Prometheus text format, or None."""
    for line in text.splitlines():
        if not line.startswith(name + ("{" if labels else " ")) and line.split(" ")[0] != name:
            continue
        found = dict(re.findall(r'(\w+)="([^"]*)"', line.split(" ")[0]))
        if all(found.get(k) == v for k, v in labels.items()):
            return float(line.rsplit(" ", 1)[1])
    return None


def test_metrics_report_requests_by_route_and_the_study_state(tmp_path) -> None:
    url = next(fresh_database("sqlite", tmp_path))
    count = "natprog_http_request_duration_seconds_count"
    health = {"method": "GET", "route": "/api/health", "status": "2xx"}
    job = {"route": "/api/session/jobs/{job_id}", "status": "4xx"}
    # Refused by a middleware before any route: timed too (the timer is outermost).
    refused = {"method": "POST", "route": "unmatched", "status": "4xx"}
    with TestClient(create_app(make_settings(url))) as client:
        before = client.get("/metrics", headers=ADMIN).text  # this process's earlier tests
        for _ in range(3):
            assert client.get("/api/health").status_code == 200
        for job_id in ("nope", "other"):
            assert client.get(f"/api/session/jobs/{job_id}").status_code == 401
        not_json = {"content-type": "text/plain"}
        assert client.post("/api/session/events", content=b"x", headers=not_json).status_code == 415
        assert client.get("/metrics").status_code == 401  # the admin token is required
        response = client.get("/metrics", headers=ADMIN)
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/plain")
        text = response.text
    assert (sample(text, count, **health) or 0) - (sample(before, count, **health) or 0) == 3
    # By route template, not by path: every job id counts under one route.
    assert (sample(text, count, **job) or 0) - (sample(before, count, **job) or 0) == 2
    assert (sample(text, count, **refused) or 0) - (sample(before, count, **refused) or 0) == 1
    assert sample(text, "natprog_workers") == 2  # the local pool's
    assert sample(text, "natprog_queue_depth") == 0
    assert sample(text, "natprog_running_searches") == 0


def test_json_logs_are_one_object_per_line(capsys) -> None:
    config = uvicorn_log_config("json")
    assert config is not None and uvicorn_log_config("text") is None
    logging.config.dictConfig(config)
    try:
        logging.getLogger("natprog.test").warning("a search was lost: %s", "abc")
        try:
            raise ValueError("boom")
        except ValueError:
            logging.getLogger("uvicorn.error").exception("failed")
    finally:
        logging.config.dictConfig({"version": 1, "disable_existing_loggers": False})
    lines = [json.loads(line) for line in capsys.readouterr().err.splitlines()]
    assert lines[0]["message"] == "a search was lost: abc" and lines[0]["level"] == "WARNING"
    assert lines[0]["logger"] == "natprog.test" and "time" in lines[0]
    assert "ValueError: boom" in lines[1]["exception"]


def test_the_workers_log_json_lines_too(tmp_path) -> None:
    """`natprog worker` with NATPROG_LOG_FORMAT=json: RQ's own lines are JSON objects."""
    backend = Path(__file__).resolve().parents[2]
    queue = "redis://127.0.0.1:6379/3"  # a tests' database (see rq_fixtures.redis_db)
    Redis.from_url(queue).flushdb()
    log = tmp_path / "worker.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "natprog.cli", "worker", "--processes", "1"],
            cwd=backend,
            env=os.environ
            | {
                "NATPROG_QUEUE_URL": queue,
                "NATPROG_LOG_FORMAT": "json",
                "DATABASE_URL": f"sqlite:///{tmp_path / 'x.db'}",
            },
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            deadline = time.monotonic() + 30
            while b"Listening on" not in log.read_bytes() and b"listening" not in log.read_bytes():
                assert proc.poll() is None, log.read_text()
                assert time.monotonic() < deadline, log.read_text()
                time.sleep(0.2)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # the pool and its worker
            proc.wait(20)
    Redis.from_url(queue).flushdb()
    lines = [line for line in log.read_text().splitlines() if line.strip()]
    parsed = [json.loads(line) for line in lines]
    assert any("natprog-planner" in p["message"] for p in parsed), lines
