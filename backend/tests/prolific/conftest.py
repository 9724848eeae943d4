from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import update

from natprog.api.main import create_app
from natprog.db import make_engine, session_factory
from natprog.db.models import StudySession
from tests.api.conftest import ADMIN, make_settings
from tests.dbs import backends, clear, fresh_database
from tests.prolific.fake_prolific import TOKEN, FakeProlific, State


@pytest.fixture(scope="session")
def fake() -> Iterator[FakeProlific]:
    server = FakeProlific().start()
    yield server
    server.stop()


@pytest.fixture(scope="session", params=backends())
def prolific_db(request, tmp_path_factory) -> Iterator[str]:
    yield from fresh_database(request.param, tmp_path_factory.mktemp(f"prolific-{request.param}"))


@pytest.fixture(scope="session")
def prolific_server(prolific_db, fake) -> Iterator[TestClient]:
    settings = make_settings(
        prolific_db,
        NATPROG_PROLIFIC_TOKEN=TOKEN,
        NATPROG_PROLIFIC_API_URL=fake.url,
        NATPROG_PROLIFIC_POLL_SECONDS=3600,  # the tests poll when they mean to
        NATPROG_PROLIFIC_BACKOFF=0.01,
        NATPROG_PROLIFIC_CURRENCY="GBP",
    )
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture
def app(prolific_server, prolific_db, fake) -> TestClient:
    clear(prolific_db)
    fake.state.__dict__.update(State().__dict__)
    return prolific_server


class Study:
    """An experiment on the fake Prolific, with the participant's and Prolific's sides."""

    def __init__(self, app: TestClient, fake: FakeProlific, db_url: str, experiment_id: str):
        self.app, self.fake, self.db_url, self.id = app, fake, db_url, experiment_id
        self.study_id = ""

    def admin(self, method: str, path: str, **kw: Any) -> httpx.Response:
        return self.app.request(
            method, f"/api/admin/experiments/{self.id}{path}", headers=ADMIN, **kw
        )

    def publish(self, draft: bool = False) -> dict[str, Any]:
        r = self.admin("POST", "/prolific/publish", json={"draft": draft})
        assert r.status_code == 200, r.text
        self.study_id = r.json()["study_id"]
        return r.json()

    def sync(self) -> dict[str, Any]:
        r = self.admin("POST", "/prolific/sync")
        assert r.status_code == 200, r.text
        return r.json()

    def remote(self) -> dict[str, Any]:
        return next(
            s
            for s in httpx.get(f"{self.fake.url}/fake/state").json()["studies"]
            if s["id"] == self.study_id
        )

    def join(self, pid: str) -> tuple[str, dict[str, Any]]:
        """A participant takes a place on Prolific and follows the study link into the app."""
        joined = self.fake.join(self.study_id, pid)
        query = dict(httpx.URL(joined["url"]).params)
        r = self.app.post(f"/api/experiments/{self.id}/enter", json=query)
        assert r.status_code == 200, r.text
        return joined["submission_id"], r.json()

    def complete(self, entry: dict[str, Any], built: list[str]) -> dict[str, Any]:
        headers = {"Authorization": f"Bearer {entry['token']}"}
        for phase in ("instructions", "task", "questionnaire"):
            body = {"phase": phase, "agree": True} if phase == "instructions" else {"phase": phase}
            r = self.app.post("/api/session/phase", json=body, headers=headers)
            assert r.status_code == 200, r.text
        engine = make_engine(self.db_url)
        with session_factory(engine)() as db:
            db.execute(
                update(StudySession)
                .where(StudySession.id == entry["session_id"])
                .values(built=built)
            )
            db.commit()
        engine.dispose()
        r = self.app.post("/api/session/finish", json={"answers": {}}, headers=headers)
        assert r.status_code == 200, r.text
        return r.json()

    def deliver(self) -> list[dict[str, Any]]:
        """Deliver the webhooks the fake has queued, through the app."""
        answers: list[dict[str, Any]] = []

        def send(url: str, headers: dict[str, str], body: bytes) -> None:
            r = self.app.post(httpx.URL(url).path, content=body, headers=headers)
            assert r.status_code == 200, r.text
            answers.append(r.json())

        self.fake.flush(send)
        return answers


@pytest.fixture
def study(app, fake, prolific_db) -> Callable[..., Study]:
    def make(batches: int = 1, generations: int = 2, **config: Any) -> Study:
        body = {
            "name": "prolific test",
            "conditions": ["np"],
            "generations": generations,
            "proposer": "naive",
            "bonus_per_goal": 0.5,
            **config,
        }
        r = app.post("/api/admin/experiments", json=body, headers=ADMIN)
        assert r.status_code == 201, r.text
        exp = r.json()["id"]
        r = app.post(
            f"/api/admin/experiments/{exp}/launch", json={"batches": batches}, headers=ADMIN
        )
        assert r.status_code == 200, r.text
        return Study(app, fake, prolific_db, exp)

    return make
