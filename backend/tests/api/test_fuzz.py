"""Schemathesis against the real server on SQLite and Postgres (issue 8): every operation
of the OpenAPI, fed generated valid and invalid input, without a token, as the experimenter
and as a participant in a live session. No answer may be a server error, and every status code
must be one the schema documents. About two minutes in all, with a fixed seed.

The server runs with the admin-failure and event rate limits lifted: fuzzing sends
thousands of wrong tokens and events from one address, and a 429 would only hide the
operations behind it (the limits have tests of their own in test_limits.py).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.dbs import backends, fresh_database
from tests.live_server import LiveServer

ADMIN_TOKEN = "fuzz-admin"
CHECKS = "not_a_server_error,status_code_conformance"
# Seconds of fuzzing per identity and database: about two minutes in all.
BUDGET = {
    "sqlite": {"none": 10, "admin": 20, "participant": 20},
    "postgres": {"none": 8, "admin": 15, "participant": 15},
}
IDENTITIES = ("none", "admin", "participant")
NO_LIMITS = {
    "NATPROG_ADMIN_FAILURES": "1000000",
    "NATPROG_EVENT_BURST": "1000000",
    "NATPROG_EVENT_BURST_BYTES": "1000000000",
}


@pytest.fixture(scope="module", params=backends())
def live_server(request, tmp_path_factory) -> Iterator[tuple[str, str]]:
    tmp = tmp_path_factory.mktemp("fuzz")
    for url in fresh_database(request.param, tmp):
        server = LiveServer(url, tmp, workers=1, admin_token=ADMIN_TOKEN, env=NO_LIMITS)
        try:
            server.start()
            yield request.param, server.base
        finally:
            server.stop()


def _participant_token(base: str) -> str:
    """A participant in a live DP session, so the participant operations do real work."""
    admin = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
    body = {"name": "fuzz", "conditions": ["dp"], "generations": 3, "proposer": "naive"}
    exp = httpx.post(f"{base}/api/admin/experiments", json=body, headers=admin).json()["id"]
    httpx.post(f"{base}/api/admin/experiments/{exp}/launch", json={"batches": 1}, headers=admin)
    entry = httpx.post(
        f"{base}/api/experiments/{exp}/enter",
        json={"PROLIFIC_PID": "fuzzer", "STUDY_ID": "s", "SESSION_ID": "x"},
    ).json()
    token = entry["token"]
    headers = {"Authorization": f"Bearer {token}"}
    httpx.post(
        f"{base}/api/session/phase", json={"phase": "instructions", "agree": True}, headers=headers
    )
    httpx.post(f"{base}/api/session/phase", json={"phase": "task"}, headers=headers)
    return token


@pytest.mark.parametrize("who", IDENTITIES)
def test_schemathesis_finds_no_server_error(live_server, who: str, tmp_path) -> None:
    kind, base = live_server
    budget = BUDGET[kind][who]
    token = {"none": None, "admin": ADMIN_TOKEN}.get(who) or (
        _participant_token(base) if who == "participant" else None
    )
    command = [
        str(Path(sys.executable).with_name("schemathesis")),
        "run",
        f"{base}/openapi.json",
        "--checks", CHECKS,
        "--max-time", str(budget),
        "--workers", "1",
        "--seed", "8",
        "--request-timeout", "60",  # the first results call imports the analysis stack
        "--phases", "examples,coverage,fuzzing",
        "--report", "junit",
        "--report-dir", str(tmp_path),
    ]  # fmt: skip
    if token:
        command += ["-H", f"Authorization: Bearer {token}"]
    run = subprocess.run(
        command, capture_output=True, text=True, timeout=budget + 120,
        env={**os.environ, "SCHEMATHESIS_HOOKS": ""}, cwd=tmp_path,  # its cache goes there
    )  # fmt: skip
    summary = run.stdout[-6000:]
    assert run.returncode == 0, summary
    assert "Server error" not in run.stdout, summary
