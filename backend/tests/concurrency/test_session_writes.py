"""Writes to one session that arrive at the same moment (defects 1–4 of issue 8).

Each test fires its requests from threads released by one barrier, against the real app on
SQLite and on Postgres, and checks that what was acknowledged is what the database holds.
"""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import select

from natprog.db import make_engine, session_factory
from natprog.db.models import Event, PlannerJob, Slot, StudySession, utcnow
from natprog.db.unit_of_work import UnitOfWork, run
from natprog.study.sessions import sweeper
from tests.api.test_participant import dp_program, seed_library
from tests.libraries import explosive_library
from tests.study_server import ADMIN

N = 8


def _rows(database_url: str, query):
    engine = make_engine(database_url)
    try:
        with session_factory(engine)() as db:
            return list(db.scalars(query))
    finally:
        engine.dispose()


def _session(database_url: str, session_id: int) -> StudySession:
    [row] = _rows(database_url, select(StudySession).where(StudySession.id == session_id))
    return row


def _kinds(database_url: str, session_id: int) -> list[str]:
    return _rows(database_url, select(Event.kind).where(Event.session_id == session_id))


def test_simultaneous_dp_runs_all_count(client, database_url, experiment, participant, fire):
    p = participant(experiment(conditions=["dp"]), "run1")
    state = p.start_task()
    goal = state["goals"][0]["item"]
    program = dp_program(state["recipe_book"], goal)
    answers = fire([lambda: p.post("/api/session/dp/run", {"program": program})] * N)
    ok = [a for a in answers if not isinstance(a, Exception) and a.status_code == 200]
    assert len(ok) == N, [getattr(a, "text", a) for a in answers]
    after = p.state()
    assert after["submissions"] == N
    assert after["inventory"] == {goal: N}  # every acknowledged run's result is in the state
    assert after["score"] == 1
    assert _kinds(database_url, p.entry["session_id"]).count("dp_run") == N


def test_lease_writes_racing_dp_runs_lose_nothing(
    client, database_url, experiment, participant, fire
):
    """Heartbeats, UI events and workspace saves (one UPDATE … RETURNING each, no ORM object)
    at the same moment as DP runs (the ORM's locked load and flush) on one session: every
    acknowledged run, event and save is in the database, and no write undid another's."""
    p = participant(experiment(conditions=["dp"]), "lease-race")
    state = p.start_task()
    goal = state["goals"][0]["item"]
    program = dp_program(state["recipe_book"], goal)
    rev = state["workspace_rev"]
    calls = (
        [lambda: p.post("/api/session/dp/run", {"program": program})] * N
        + [lambda: p.post("/api/session/heartbeat")] * N
        + [lambda: p.post("/api/session/events", {"kind": "open_library", "payload": {}})] * N
        + [
            lambda: p.client.put(
                "/api/session/workspace",
                json={"workspace": {"saved": True}, "base_rev": rev},
                headers=p.headers,
            )
        ]
        * N
    )
    answers = fire(calls)
    codes = [getattr(a, "status_code", a) for a in answers]
    assert codes[: 3 * N] == [200] * (3 * N), [getattr(a, "text", a) for a in answers]
    assert sorted(codes[3 * N :]) == [200] + [409] * (N - 1), codes  # one save per revision
    after = p.state()
    assert after["submissions"] == N
    assert after["inventory"] == {goal: N}
    assert (after["workspace_rev"], after["workspace"]) == (rev + 1, {"saved": True})
    kinds = _kinds(database_url, p.entry["session_id"])
    assert kinds.count("dp_run") == N
    assert kinds.count("ui_open_library") == N
    assert kinds.count("workspace_saved") == 1


def test_goals_won_at_the_same_moment_all_count(
    client, database_url, experiment, participant, fire
):
    """Each run builds a different goal: every goal won is scored (and so paid as a bonus)."""
    p = participant(experiment(conditions=["dp"]), "goals1")
    state = p.start_task()
    goals = [g["item"] for g in state["goals"]]
    assert len(goals) >= 2
    calls = [
        (
            lambda g=g: p.post(
                "/api/session/dp/run", {"program": dp_program(state["recipe_book"], g)}
            )
        )
        for g in goals
    ]
    answers = fire(calls)
    assert all(a.status_code == 200 for a in answers), [a.text for a in answers]
    assert sorted(g for a in answers for g in a.json()["built"]) == sorted(goals)
    after = p.state()
    assert after["score"] == len(goals)
    assert sorted(g["item"] for g in after["goals"] if g["built"]) == sorted(goals)


def test_simultaneous_teaches_all_land_in_the_library(client, experiment, participant, fire):
    p = participant(experiment(conditions=["dp"]), "teach1")
    p.start_task()
    calls = [
        (lambda i=i: p.post("/api/session/dp/teach", {"name": f"m{i}", "program": ["input wood"]}))
        for i in range(N)
    ]
    answers = fire(calls)
    assert all(a.status_code == 200 for a in answers), [a.text for a in answers]
    library = p.state()["library"]
    assert sorted(e["name"] for e in library) == sorted(f"m{i}" for i in range(N))
    assert len({e["id"] for e in library}) == N


def test_two_tabs_saving_on_one_revision_exactly_one_wins(client, experiment, participant, fire):
    p = participant(experiment(conditions=["dp"]), "tabs1")
    calls = [
        (
            lambda i=i: p.client.put(
                "/api/session/workspace",
                json={"workspace": {"tab": i}, "base_rev": 0},
                headers=p.headers,
            )
        )
        for i in range(N)
    ]
    answers = fire(calls)
    codes = sorted(a.status_code for a in answers)
    assert codes == [200] + [409] * (N - 1), codes
    [winner] = [i for i, a in enumerate(answers) if a.status_code == 200]
    state = p.state()
    assert state["workspace_rev"] == 1 and state["workspace"] == {"tab": winner}


