from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from natprog.api.main import create_app
from natprog.settings import Settings
from tests.dbs import backends, clear, fresh_database

ADMIN = {"Authorization": "Bearer admin-secret"}


@pytest.fixture(scope="session", params=backends())
def database_url(request, tmp_path_factory) -> Iterator[str]:
    yield from fresh_database(request.param, tmp_path_factory.mktemp(request.param))


def make_settings(url: str, **kw: Any) -> Settings:
    return Settings(
        DATABASE_URL=url,
        NATPROG_ADMIN_TOKEN="admin-secret",
        NATPROG_PUBLIC_URL="http://testserver",
        NATPROG_WORKERS=2,
        NATPROG_EMBEDDINGS=False,
        **kw,
    )


@pytest.fixture(scope="session")
def server(database_url) -> Iterator[TestClient]:
    """One running app (with its worker pool) per database for the whole session."""
    with TestClient(create_app(make_settings(database_url))) as client:
        yield client


@pytest.fixture
def client(server, database_url) -> TestClient:
    clear(database_url)
    return server


class Participant:
    """A participant's side of the API: the token, and shortcuts for what a session does."""

    def __init__(self, client: TestClient, experiment_id: str, pid: str) -> None:
        self.client = client
        self.pid = pid
        response = client.post(
            f"/api/experiments/{experiment_id}/enter",
            json={"PROLIFIC_PID": pid, "STUDY_ID": "study", "SESSION_ID": f"s-{pid}"},
        )
        assert response.status_code == 200, response.text
        self.entry = response.json()
        self.token = self.entry.get("token")
        self.headers = {"Authorization": f"Bearer {self.token}"}

    def get(self, path: str, **kw: Any):
        return self.client.get(path, headers=self.headers, **kw)

    def post(self, path: str, json: Any = None, **kw: Any):
        return self.client.post(path, json=json, headers=self.headers, **kw)

    def state(self) -> dict:
        response = self.get("/api/session")
        assert response.status_code == 200, response.text
        return response.json()

    def start_task(self) -> dict:
        assert (
            self.post("/api/session/phase", {"phase": "instructions", "agree": True}).status_code
            == 200
        )
        response = self.post("/api/session/phase", {"phase": "task"})
        assert response.status_code == 200, response.text
        return response.json()

    def wait_job(self, job_id: str, timeout: float = 60.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            job = self.get(f"/api/session/jobs/{job_id}").json()
            if job["status"] not in ("queued", "running"):
                return job
            time.sleep(0.05)
        raise AssertionError(f"job {job_id} still running after {timeout} s")


def launch_experiment(
    client: Any, body: dict[str, Any], batches: int, admin: dict[str, str] = ADMIN
) -> str:
    """Create an experiment of `body` and launch it with `batches`; its id. `client` is a
    TestClient or an httpx.Client with a base_url (a live server)."""
    response = client.post("/api/admin/experiments", json=body, headers=admin)
    assert response.status_code == 201, response.text
    experiment_id = response.json()["id"]
    launched = client.post(
        f"/api/admin/experiments/{experiment_id}/launch", json={"batches": batches}, headers=admin
    )
    assert launched.status_code == 200, launched.text
    return experiment_id


@pytest.fixture
def experiment(client) -> Callable[..., str]:
    def make(batches: int = 1, **config: Any) -> str:
        body = {
            "name": "test",
            "conditions": ["np"],
            "generations": 3,
            "proposer": "naive",
            **config,
        }
        return launch_experiment(client, body, batches)

    return make


@pytest.fixture
def participant(client) -> Callable[[str, str], Participant]:
    return lambda experiment_id, pid: Participant(client, experiment_id, pid)
