"""Phase deadlines, declining consent, the comprehension check, pilots, batch condition sets,
chain repair, closed links and the library listing's reuse — on SQLite and on Postgres.

Time is moved by setting a session's stored times back, as if the minutes had passed.
"""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select

from natprog.db import make_engine, session_factory
from natprog.db.models import Chain, Event, LibraryEntry, Slot, StudySession
from natprog.db.unit_of_work import UnitOfWork
from natprog.study import library_store
from natprog.study.config import DEFAULT_COMPREHENSION, ExperimentConfig
from natprog.study.errors import Conflict, Invalid
from natprog.study.experiments import assignment, lifecycle, pilot, slots
from natprog.study.sessions import access, activity, dp, ending, phases, sweeper, views
from natprog.study.sessions.view_models import ComprehensionResult
from tests.dbs import backends, clear, fresh_database

CODES = dict(
    completion_code="DONE0001",
    no_place_code="FULL0001",
    declined_code="DECL0001",
    timed_out_code="TIME0001",
    screened_out_code="SCRN0001",
)


@pytest.fixture(scope="module", params=backends())
def database(request, tmp_path_factory):
    yield from fresh_database(request.param, tmp_path_factory.mktemp(request.param))


@pytest.fixture
def factory(database):
    clear(database)
    engine = make_engine(database)
    yield session_factory(engine)
    engine.dispose()


def _experiment(db, batches: int = 1, **config):
    experiment = lifecycle.create(
        db, ExperimentConfig(**{"conditions": ["dp"], "generations": 2, **CODES, **config})
    )
    lifecycle.launch(db, experiment, batches)
    return experiment


def _enter(db, experiment, pid: str) -> StudySession:
    """A new participant's session, held under its lock as the API's writes hold it."""
    entry = assignment.enter(db, experiment.id, pid, "study", f"s-{pid}")
    assert entry.kind == "session", entry
    db.commit()
    return access.lock(db, entry.token)


def _back(db, session: StudySession, minutes: float, *fields: str) -> None:
    """Move the session's stored times `minutes` into the past."""
    for name in fields:
        setattr(session, name, getattr(session, name) - timedelta(minutes=minutes))
    db.commit()


def _slot(db, session: StudySession) -> Slot:
    slot = db.get(Slot, session.slot_id)
    db.refresh(slot)
    return slot


def _abandoned_reasons(db, session: StudySession) -> list[dict]:
    return [
        e.payload
        for e in db.scalars(
            select(Event).where(Event.session_id == session.id, Event.kind == "session_abandoned")
        )
    ]


def test_a_heartbeat_never_holds_consent_past_its_deadline(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db)
        s = _enter(db, experiment, "p1")
        activity.heartbeat(db, s.token)  # in time: fine
        _back(db, s, 11, "created_at")  # 11 min on the consent page (deadline 10)
        s.last_seen_at = s.last_seen_at  # the tab's heartbeats kept it "seen"
        with pytest.raises(ending.Overdue):
            activity.heartbeat(db, s.token)
        assert s.status == "active"  # the check is pure: ending it is the writer's call
        assert ending.expire(db, s)  # as api/deps.py's Caller does before answering 409
        assert not ending.expire(db, s)  # once
        assert (s.status, s.end_reason) == ("abandoned", "timed_out")
        assert _slot(db, s).status == "open"
        view = views.view(db, s)
        assert view.completion_code == "TIME0001"
        assert _abandoned_reasons(db, s) == [
            {"reason": "deadline passed: consent", "end_reason": "timed_out"}
        ]
        # the freed slot goes to the next person
        assert _enter(db, experiment, "p2").slot_id == s.slot_id


def test_the_sweeper_ends_a_task_past_length_and_grace_and_discards_its_additions(factory):
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, session_minutes=10, grace_minutes=2)
        s = _enter(db, experiment, "p1")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        dp.dp_teach(db, s, "two", ["input wood", "input wood"])
        _back(db, s, 11, "task_started_at", "task_ends_at", "created_at")
        assert sweeper.expire_leases(db) == 0  # 11 min < 10 + 2: still in its grace
        _back(db, s, 1.5, "task_started_at", "task_ends_at", "created_at")
        access.touch(s)  # active just now: inactivity is not why it ends
        db.commit()
        assert sweeper.expire_leases(db) == 1
        db.refresh(s)
        assert (s.status, s.end_reason) == ("abandoned", "timed_out")
        assert _slot(db, s).status == "open"
        statuses = db.scalars(select(LibraryEntry.status).where(LibraryEntry.session_id == s.id))
        assert list(statuses) == ["discarded"]
        assert _abandoned_reasons(db, s)[0]["reason"] == "deadline passed: task"