def test_one_search_per_participant_under_simultaneous_submits(
    client, database_url, experiment, participant, fire
):
    p = participant(experiment(r=0.0, solver_timeout=60), "jobs1")
    seed_library(database_url, p.entry["session_id"], explosive_library())  # slow searches
    p.start_task()
    body = {"goal": "bread", "hint": "bread please"}
    answers = fire([lambda: p.post("/api/session/jobs", body)] * 10)
    codes = sorted(a.status_code for a in answers)
    assert codes == [202] + [409] * 9, codes
    jobs = _rows(
        database_url,
        select(PlannerJob).where(PlannerJob.session_id == p.entry["session_id"]),
    )
    assert len(jobs) == 1 and p.state()["submissions"] == 1
    job_id = jobs[0].id
    p.post(f"/api/session/jobs/{job_id}/cancel")
    p.wait_job(job_id, timeout=20)


def _to_questionnaire(p) -> None:
    p.start_task()
    r = p.post("/api/session/phase", {"phase": "questionnaire"})
    assert r.status_code == 200, r.text


def _one_winner(database_url: str, session_id: int, finish, other) -> None:
    """Finish raced `other`: exactly one is acknowledged, the loser has a 409, and the
    database agrees with the winner."""
    session = _session(database_url, session_id)
    [slot] = _rows(database_url, select(Slot).where(Slot.id == session.slot_id))
    kinds = _kinds(database_url, session_id)
    assert not ("session_completed" in kinds and "session_abandoned" in kinds), kinds
    if finish.status_code == 200:
        assert other.status_code == 409 if hasattr(other, "status_code") else other == 0
        assert session.status == "completed" and slot.status == "completed"
        assert slot.session_id == session_id
    else:
        assert finish.status_code == 409, finish.text
        assert "expired" in finish.text or "ended" in finish.text, finish.text
        if hasattr(other, "status_code"):
            assert other.status_code == 200, other.text
        else:
            assert other == 1
        assert session.status == "abandoned" and slot.status == "open"
        assert slot.session_id is None


def test_finish_racing_fail_slot_exactly_one_wins(
    client, database_url, experiment, participant, fire
):
    exp = experiment(batches=3)
    for k in range(5):
        p = participant(exp, f"race{k}")
        _to_questionnaire(p)
        sid = p.entry["session_id"]
        slot_id = _session(database_url, sid).slot_id
        finish, fail = fire(
            [
                lambda p=p: p.post("/api/session/finish", {"answers": {}}),
                lambda slot_id=slot_id: client.post(
                    f"/api/admin/slots/{slot_id}/fail", headers=ADMIN
                ),
            ]
        )
        _one_winner(database_url, sid, finish, fail)


def test_finish_racing_the_lease_sweeper_exactly_one_wins(
    client, database_url, experiment, participant, fire
):
    exp = experiment(batches=3)
    engine = make_engine(database_url)
    factory = session_factory(engine)

    # The sweep's clock a day ahead, not the session's last contact a day back: the app's own
    # lease sweep (every 15 s) would then end the session too, the third party of a race this
    # test does not referee (finish 409, this sweep 0: seen once at load 9-14).
    def sweep() -> int:
        return run(factory, lambda db: sweeper.expire_leases(db, now=utcnow() + timedelta(days=1)))

    try:
        for k in range(5):
            p = participant(exp, f"sweep{k}")
            _to_questionnaire(p)
            sid = p.entry["session_id"]
            finish, swept = fire(
                [lambda p=p: p.post("/api/session/finish", {"answers": {}}), sweep]
            )
            _one_winner(database_url, sid, finish, swept)
    finally:
        engine.dispose()


def test_cancels_of_a_queued_search_racing_a_workers_claim(
    client, database_url, experiment, participant, fire
):
    """Two cancels (a double click) and a worker's claim of the same queued job at once:
    either the job is cancelled in the cancel's commit and never claimed, or the claim won
    and the job runs with its cancel asked for (its worker then stops it); one job_finished
    at most, whatever the order."""
    from natprog.study.searches import job_holders
    from tests.jobs.rq_fixtures import queued_row

    p = participant(experiment(), "claim1")
    p.start_task()
    session_id = p.entry["session_id"]
    engine = make_engine(database_url)
    try:
        for _ in range(5):
            job_id = queued_row(database_url, session_id)

            def claim(job_id: str = job_id) -> bool:
                return run(
                    session_factory(engine),
                    lambda db: job_holders.claim(db, job_id, "rq:test-worker"),
                )

            def cancel(job_id: str = job_id):
                return p.post(f"/api/session/jobs/{job_id}/cancel")

            first, second, claimed = fire([cancel, cancel, claim])
            assert first.status_code == second.status_code == 200, (first.text, second.text)
            [job] = _rows(database_url, select(PlannerJob).where(PlannerJob.id == job_id))
            assert job.cancel_requested
            if claimed is True:
                assert job.status == "running" and job.owner == "rq:test-worker"
            else:
                assert claimed is False and job.status == "cancelled"
            finished = _rows(
                database_url,
                select(Event).where(Event.session_id == session_id, Event.kind == "job_finished"),
            )
            ours = [e for e in finished if e.payload["job_id"] == job_id]
            assert len(ours) == (0 if claimed else 1), [e.payload for e in ours]
            if claimed:  # as its worker would, so that the next round may search
                with UnitOfWork(session_factory(engine)) as db:
                    row = db.get(PlannerJob, job_id)
                    assert row is not None
                    job_holders.record_final(db, row, "cancelled")
    finally:
        engine.dispose()
