"""The background poll: it runs only in the process that leads, and frees returned slots."""

from __future__ import annotations

import time

from natprog.db import make_engine, session_factory
from natprog.prolific.service import Poller
from tests.api.conftest import make_settings
from tests.prolific.fake_prolific import TOKEN


def _poller(prolific_db: str, fake, leads) -> tuple[Poller, object]:
    settings = make_settings(
        prolific_db,
        NATPROG_PROLIFIC_TOKEN=TOKEN,
        NATPROG_PROLIFIC_API_URL=fake.url,
        NATPROG_PROLIFIC_POLL_SECONDS=0.05,
        NATPROG_PROLIFIC_BACKOFF=0.01,
    )
    engine = make_engine(prolific_db)
    return Poller(settings, session_factory(engine), leads), engine


def _slot(s) -> dict:
    grid = s.app.get(
        f"/api/admin/experiments/{s.id}/grid", headers={"Authorization": "Bearer admin-secret"}
    )
    return grid.json()["chains"][0]["slots"][0]


def _wait(predicate, seconds: float = 5.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_the_leader_polls_and_frees_a_returned_slot_without_any_webhook(
    study, fake, prolific_db
) -> None:
    s = study()
    s.publish()
    sub, _ = s.join("PIDA")
    fake.set_status(sub, "RETURNED")
    fake.state.outbox.clear()  # no webhook arrives
    follower, engine_f = _poller(prolific_db, fake, lambda: False)
    follower.start()
    time.sleep(0.5)
    assert _slot(s)["status"] == "leased"  # a process that does not lead never polls
    follower.stop()
    leader, engine_l = _poller(prolific_db, fake, lambda: True)
    leader.start()
    try:
        assert _wait(lambda: _slot(s)["status"] == "open")
    finally:
        leader.stop()
        engine_f.dispose()
        engine_l.dispose()
