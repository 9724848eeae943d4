"""The job watch (api/services.py `_watch_loop`) relays a stop asked elsewhere once per job.

Why: it looks at the process's jobs several times a second; it used to read every active
job's whole row each time and to tell the runner again at every look until the job ended
(with RQ, a Redis round trip each): 5–9% of an API process's CPU under issue 11's load.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from sqlalchemy import update

from natprog.api.services import Services
from natprog.db.models import PlannerJob

from .conftest import make_settings


class Watched:
    """The two runner calls the watch makes, recorded (the job itself has ended)."""

    def __init__(self, job_id: str, refuse: int = 0) -> None:
        self.job_id = job_id
        self.refuse = refuse  # how many cancels to refuse first (the runner could not reach it)
        self.cancels: list[str] = []

    def active(self) -> list[str]:
        return [self.job_id]

    def cancel(self, job_id: str) -> bool:
        self.cancels.append(job_id)
        if self.refuse:
            self.refuse -= 1
            return False
        return True


def _watch(database_url: str, runner: Any, seconds: float) -> None:
    services = Services(make_settings(database_url), runner=runner)
    services.watch_seconds = 0.01
    thread = threading.Thread(target=services._watch_loop, daemon=True)
    try:
        thread.start()
        time.sleep(seconds)
    finally:
        services._stop.set()
        thread.join(5)
        services.engine.dispose()


def _job(client, experiment, participant, pid: str) -> str:
    p = participant(experiment(conditions=["np"]), pid)
    p.start_task()
    job = p.post("/api/session/jobs", {"goal": "hut", "hint": "hut"})
    assert job.status_code == 202, job.text
    p.wait_job(job.json()["id"])
    return job.json()["id"]


def test_a_stop_asked_elsewhere_is_relayed_once(
    client, database_url, experiment, participant
) -> None:
    job_id = _job(client, experiment, participant, "watch-1")
    services: Services = client.app.state.services
    with services.sessions() as db:  # as a phase change or the experimenter would
        db.execute(update(PlannerJob).where(PlannerJob.id == job_id).values(cancel_requested=True))
        db.commit()
    runner = Watched(job_id)
    _watch(database_url, runner, 0.3)
    assert runner.cancels == [job_id]  # ~30 looks, one relay


def test_a_relay_the_runner_refused_is_tried_again(
    client, database_url, experiment, participant
) -> None:
    job_id = _job(client, experiment, participant, "watch-2")
    services: Services = client.app.state.services
    with services.sessions() as db:
        db.execute(update(PlannerJob).where(PlannerJob.id == job_id).values(cancel_requested=True))
        db.commit()
    runner = Watched(job_id, refuse=2)
    _watch(database_url, runner, 0.3)
    assert runner.cancels == [job_id] * 3


def test_a_job_nobody_stopped_is_left_alone(client, database_url, experiment, participant) -> None:
    runner = Watched(_job(client, experiment, participant, "watch-3"))
    _watch(database_url, runner, 0.2)
    assert runner.cancels == []
