"""DS/NP search problems as planner jobs: submit, poll and cancel.

The job's row is written (queued) and committed before the runner sees it, and its outcome
is written by the runner's callback (`outcomes`): the database is the one place any API
process reads a job's state from.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import ColumnElement, bindparam, case, func, or_, select
from sqlalchemy.orm import Session, aliased, object_session

from natprog.craftlite import require_craftable
from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.db.unit_of_work import after_commit, step
from natprog.jobs import JobRunner, PlanRequest, RunnerUnavailable
from natprog.planning.proposers import get as get_proposer
from natprog.states import ACTIVE_JOB, FINAL_JOB, JobStatus
from natprog.study import events, library_store
from natprog.study.errors import Conflict, Invalid, NotFound, Unavailable
from natprog.study.searches import job_holders
from natprog.study.searches.view_models import JobView, PlanResultView
from natprog.study.sessions.access import (
    active_job,
    config_for,
    context_for,
    touch,
)
from natprog.study.sessions.ending import require_task
from natprog.systems import DSLibrary, NPLibrary, check_hint

Similarity = Callable[[str, list[str]], Mapping[str, float]]
FINAL = FINAL_JOB


def _check(session: StudySession, goal: str, hint: str) -> tuple[str, str]:
    if session.condition not in ("ds", "np"):
        raise Conflict("this session uses direct programming: there are no search problems")
    try:
        return require_craftable(goal), check_hint(hint)
    except ValueError as err:
        raise Invalid(str(err)) from None


class StaleScores(Exception):
    """The scores computed before the write do not cover the library the write sees (entries
    were added in between): the caller computes the missing ones, outside the lock, and tries
    again."""

    def __init__(self, missing: list[str]) -> None:
        super().__init__(f"{len(missing)} library hints were not scored")
        self.missing = missing


class Scores:
    """A `Similarity` that only answers from scores computed beforehand, so that no model
    runs while the session lock (on SQLite: every participant's write gate) is held."""

    def __init__(self, hint: str, scores: Mapping[str, float]) -> None:
        self.hint = hint
        self.scores = dict(scores)

    def __call__(self, query: str, texts: list[str]) -> Mapping[str, float]:
        assert query == self.hint, "scored for another hint"
        missing = [t for t in dict.fromkeys(texts) if t not in self.scores]
        if missing:
            raise StaleScores(missing)
        return {t: self.scores[t] for t in texts}


def to_score(db: Session, session: StudySession, goal: str, hint: str) -> tuple[str, list[str]]:
    """What a search about to be submitted needs scored, read before the write: its checked
    hint and its library's hints (none when its proposer does not use similarity). Refuses
    what `submit` would refuse, so that no model runs for a search that cannot start."""
    require_task(session)
    goal, hint = _check(session, goal, hint)
    config = config_for(db, session)
    if not get_proposer(config.proposer).needs_similarity:
        return hint, []
    library = library_store.shared(db, session)[0].library
    assert isinstance(library, DSLibrary | NPLibrary)
    return hint, [e.hint for e in library.entries]


def submit(
    db: Session,
    runner: JobRunner,
    session: StudySession,
    goal: str,
    hint: str,
    similarity: Similarity | None,
    budget_expansions: int | None = None,
) -> PlannerJob:
    """Queue a search. `budget_expansions` (rehearsal sessions only) bounds it in expansions
    as the simulation does; its wall clock is then the task's time left, not the solver
    timeout, so the budget and not the machine's speed decides where it ends."""
    require_task(session)
    goal, hint = _check(session, goal, hint)
    if budget_expansions is not None and not session.rehearsal:
        raise Invalid("budget_expansions is for rehearsal sessions only")
    if active_job(db, session) is not None:
        raise Conflict("a search is already running: wait for it or cancel it first", "job_running")
    config = config_for(db, session)
    ctx = context_for(session, config)
    # The parsed library this process shares between requests (read only here: the search
    # gets its JSON), not a fresh parse of every row as `library_for` would make.
    library = library_store.shared(db, session)[0].library
    assert isinstance(library, DSLibrary | NPLibrary)
    scores = None
    needs_similarity = get_proposer(config.proposer).needs_similarity
    if needs_similarity and similarity is not None and library.entries:
        scores = dict(similarity(hint, [e.hint for e in library.entries]))
    touch(session)
    session.submissions += 1
    job = PlannerJob(
        id=secrets.token_hex(8),
        experiment_id=session.experiment_id,
        session_id=session.id,
        status=JobStatus.QUEUED,
        goal=goal,
        hint=hint,
        system=session.condition,
        proposer=config.proposer if scores is not None or not needs_similarity else "naive",
        created_at=utcnow(),
        owner=getattr(runner, "holder", None),
        heartbeat_at=utcnow(),
    )
    db.add(job)
    events.log(
        db,
        session.experiment_id,
        "job_submitted",
        # The start state too, so that `natprog replay` can re-run the request exactly.
        {
            "job_id": job.id,
            "goal": goal,
            "hint": hint,
            "library_size": len(library),
            "state": session.state,
        },
        session,
    )
    request = PlanRequest(
        job_id=job.id,
        system=session.condition,
        library=library.to_json(),
        book_choice=ctx.book.choice,
        state=session.state,
        goal=goal,
        hint=hint,
        proposer=job.proposer,
        similarity=scores,
        timeout=max(1.0, task_seconds_left(session))
        if budget_expansions is not None
        else min(config.solver_timeout, max(1.0, task_seconds_left(session))),
        max_len=config.max_len,
        max_expansions=budget_expansions,
    )

    def hand_over() -> None:
        """Once the job's row is committed: a runner may start it at once."""
        try:
            runner.submit(request)
        except RunnerUnavailable as err:
            # Recorded as an error (the participant may search again as soon as it is back).
            with step(db, "record the queue's refusal"):
                job_holders.record_final(db, job, "error", f"the search could not be queued: {err}")
            raise Unavailable(
                "searches are unavailable for a moment (the search queue is unreachable): "
                "please try again in a minute",
                "queue_unavailable",
            ) from None

    after_commit(db, hand_over)
    return job


def task_seconds_left(session: StudySession) -> float:
    """Seconds until the task ends, negative once it has (a late plan is not applied)."""
    assert session.task_ends_at is not None
    return (session.task_ends_at - utcnow()).total_seconds()


def _job(db: Session, session: StudySession, job_id: str) -> PlannerJob:
    job = db.get(PlannerJob, job_id)
    if job is None or job.session_id != session.id:
        raise NotFound(f"no job {job_id!r} in this session")
    return job


# When the app should poll a job again (`poll_after_ms` in its view). The job poll is most of
# the API's requests under load, and the searches that wait in the queue are most of the
# polls (issue 11's load, 200 participants on 2 workers: up to 120 queued, 2 running), so:
# - running: every 250 ms. The participant watches its clock, a plan found is carried out as
#   soon as it is seen, and only as many searches run as there are workers.
# - queued: 500 ms for the next one in line, 250 ms more per search ahead of it, at most 2 s.
#   A queued search can start only once every search ahead of it has started, each needing a
#   worker to come free; the later it is in line the less a late look costs (at most 2 s
#   before the participant sees it start, and its position is refreshed as often). By this
#   schedule 120 queued searches poll ~63 times a second, not 480 as at 250 ms.
# - being cancelled: every 250 ms, for the participant who waits for it to stop.
# - final: null (nothing more will change).
RUNNING_POLL_MS = 250
QUEUED_POLL_MS = 500
QUEUED_POLL_STEP_MS = 250
MAX_POLL_MS = 2000


def poll_after_ms(status: JobStatus, queue_position: int | None, cancelling: bool) -> int | None:
    """The server's advice on when to poll a job again, in ms (see above); None once final."""
    if status in FINAL:
        return None
    if status != JobStatus.QUEUED or queue_position is None or cancelling:
        return RUNNING_POLL_MS
    return min(MAX_POLL_MS, QUEUED_POLL_MS + QUEUED_POLL_STEP_MS * queue_position)


def _ahead_of(job_created_at: Any, job_id: Any) -> ColumnElement[int]:
    """Queued jobs submitted before the one given (by submission time, then id for a tie).

    One queue serves every experiment (the RQ queue, or the single server's local pool),
    so every queued job counts. Counted from ix_planner_jobs_queue alone.
    """
    ahead = aliased(PlannerJob)
    return (
        select(func.count())
        .select_from(ahead)
        .where(
            ahead.status == JobStatus.QUEUED,
            ahead.created_at <= job_created_at,
            or_(ahead.created_at < job_created_at, ahead.id < job_id),
        )
        .scalar_subquery()
    )


# Built once: building these selects (an alias, a correlated count) cost more than running
# them, on the most frequent request under load (the job poll, 7% of an API process's CPU in
# a py-spy profile of issue 11's load). Each call only binds its values.
_POSITION = select(
    _ahead_of(
        bindparam("created_at", type_=PlannerJob.created_at.type),
        bindparam("id", type_=PlannerJob.id.type),
    )
)
_READ = select(
    PlannerJob,
    case(
        (PlannerJob.status == JobStatus.QUEUED, _ahead_of(PlannerJob.created_at, PlannerJob.id)),
        else_=None,
    ),
).where(PlannerJob.id == bindparam("job_id"))


def queue_position(db: Session, job: PlannerJob) -> int | None:
    """How many queued jobs were submitted before `job`; None unless it is queued."""
    if job.status != JobStatus.QUEUED:
        return None
    return db.scalar(_POSITION, {"created_at": job.created_at, "id": job.id})


def _read(db: Session, session: StudySession, job_id: str) -> tuple[PlannerJob, int | None]:
    """The job and its place in the queue in one statement (the job poll is the most
    frequent request): the count runs only while the job is queued."""
    row = db.execute(_READ, {"job_id": job_id}).one_or_none()
    if row is None or row[0].session_id != session.id:
        raise NotFound(f"no job {job_id!r} in this session")
    return row[0], row[1]


def view(job: PlannerJob) -> JobView:
    """The job as the app sees it, its place in the queue counted in the job's own database
    session when it is queued (after a submit or a cancel)."""
    db = object_session(job)
    return _view(job, queue_position(db, job) if db is not None else None)


def _view(job: PlannerJob, position: int | None) -> JobView:
    if job.status != JobStatus.QUEUED:
        position = None
    end = job.finished_at or utcnow()
    final = job.status in FINAL
    return JobView(
        id=job.id,
        status=job.status,
        goal=job.goal,
        hint=job.hint,
        elapsed=round((end - job.created_at).total_seconds(), 3),
        queued_seconds=None
        if job.started_at is None
        else round((job.started_at - job.created_at).total_seconds(), 3),
        cancel_requested=job.cancel_requested,
        queue_position=position,
        poll_after_ms=poll_after_ms(job.status, position, job.cancel_requested),
        # The stored outcome (the worker's JSON) is validated into its model: it is data read
        # back, not a value built here.
        result=None
        if not final or job.result is None
        else PlanResultView.model_validate(job.result),
        error=job.error if final else None,
    )


def get(db: Session, session: StudySession, job_id: str) -> JobView:
    return _view(*_read(db, session, job_id))


@dataclass
class Cancelled:
    """What a cancel answers: the job's view, replaced after the commit if the runner
    finished the job at once when told (so read `view` once the write has returned)."""

    view: JobView


def cancel(db: Session, runner: JobRunner, session: StudySession, job_id: str) -> Cancelled:
    """Ask for a job to stop. A job whose holder is gone (its heartbeat is stale) is finished
    at once: nobody else would ever finish it. The runner is told after the commit."""
    job = _job(db, session, job_id)
    answer = Cancelled(view(job))
    if job.status in ACTIVE_JOB and not job.cancel_requested:
        job.cancel_requested = True
        touch(session)
        events.log(db, session.experiment_id, "job_cancel_requested", {"job_id": job.id}, session)
        if job.status == JobStatus.QUEUED:
            # Not started yet: finished in the same commit as the request, so the job is final
            # the moment the cancel is acknowledged. No worker can take it any more (a claim
            # needs it queued and not cancelled; exactly one of the two updates wins).
            job_holders.record_final(db, job, JobStatus.CANCELLED, only=(JobStatus.QUEUED,))

        def tell_runner() -> None:
            """After the commit (on SQLite an open transaction would hold the write lock
            that the runner's own record of a job it finishes needs): the runner drops a
            queued job from its queue, or stops the search."""
            if runner.cancel(job.id):
                db.refresh(job)  # a runner may finish a job at once (in its own session)
                answer.view = view(job)

        after_commit(db, tell_runner)
    if job_holders.is_orphan(job, job_holders.STALE):
        job_holders.record_final(
            db, job, JobStatus.CANCELLED, "cancelled: the process running it had stopped"
        )
    answer.view = view(job)
    return answer
