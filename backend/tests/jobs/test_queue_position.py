"""A queued search's place in the queue and the server's advice on when to poll it again.

Under 200 participants on 2 workers up to 120 searches wait in the queue, and the app polled
each every 250 ms: most of the API's requests. The job view now says how many queued searches
are ahead (so the participant sees they are waiting in line) and when to poll next (longer the
later in line), read in the same single statement as the job. On SQLite and Postgres.
"""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta
from typing import Any

import pytest
from sqlalchemy import event, inspect, text

from natprog.db import make_engine, session_factory
from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.states import JobStatus
from natprog.study.searches import search_jobs
from tests.jobs.job_rows import insert_job


def queued(database_url: str, session_id: int, ms: float, **fields: Any) -> str:
    """A queued job submitted `ms` milliseconds after a second ago (its holder alive)."""
    now = utcnow()
    values: dict[str, Any] = {
        "status": "queued",
        "created_at": now - timedelta(seconds=1) + timedelta(milliseconds=ms),
        "heartbeat_at": now,
        **fields,
    }
    return insert_job(database_url, session_id, **values)


def test_each_queued_search_counts_the_queued_searches_submitted_before_it(
    database_url, experiment, participant
) -> None:
    # Two experiments: one queue (the workers) serves them all.
    first, second = experiment(batches=3), experiment(batches=1)
    people = [participant(first, f"q{i}") for i in range(3)] + [participant(second, "other")]
    sid = [p.entry["session_id"] for p in people]
    # Not in the queue: a search running and one finished, both submitted before any queued.
    t0 = utcnow() - timedelta(seconds=2)
    running = insert_job(
        database_url, sid[0], status="running", created_at=t0, started_at=t0, heartbeat_at=utcnow()
    )
    done = insert_job(
        database_url, sid[1], status="solved", created_at=t0, finished_at=t0, result=None
    )
    other = queued(database_url, sid[3], 1)  # the other experiment's, first in line
    mine = [queued(database_url, sid[i], 2 + i) for i in range(3)]

    views = [p.get(f"/api/session/jobs/{j}").json() for p, j in zip(people[:3], mine, strict=True)]
    assert [v["queue_position"] for v in views] == [1, 2, 3]
    assert [v["poll_after_ms"] for v in views] == [750, 1000, 1250]
    head = people[3].get(f"/api/session/jobs/{other}").json()
    assert head["status"] == "queued"
    assert (head["queue_position"], head["poll_after_ms"]) == (0, 500)

    run = people[0].get(f"/api/session/jobs/{running}").json()
    assert (run["status"], run["queue_position"], run["poll_after_ms"]) == ("running", None, 250)
    final = people[1].get(f"/api/session/jobs/{done}").json()
    assert (final["status"], final["queue_position"], final["poll_after_ms"]) == (
        "solved",
        None,
        None,
    )


def test_searches_submitted_at_the_same_instant_get_distinct_places(
    database_url, experiment, participant
) -> None:
    exp = experiment(batches=2)
    people = [participant(exp, "tie-a"), participant(exp, "tie-b")]
    at = utcnow()
    ids = [queued(database_url, p.entry["session_id"], 0, created_at=at) for p in people]
    places = [
        p.get(f"/api/session/jobs/{job_id}").json()["queue_position"]
        for p, job_id in zip(people, ids, strict=True)
    ]
    assert places == ([0, 1] if ids[0] < ids[1] else [1, 0])  # the same time: by id


def test_the_advice_grows_with_the_place_in_line_up_to_2_s() -> None:
    queued_ = JobStatus.QUEUED
    assert [search_jobs.poll_after_ms(queued_, n, False) for n in (0, 1, 2, 5, 6, 119)] == [
        500,
        750,
        1000,
        1750,
        2000,
        2000,
    ]
    assert search_jobs.poll_after_ms(JobStatus.RUNNING, None, False) == 250
    assert (
        search_jobs.poll_after_ms(queued_, 40, True) == 250
    )  # cancelling: its participant waits for it
    for final in ("solved", "failed", "timeout", "cancelled", "error"):
        assert search_jobs.poll_after_ms(JobStatus(final), None, False) is None


@pytest.fixture
def db_statements(database_url) -> Iterator[tuple[Any, list[str]]]:
    """A database session on the test database and the SQL statements it sends."""
    engine = make_engine(database_url)
    statements: list[str] = []
    event.listen(engine, "before_cursor_execute", lambda *a: statements.append(a[2]))
    with session_factory(engine)() as db:
        yield db, statements
    engine.dispose()


def test_the_job_poll_reads_the_job_and_its_place_in_one_statement(
    database_url, experiment, participant, db_statements
) -> None:
    exp = experiment(batches=3)
    people = [participant(exp, f"one-{i}") for i in range(3)]
    ids = [queued(database_url, p.entry["session_id"], i) for i, p in enumerate(people)]
    db, statements = db_statements
    session = db.get(StudySession, people[2].entry["session_id"])
    assert session is not None
    statements.clear()
    view = search_jobs.get(db, session, ids[2])
    assert (view.queue_position, view.poll_after_ms) == (2, 1000)
    assert len(statements) == 1, statements
    assert "count(*)" in statements[0].lower()


def test_a_submit_or_cancel_answer_carries_the_place_too(
    database_url, experiment, participant, db_statements
) -> None:
    """search_jobs.view(job), as the submit and cancel routes call it, counts in the job's
    own session."""
    exp = experiment(batches=2)
    ahead, me = participant(exp, "ahead"), participant(exp, "me")
    queued(database_url, ahead.entry["session_id"], 0)
    job_id = queued(database_url, me.entry["session_id"], 1)
    db, _ = db_statements
    job = db.get(PlannerJob, job_id)
    assert job is not None
    assert search_jobs.view(job).queue_position == 1


def test_the_count_is_read_from_the_queue_index(database_url, db_statements) -> None:
    db, _ = db_statements
    index = {
        i["name"]: i["column_names"] for i in inspect(db.get_bind()).get_indexes("planner_jobs")
    }
    assert index["ix_planner_jobs_queue"] == ["status", "created_at", "id"]
    count = (
        "SELECT count(*) FROM planner_jobs WHERE status = 'queued' "
        "AND created_at <= :t AND (created_at < :t OR id < :id)"
    )
    params = {"t": utcnow(), "id": "f" * 16}
    if db.get_bind().dialect.name == "postgresql":
        db.execute(text("SET LOCAL enable_seqscan = off"))
        plan = db.execute(text(f"EXPLAIN {count}"), params).scalars().all()
    else:
        plan = [row[-1] for row in db.execute(text(f"EXPLAIN QUERY PLAN {count}"), params)]
    assert any("ix_planner_jobs_queue" in line for line in plan), plan
