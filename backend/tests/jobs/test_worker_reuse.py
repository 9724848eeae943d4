"""An RQ worker process serves its jobs without a fork, a new search process or new
database connections per job, and every way its search process ends is handled.

Why: RQ forked a work horse per job, which built a new engine, Postgres connections, a Redis
connection, a cancel subscription and threads: 35-67 ms of worker CPU per job, where a quick
search takes under 1 ms (bench/RESULTS.md §15). Under the 200-participant load the queue
grew to 100+ jobs. A worker process now keeps one search process (the local pool's child
protocol, `natprog.jobs.worker.main`) and two connections for its whole life.

Real `natprog worker --processes 1` pools, the real app with the RQ runner, Postgres, and
Redis database 1 (flushed; test_rq.py's, whose module runs before or after this one).
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator

import psutil
import pytest
from rq import Queue

from natprog.jobs.rq_runner import QUEUE, connect
from natprog.states import FINAL_JOB
from natprog.study.searches.queue_worker import run_search
from tests.jobs.conftest import long, quick
from tests.jobs.rq_fixtures import (
    Workers,
    easy_search,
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
def pool(pg_url, queue_url) -> Iterator[Workers]:
    workers = Workers(pg_url, queue_url, processes=1)
    yield workers
    workers.stop()


@pytest.fixture(scope="module")
def api(pg_url, queue_url, pool):
    with rq_app(pg_url, queue_url) as client:
        yield client


@pytest.fixture
def exp(api) -> str:
    return launch(api)


def search_pid(pg_url: str, job_id: str) -> int:
    """The pid of the process that ran the search (the holder: rq:<worker>:<host>:<pid>:…)."""
    return int(job_row(pg_url, job_id).owner.split(":")[-2])


def worker_pid(pool: Workers) -> int:
    (worker,) = pool.names()
    return int(worker.pid)


def postgres_ports(pid: int) -> set[int]:
    """Local ports of the sockets to Postgres of a process and its children."""
    ports = set()
    try:
        root = psutil.Process(pid)
        for proc in [root, *root.children(recursive=True)]:
            for c in proc.net_connections("tcp"):
                if c.raddr and c.raddr.port == 5432:
                    ports.add(c.laddr.port)
    except psutil.Error:
        pass
    return ports


def quick_job(api, exp: str, pg_url: str) -> str:
    p = in_task(api, exp)
    session_id, changes = easy_search(p.get("/api/session").json(), pg_url)
    job_id = queued_row(pg_url, session_id)
    api.app.state.services.runner.submit(quick(job_id, **changes))
    return job_id


def solved_quick(api, exp: str, pg_url: str) -> str:
    job_id = quick_job(api, exp, pg_url)
    row = wait_status(pg_url, job_id, FINAL_JOB, timeout=30)
    assert row.status == "solved", (row.status, row.error)
    return job_id


def test_one_worker_runs_50_jobs_in_one_search_process_on_two_connections(
    api, exp, pg_url, pool
) -> None:
    """50 quick searches queued at once: one search process ran them all (the old design:
    a horse per job, 50 pids) and the worker opened at most 2 connections to Postgres
    (the old: a new engine per job, sampled here as new local ports)."""
    worker = worker_pid(pool)
    ports = postgres_ports(pool.proc.pid)
    runner = api.app.state.services.runner
    people = [in_task(api, exp) for _ in range(4)]
    asks = [easy_search(p.get("/api/session").json(), pg_url) for p in people]
    jobs = []
    for i in range(50):
        session_id, changes = asks[i % len(asks)]
        jobs.append(quick(queued_row(pg_url, session_id), **changes))
    for job in jobs:
        runner.submit(job)
    deadline = time.monotonic() + 60
    pending = {j.job_id for j in jobs}
    while pending:
        ports |= postgres_ports(pool.proc.pid)
        pending = {j for j in pending if job_row(pg_url, j).status not in FINAL_JOB}
        assert time.monotonic() < deadline, f"{len(pending)} jobs not final"
        time.sleep(0.005)
    rows = [job_row(pg_url, j.job_id) for j in jobs]
    assert {r.status for r in rows} == {"solved"}, {(r.status, r.error) for r in rows}
    pids = {int(r.owner.split(":")[-2]) for r in rows}
    assert len(pids) == 1, f"{len(pids)} search processes for 50 jobs"
    (child,) = pids
    assert psutil.Process(child).parent().pid == worker  # type: ignore[union-attr]
    assert worker_pid(pool) == worker
    assert 1 <= len(ports) <= 2, f"the worker opened {len(ports)} connections to Postgres"


def test_a_hard_stop_kills_the_search_process_and_a_fresh_one_serves_the_next_job(
    api, exp, pg_url, pool, queue_url
) -> None:
    worker = worker_pid(pool)
    before = search_pid(pg_url, solved_quick(api, exp, pg_url))
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    Queue(QUEUE, connection=connect(queue_url)).enqueue(
        "tests.jobs.stubborn.run", long(job_id), job_id=job_id, result_ttl=0
    )
    wait_status(pg_url, job_id, ("running",))
    assert search_pid(pg_url, job_id) == before  # the stubborn search is in that process
    p.post(f"/api/session/jobs/{job_id}/cancel")
    row = wait_hard_stop(pg_url, job_id)
    assert row.status == "cancelled"
    after = search_pid(pg_url, solved_quick(api, exp, pg_url))
    assert after != before and not psutil.pid_exists(before)
    assert worker_pid(pool) == worker  # the worker lived on


def test_a_killed_search_process_is_an_error_at_once_and_the_next_job_is_solved(
    api, exp, pg_url, pool
) -> None:
    worker = worker_pid(pool)
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    api.app.state.services.runner.submit(long(job_id))
    wait_status(pg_url, job_id, ("running",))
    killed = search_pid(pg_url, job_id)
    os.kill(killed, signal.SIGKILL)
    row = wait_status(pg_url, job_id, FINAL_JOB, timeout=30)
    # Seen by its worker: the sweep (3 s or more) would have written job_holders.LOST, "the
    # search was lost: ...", instead of the worker's "worker crashed".
    assert row.status == "error" and "worker crashed" in (row.error or ""), row.error
    assert search_pid(pg_url, solved_quick(api, exp, pg_url)) != killed
    assert worker_pid(pool) == worker


def test_rqs_job_timeout_ends_a_stuck_search_as_an_error(api, exp, pg_url, pool, queue_url) -> None:
    """A search that runs past its RQ job timeout (here 2 s, for a 60 s search): its worker
    kills the search process, records an error, and solves the next job."""
    p = in_task(api, exp)
    job_id = queued_row(pg_url, p.entry["session_id"])
    Queue(QUEUE, connection=connect(queue_url)).enqueue(
        run_search, long(job_id), job_id=job_id, job_timeout=2, result_ttl=0
    )
    wait_status(pg_url, job_id, ("running",))
    stuck = search_pid(pg_url, job_id)
    row = wait_status(pg_url, job_id, FINAL_JOB, timeout=10)
    assert row.status == "error" and "stopped by its worker" in (row.error or ""), row.error
    assert search_pid(pg_url, solved_quick(api, exp, pg_url)) != stuck