def test_the_questionnaire_deadline_counts_from_its_start(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, questionnaire_minutes=5, max_minutes=120)
        s = _enter(db, experiment, "p1")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        phases.advance(db, s, "questionnaire")
        _back(db, s, 30, "created_at", "task_started_at", "task_ends_at")
        assert sweeper.expire_leases(db) == 0  # the task's own time does not count here
        _back(db, s, 6, "phase_started_at")
        with pytest.raises(ending.Overdue):
            phases.finish(db, s, {})
        assert ending.expire(db, s)
        assert s.status == "abandoned" and _slot(db, s).status == "open"


def test_the_absolute_deadline_caps_every_phase(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, max_minutes=12, session_minutes=10, grace_minutes=5)
        s = _enter(db, experiment, "p1")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        view = views.view(db, s)
        assert view.deadline_phase == "absolute"
        _back(db, s, 12.5, "created_at")
        assert sweeper.expire_leases(db) == 1
        db.refresh(s)
        assert s.end_reason == "timed_out"


def test_declining_consent_frees_the_slot_at_once_with_its_own_code(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db)
        s = _enter(db, experiment, "p1")
        phases.decline(db, s)
        assert (s.status, s.end_reason) == ("abandoned", "declined")
        assert _slot(db, s).status == "open"
        view = views.view(db, s)
        assert view.completion_code == "DECL0001"
        assert view.redirect_url is not None and view.redirect_url.endswith("cc=DECL0001")
        # coming back with the same link shows the decline code again, not a new place
        again = assignment.enter(db, experiment.id, "p1", "study", "s-p1")
        assert (again.kind, again.completion_code) == ("expired", "DECL0001")
        assert _enter(db, experiment, "p2").slot_id == s.slot_id


def test_a_read_refuses_a_session_past_its_deadline_without_writing(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db)
        token = _enter(db, experiment, "p1").token
        s = access.by_token(db, token)
        _back(db, s, 11, "created_at")
    with factory() as reader:  # as a read request sees it: no lock held
        seen = access.by_token(reader, token)
        with pytest.raises(Conflict):
            ending.require_active(seen)
        assert seen.status == "active"  # nothing written by a read
    with UnitOfWork(factory) as db:
        assert sweeper.expire_leases(db) == 1  # the sweeper's write


def test_declining_is_refused_once_the_task_has_started(factory) -> None:
    with UnitOfWork(factory) as db:
        s = _enter(db, _experiment(db), "p1")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        with pytest.raises(Conflict):
            phases.decline(db, s)
        assert s.status == "active"


def test_the_comprehension_check_gates_the_task_and_screens_out_after_the_last_attempt(
    factory,
) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, comprehension=[q.model_dump() for q in DEFAULT_COMPREHENSION])
        s = _enter(db, experiment, "p1")
        phases.advance(db, s, "instructions", agree=True)
        with pytest.raises(Conflict):
            phases.advance(db, s, "task")  # not answered yet
        with pytest.raises(Invalid):
            phases.check_comprehension(db, s, {"bonus": 0})  # one question unanswered
        with pytest.raises(Invalid):
            phases.check_comprehension(db, s, {"bonus": 0, "craft": 9})  # no option 9
        first = phases.check_comprehension(db, s, {"bonus": 1, "craft": 0})
        assert first == ComprehensionResult(
            passed=False, wrong=["bonus"], attempts_left=1, screened_out=False
        )
        second = phases.check_comprehension(db, s, {"bonus": 2, "craft": 1})
        assert second.screened_out and second.attempts_left == 0
        assert (s.status, s.end_reason) == ("abandoned", "screened_out")
        assert views.view(db, s).completion_code == "SCRN0001"
        assert _slot(db, s).status == "open"
        attempts = db.scalars(
            select(Event.payload).where(Event.session_id == s.id, Event.kind == "comprehension")
        ).all()
        assert [a["passed"] for a in attempts] == [False, False]

        passer = _enter(db, experiment, "p2")
        assert passer.slot_id == s.slot_id  # the slot went to the next person
        phases.advance(db, passer, "instructions", agree=True)
        result = phases.check_comprehension(db, passer, {"bonus": 0, "craft": 0})
        assert result.passed
        phases.advance(db, passer, "task")
        assert passer.phase == "task"


