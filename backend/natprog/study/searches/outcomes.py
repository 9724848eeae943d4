"""What a planner job's end does: its final status, and a found plan run on the session.

The runner's callback (in the API process) or the RQ worker itself records the outcome
here, under the session's lock: a solved plan is executed on the session's state, the goals
it makes are scored, and what the system learnt is staged in the chain's library, all in
one unit of work. A job's final status is written by `job_holders.record_final` only; a job
already final is left alone.
"""

from __future__ import annotations

from collections.abc import Callable
from datetime import timedelta
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from natprog.craftlite import ExecutionError, State, parse_action, run
from natprog.db import unit_of_work
from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.jobs import JobOutcome
from natprog.states import ACTIVE_JOB, JobStatus, Phase, SessionStatus
from natprog.study import events, library_store
from natprog.study.searches.job_holders import record_final
from natprog.study.searches.search_jobs import FINAL, task_seconds_left
from natprog.study.sessions.access import (
    config_for,
    context_for,
    lock_id,
    record_built,
)
from natprog.systems import DSLibrary, NPLibrary, PlanNode


def mark_running(db: Session, job_id: str) -> None:
    """A job the runner has started: shown as running rather than queued."""
    job = db.get(PlannerJob, job_id)
    if job is not None and job.status == JobStatus.QUEUED:
        job.status, job.started_at = JobStatus.RUNNING, utcnow()


def apply_outcome(db: Session, outcome: JobOutcome) -> None:
    """Record a finished job; when solved, execute its plan and stage what was learnt."""
    job = db.get(PlannerJob, outcome.job_id)
    if job is None:
        return
    if job.status in FINAL:
        _note_hard_stop(db, job, outcome)
        return
    # The session first (as every writer locks it), then the job read again under it: the
    # plan is applied to the state as the participant's last write left it.
    session = lock_id(db, job.session_id)
    assert session is not None
    db.refresh(job)
    if job.status in FINAL:
        return
    status, error = JobStatus(outcome.status), outcome.error
    payload: dict[str, Any] = {
        "job_id": job.id,
        "status": outcome.status,
        "seconds": outcome.seconds,
    }
    if outcome.error:
        payload["error"] = outcome.error
    # A savepoint: a writer that does not lock the session (the lost-job sweep) may end the
    # job first; its end then stands and the plan is not applied.
    with unit_of_work.savepoint(db) as part:
        if outcome.status == JobStatus.SOLVED and outcome.result is not None:
            applied = _apply_plan(db, session, outcome.result)
            if applied.get("error"):  # the plan does not run on the state as it is now
                status, error = JobStatus.ERROR, applied.pop("error")
            payload.update(applied)
        won = record_final(
            db, job, status, error, result=outcome.result, seconds=outcome.seconds, event=payload
        )
        if not won:
            part.undo()


def _note_hard_stop(db: Session, job: PlannerJob, outcome: JobOutcome) -> None:
    """A job its worker recorded as cancelled when the cancel arrived (queue_worker
    `Runtime.cancel`) whose search then ignored its flag and was stopped hard: the
    runner's report of the hard stop is kept as the job's error, as when it ends the job."""
    if outcome.error and job.error is None and job.status == outcome.status == JobStatus.CANCELLED:
        record_final(
            db, job, JobStatus.CANCELLED, outcome.error, only=(JobStatus.CANCELLED,), amend=True
        )


def _apply_plan(db: Session, session: StudySession, result: dict[str, Any]) -> dict[str, Any]:
    """Run a found plan on the session's state; what it did, for the job's event (with
    `error` when the plan does not run on the state as it is now: the job is then an error)."""
    if (
        session.status != SessionStatus.ACTIVE
        or session.phase != Phase.TASK
        or task_seconds_left(session) < -1.0
    ):
        return {"applied": False, "reason": "the task had ended when the plan was found"}
    config = config_for(db, session)
    ctx = context_for(session, config)
    before = State.from_json(session.state)
    try:
        after = run(ctx.book, before, [parse_action(a) for a in result["actions"]])
    except (ExecutionError, ValueError) as err:
        reason = f"the plan does not run on the current state: {err}"
        return {"applied": False, "reason": reason, "error": reason}
    session.state = after.to_json()
    built = record_built(session, ctx, before, after)
    # A library of its own (`library_for`), not the shared parse: `learn` adds to it.
    library, _ = library_store.library_for(db, session)
    assert isinstance(library, DSLibrary | NPLibrary)
    tree = PlanNode.from_json(result["tree"])
    added = library.learn(tree, {"generation": session.generation, "session": session.id})
    rows = library_store.stage(db, session, library, added)
    if rows:
        events.log(
            db, session.experiment_id, "library_add", {"entries": [r.entry for r in rows]}, session
        )
    return {"applied": True, "built": built, "actions": len(result["actions"]), "learnt": len(rows)}


def fail_lost(db: Session, older_than: float | None = None) -> int:
    """Mark jobs whose worker is gone as errors, so no participant waits on them forever.

    With `older_than` (seconds), only jobs submitted that long ago: any API process may run
    this, since a job that outlived its solver limit by that much has lost its worker.
    Without it, every unfinished job: right for a single-process server that is starting.
    """
    query = select(PlannerJob).where(PlannerJob.status.in_(ACTIVE_JOB))
    if older_than is not None:
        query = query.where(PlannerJob.created_at < utcnow() - timedelta(seconds=older_than))
    error = "the search was lost: the server process running it stopped"
    return sum(record_final(db, job, JobStatus.ERROR, error) for job in list(db.scalars(query)))


def make_start_callback(factory: sessionmaker) -> Callable[[str, int], None]:
    def on_start(job_id: str, _pid: int) -> None:
        unit_of_work.run(factory, lambda db: mark_running(db, job_id))

    return on_start


def make_callback(factory: sessionmaker) -> Callable[[JobOutcome], None]:
    def on_done(outcome: JobOutcome) -> None:
        unit_of_work.run(factory, lambda db: apply_outcome(db, outcome))

    return on_done
