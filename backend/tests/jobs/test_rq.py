"""Planner searches on RQ workers over the real Redis, with the real app and Postgres.

Searches run in `natprog worker` processes that write their outcomes to the database; the
API enqueues, cancels over Redis and sweeps lost jobs. Faults: a worker killed mid-search,
the API restarted with jobs queued and running, a search that ignores its cancel.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import psutil
import pytest
from rq import Queue

from natprog.jobs import rq_runner
from natprog.jobs.rq_runner import QUEUE, connect
from natprog.states import FINAL_JOB
from natprog.study.searches import job_holders
from tests.jobs.conftest import long
from tests.jobs.rq_fixtures import (
    Workers,
    in_task,
    job_row,
    launch,
    queued_row,
    redis_db,
    rq_app,
    wait_hard_stop,
    wait_status,
)


@pytest.fixture(scope="module")
def queue_url() -> Iterator[str]:
    yield from redis_db(1)


@pytest.fixture(scope="module")
def workers(pg_url, queue_url) -> Iterator[Workers]:
    pool = Workers(pg_url, queue_url, processes=2)
    yield pool
    pool.stop()


@pytest.fixture(scope="module")
def api(pg_url, queue_url, workers):
    with rq_app(pg_url, queue_url) as client:
        yield client


@pytest.fixture
def exp(api) -> str:
    return launch(api)


def test_a_search_runs_on_a_worker_and_its_result_is_applied(api, exp, pg_url) -> None:
    p = in_task(api, exp)
    submitted = p.post("/api/session/jobs", {"goal": "wood_plank", "hint": "planks from wood"})
    assert submitted.status_code == 202, submitted.text
    job = p.wait_job(submitted.json()["id"], timeout=30)
    assert job["status"] == "solved", job
    row = job_row(pg_url, job["id"])
    assert row.owner.startswith("rq:") and str(os.getpid()) not in row.owner.split(":")
    assert p.state()["inventory"].get("wood_plank", 0) >= 1


def test_cancel_reaches_the_worker_over_redis(api, exp, pg_url, monkeypatch) -> None:
    """Cancel → final state in the database, through Redis and the planner's cancel flag.

    A running job's cancel is one round trip to Redis: the runner reads the job's status in
    the pipeline that sends the cancel, not by loading the whole job (issue 20)."""
    p = in_task(api, exp)
    runner = api.app.state.services.runner
    fetched: list[str] = []
    fetch = rq_runner.Job.fetch
    monkeypatch.setattr(
        rq_runner.Job, "fetch", lambda job_id, **kw: fetched.append(job_id) or fetch(job_id, **kw)
    )
    for _ in range(5):
        job_id = queued_row(pg_url, p.entry["session_id"])
        runner.submit(long(job_id))
        wait_status(pg_url, job_id, ("running",))
        assert p.post(f"/api/session/jobs/{job_id}/cancel").status_code == 200
        row = wait_status(pg_url, job_id, FINAL_JOB)
        # Stopped by its own cancel flag, not by the hard stop 2 s later (which would set an
        # error): the cancel went over Redis. Latency figures: bench/rq_cancel.py.
        assert row.status == "cancelled" and row.error is None, (row.status, row.error)
    assert fetched == [], fetched


def test_cancel_while_queued_finishes_at_once(api, exp, pg_url, workers) -> None:
    p = in_task(api, exp)
    runner = api.app.state.services.runner
    busy = [queued_row(pg_url, p.entry["session_id"]) for _ in range(2)]
    for job_id in busy:  # both workers busy
        runner.submit(long(job_id))
    for job_id in busy:
        wait_status(pg_url, job_id, ("running",))
    waiting = queued_row(pg_url, p.entry["session_id"])
    runner.submit(long(waiting))
    assert p.post(f"/api/session/jobs/{waiting}/cancel").json()["status"] == "cancelled"
    assert Queue(QUEUE, connection=connect(workers.queue_url)).count == 0
    for job_id in busy:
        p.post(f"/api/session/jobs/{job_id}/cancel")
        assert wait_status(pg_url, job_id, FINAL_JOB, timeout=5).status == "cancelled"


def test_a_search_that_ignores_its_cancel_is_stopped_hard(api, exp, pg_url, workers) -> None:
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    Queue(QUEUE, connection=connect(workers.queue_url)).enqueue(
        "tests.jobs.stubborn.run", long(job_id), job_id=job_id, result_ttl=0
    )
    wait_status(pg_url, job_id, ("running",))
    p.post(f"/api/session/jobs/{job_id}/cancel")
    # Final before the hard stop (no error yet), recorded by the worker when the cancel
    # arrived, though its frozen search never answers (queue_worker `Runtime.cancel`): the
    # participant need not wait for the hard stop, 2 s later.
    row = wait_status(pg_url, job_id, FINAL_JOB)
    assert row.status == "cancelled" and row.error is None, (row.status, row.error)
    # The hard stop comes all the same, and is noted as the job's error.
    row = wait_hard_stop(pg_url, job_id, timeout=30)
    assert row.status == "cancelled"
    workers.wait_for(2)  # the worker lives on (only its work horse was killed)


def _holder_pid(pg_url: str, job_id: str) -> int:
    return int(job_row(pg_url, job_id).owner.split(":")[-2])


def test_a_worker_machine_lost_mid_search_is_an_error(api, exp, pg_url, workers) -> None:
    """The worker process and its work horse killed outright (as a machine lost): the
    heartbeat (the worker's) stops, the job is an error once it is `STALE_WORKER` old (that
    limit: test_orphans.py), and the participant searches again. More ways to die, and a
    live worker under load: test_worker_death.py."""
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    api.app.state.services.runner.submit(long(job_id))
    wait_status(pg_url, job_id, ("running",))
    horse = _holder_pid(pg_url, job_id)
    worker = psutil.Process(horse).parent()
    assert worker is not None
    os.kill(worker.pid, signal.SIGKILL)
    os.kill(horse, signal.SIGKILL)
    row = wait_status(pg_url, job_id, FINAL_JOB)
    assert row.status == "error" and row.error == job_holders.LOST
    again = p.post("/api/session/jobs", {"goal": "wood_plank", "hint": "planks from wood"})
    assert again.status_code == 202, again.text
    assert p.wait_job(again.json()["id"], timeout=30)["status"] == "solved"
    workers.wait_for(2)  # the pool started a replacement


def test_a_killed_work_horse_is_an_error_at_once(api, exp, pg_url, workers) -> None:
    """A worker's search process killed (OOM, kill -9): an error, recorded at once by its
    worker rather than by the sweep."""
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    api.app.state.services.runner.submit(long(job_id))
    wait_status(pg_url, job_id, ("running",))
    os.kill(_holder_pid(pg_url, job_id), signal.SIGKILL)
    row = wait_status(pg_url, job_id, FINAL_JOB)
    # Recorded by the worker that saw its horse die (not the sweep's "lost", 3 s or more).
    assert row.status == "error" and "worker crashed" in row.error, row.error


def test_an_api_restart_loses_no_job(pg_url, queue_url, workers, exp) -> None:
    """Jobs running and queued while no API process is up: the running ones' results are
    recorded by the workers, the queued ones run, none is left running."""
    with rq_app(pg_url, queue_url) as first:
        p = in_task(first, exp)
        runner = first.app.state.services.runner
        running = [queued_row(pg_url, p.entry["session_id"]) for _ in range(2)]
        for job_id in running:
            runner.submit(long(job_id, timeout=3.0))  # ends by its own timeout, API down
        for job_id in running:
            wait_status(pg_url, job_id, ("running",))
        waiting = queued_row(pg_url, p.entry["session_id"])
        runner.submit(long(waiting, timeout=1.0))
    # No API process now: the two searches time out and are recorded; the third runs.
    for job_id in [*running, waiting]:
        assert wait_status(pg_url, job_id, FINAL_JOB, timeout=15).status == "timeout"
    with rq_app(pg_url, queue_url) as second:
        again = in_task(second, exp)
        sent = again.post("/api/session/jobs", {"goal": "wood_plank", "hint": "planks from wood"})
        assert again.wait_job(sent.json()["id"], timeout=30)["status"] == "solved"