def test_a_pilot_walks_the_flow_without_a_slot_or_library_additions(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = lifecycle.create(
            db, ExperimentConfig(conditions=["dp"], generations=2, **CODES)
        )
        with pytest.raises(Conflict):
            pilot.start(db, experiment, None)  # no chain to play yet
        lifecycle.launch(db, experiment, 1, live=False)
        assert experiment.status == "draft"
        preview = pilot.start(db, experiment, "dp").session
        assert preview.pilot and preview.generation == 1
        assert _slot(db, preview).status == "open"  # no lease taken
        phases.advance(db, preview, "instructions", agree=True)
        phases.advance(db, preview, "task")
        dp.dp_teach(db, preview, "two", ["input wood", "input wood"])
        phases.advance(db, preview, "questionnaire")
        done = phases.finish(db, preview, {})
        # a preview earns no Prolific code (nor a redirect to Prolific with one)
        assert done.completion_code is None and done.pilot is True
        assert _slot(db, preview).status == "open"  # still the first real participant's
        statuses = db.scalars(
            select(LibraryEntry.status).where(LibraryEntry.session_id == preview.id)
        ).all()
        assert statuses == ["discarded"]
        lifecycle.set_status(db, experiment, "live")
        real = _enter(db, experiment, "p1")
        assert real.generation == 1 and real.slot_id == preview.slot_id
        grid = lifecycle.status_grid(db, experiment)
        assert [a.session_id for a in grid.active] == [real.id]


def test_batches_can_have_their_own_condition_sets(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = lifecycle.create(
            db, ExperimentConfig(conditions=["dp", "ds", "np"], generations=1, **CODES)
        )
        lifecycle.launch(db, experiment, 2)
        lifecycle.launch(db, experiment, 2, conditions=["ds", "np"])
        with pytest.raises(Invalid):
            lifecycle.launch(db, experiment, 1, conditions=["dp", "dp"])
        chains = db.execute(
            select(Chain.batch_id, Chain.condition).where(Chain.experiment_id == experiment.id)
        ).all()
        per_batch: dict[int, list[str]] = {}
        for batch, condition in chains:
            per_batch.setdefault(batch, []).append(condition)
        assert sorted(sorted(c) for c in per_batch.values()) == [
            ["dp", "ds", "np"],
            ["dp", "ds", "np"],
            ["ds", "np"],
            ["ds", "np"],
        ]


def test_a_rejected_latest_generation_leaves_the_library_and_reopens(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, generations=3)
        s = _enter(db, experiment, "p1")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        dp.dp_teach(db, s, "two", ["input wood", "input wood"])
        phases.advance(db, s, "questionnaire")
        phases.finish(db, s, {})
        nxt = _enter(db, experiment, "p2")
        assert nxt.generation == 2
        plan = slots.repair_plan(db, s.slot_id)
        assert not plan.allowed and "Generation 2" in plan.explanation
        with pytest.raises(Conflict):
            slots.reopen(db, s.slot_id)
        phases.decline(db, nxt)  # generation 2 is free again
        plan = slots.repair_plan(db, s.slot_id)
        assert plan.allowed and plan.additions == 1
        assert "1 library addition(s) are withdrawn" in plan.explanation
        slots.reopen(db, s.slot_id)
        db.flush()  # as the commit will: then read back what was written
        db.refresh(s)
        assert (s.status, s.end_reason) == ("abandoned", "rejected")
        assert _slot(db, s).status == "open"
        assert db.scalars(
            select(LibraryEntry.status).where(LibraryEntry.session_id == s.id)
        ).all() == ["discarded"]
        assert _enter(db, experiment, "p3").generation == 1


@pytest.mark.parametrize(("status", "words"), [("draft", "not opened"), ("finished", "closed")])
def test_a_link_to_a_draft_or_closed_study_says_so_without_a_code(factory, status, words):
    with UnitOfWork(factory) as db:
        experiment = lifecycle.create(db, ExperimentConfig(conditions=["dp"], **CODES))
        if status == "finished":
            lifecycle.launch(db, experiment, 1)
            lifecycle.set_status(db, experiment, "finished")
        entry = assignment.enter(db, experiment.id, "p1", "study", "s-p1")
        assert entry.kind == "no_place" and entry.completion_code is None
        assert words in entry.message


def test_config_edits_before_launch_only(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = lifecycle.create(db, ExperimentConfig(conditions=["dp"], **CODES))
        config = lifecycle.config_of(experiment).model_copy(
            update={"consent_text": "# Hello\n\nEthics: X", "ethics_reference": "REC-1"}
        )
        lifecycle.update_config(db, experiment, config)
        assert lifecycle.config_of(experiment).ethics_reference == "REC-1"
        lifecycle.launch(db, experiment, 1, live=False)
        with pytest.raises(Conflict):
            lifecycle.update_config(db, experiment, config.model_copy(update={"generations": 3}))
        lifecycle.set_status(db, experiment, "live")
        with pytest.raises(Conflict):
            lifecycle.update_config(db, experiment, config)


def test_results_wait_for_enough_data_and_carry_their_n(factory) -> None:
    import pandas as pd

    from natprog.study.experiments import results

    few = pd.DataFrame(
        {
            "condition": ["dp", "dp", "np"],
            "chain": ["1", "1", "2"],
            "generation": [1, 2, 1],
            "items_built": [1, 2, 1],
            "submissions": [3, 4, 5],
            "library_size": [0, 1, 0],
        }
    )
    why = results.shortfall(few)
    assert why is not None and "dp: 2 session(s) over 2 generation(s)" in why
    assert "np: 1 session(s) over 1 generation(s)" in why
    rows = [
        {"condition": "dp", "term": "slope"},
        {"condition": "np", "term": "slope - slope[dp]"},
    ]
    assert [(r["n"], r["n_chains"]) for r in results._with_n(rows, few, "trends")] == [
        (2, 1),
        (3, 2),
    ]


def test_the_view_says_when_the_task_time_ran_out(factory) -> None:
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, batches=2)
        early = _enter(db, experiment, "p1")
        phases.advance(db, early, "instructions", agree=True)
        phases.advance(db, early, "task")
        phases.advance(db, early, "questionnaire")  # "I'm done" with time left
        assert views.view(db, early).time_up is False

        late = _enter(db, experiment, "p2")
        phases.advance(db, late, "instructions", agree=True)
        phases.advance(db, late, "task")
        _back(db, late, 10.5, "task_started_at", "task_ends_at")  # the 10 minutes are over
        phases.advance(db, late, "questionnaire")
        assert views.view(db, late).time_up is True


def test_a_library_listing_is_built_once_per_parsed_library_and_session(factory) -> None:
    """The view is built on most participant requests: its library rows are built once for
    a library and session and shared by later views, each session with its own `mine`."""
    with UnitOfWork(factory) as db:
        experiment = _experiment(db, batches=2)
        s, other = _enter(db, experiment, "p1"), _enter(db, experiment, "p2")
        phases.advance(db, s, "instructions", agree=True)
        phases.advance(db, s, "task")
        dp.dp_teach(db, s, "two", ["input wood", "input wood"])
        shared, rows = library_store.shared(db, s)
        first = views.library_view(shared, rows, s)
        again = views.library_view(shared, rows, s)
        assert again == first and again[0] is first[0]  # reused, not built again
        assert [item.mine for item in views.library_view(shared, rows, other)] == [False]
        assert [item.mine for item in first] == [True]  # the other's listing is its own
        dp.dp_teach(db, s, "three", ["input wood", "input wood", "input wood"])
        listed = views.view(db, s).library
        assert [(item.name, item.mine) for item in listed] == [("two", True), ("three", True)]
