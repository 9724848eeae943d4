"""Who holds each unfinished planner job, and failing the jobs whose holder has died.

Every queued or running job names its holder (`PlannerJob.owner`) — the API process whose
local pool runs it, "rq:queued" while it waits in the Redis queue, or the RQ worker running
it — and the holder refreshes the job's `heartbeat_at` every `HEARTBEAT` seconds (an RQ
worker: every `WORKER_BEAT`, from its main process). A job whose heartbeat is older than the
stale limit has lost its holder (a process killed outright leaves no other trace): the sweep
fails it, so its participant sees an error and may search again within seconds rather than
being refused for the full solver limit.

Heartbeats carry the writer's clock and the sweep compares them with its own: the machines'
clocks must agree (NTP) to well under a second, a fraction of a worker's 3 s limit.
"""

from __future__ import annotations

from collections.abc import Iterable
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import CursorResult, Result, or_, select, update
from sqlalchemy.orm import Session

from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.states import ACTIVE_JOB, JobStatus
from natprog.study import events

# A holder beats every HEARTBEAT seconds; one silent for STALE seconds is presumed dead. The
# sweep also runs every HEARTBEAT seconds, so a dead API process's jobs end within STALE + 2
# HEARTBEAT (6 s: issue 8 asks for 10). STALE leaves room for a loaded machine, where the
# API's beat shares its process with requests (docs/decisions.md D3).
HEARTBEAT = 0.5
STALE = 5.0
# An RQ worker's jobs are kept alive by a thread of the worker process, not by its search
# process: the worker is idle while its search process searches, runs at nice 0 (only the
# search process is niced) and shares no GIL with the search, so its beat (every WORKER_BEAT
# s) does not lag with the search's CPU priority (docs/decisions.md D3). A worker killed
# outright (its search process dies with it: PR_SET_PDEATHSIG), or a machine gone silent,
# then ends as an error within STALE_WORKER + HEARTBEAT (+ the sweep's own run) of its last
# beat, under the 5 s issue 11 asks. A search process that dies alone is reported at once
# by its worker, which sees its pipe close.
WORKER_BEAT = 0.5
STALE_WORKER = 3.0
# How often a searching worker looks in the database for a cancel Redis could not deliver, or
# for its job having been ended without it (then it stops the search).
HORSE_CHECK = 1.0
QUEUED = "rq:queued"  # jobs waiting in the Redis queue: kept alive by the API processes


def stale_limit(owner: str | None, stale: float) -> float:
    """How long `owner` may stay silent: `stale` for an API process or the queue,
    STALE_WORKER for an RQ worker."""
    if is_worker(owner):
        return STALE_WORKER
    return stale


def is_worker(owner: str | None) -> bool:
    """An RQ worker holds the job (not the API processes' "rq:queued")."""
    return owner is not None and owner.startswith("rq:") and owner != QUEUED


LOST = "the search was lost: the process running it stopped"


def _rowcount(result: Result[Any]) -> int:
    """Rows an UPDATE changed (Session.execute is typed as returning any Result)."""
    assert isinstance(result, CursorResult)
    return result.rowcount


def beat(db: Session, owner: str, job_ids: Iterable[str] | None = None) -> int:
    """Refresh the heartbeat of `owner`'s unfinished jobs (only `job_ids`, if given); how
    many it refreshed. In the caller's unit of work: a beat counts once it is committed."""
    query = update(PlannerJob).where(PlannerJob.owner == owner, PlannerJob.status.in_(ACTIVE_JOB))
    if job_ids is not None:
        ids = list(job_ids)
        if not ids:
            return 0
        query = query.where(PlannerJob.id.in_(ids))
    return _rowcount(db.execute(query.values(heartbeat_at=utcnow())))


def claim(db: Session, job_id: str, owner: str) -> bool:
    """Take a queued job for `owner` (an RQ worker): running, held and alive from now on.

    False if it is no longer queued (cancelled, failed as lost, or taken by another worker:
    exactly one claim wins, by the conditional update). A job whose cancel was asked for
    while it waited is finished as cancelled here instead of being run. In the caller's unit
    of work, which must commit before the search is handed over (`queue_worker.Runtime.run`):
    until then the job is not this worker's.
    """
    now = utcnow()
    won = _rowcount(
        db.execute(
            update(PlannerJob)
            .where(
                PlannerJob.id == job_id,
                PlannerJob.status == JobStatus.QUEUED,
                PlannerJob.cancel_requested.is_(False),
            )
            .values(status=JobStatus.RUNNING, owner=owner, heartbeat_at=now, started_at=now)
        )
    )
    if not won:  # the update wrote nothing: the same transaction may end the job instead
        job = db.get(PlannerJob, job_id)
        if job is not None and job.status == JobStatus.QUEUED and job.cancel_requested:
            record_final(db, job, JobStatus.CANCELLED)
    return bool(won)


def keep_alive(db: Session, job_id: str) -> bool:
    """An RQ worker's heartbeat on the job it runs (from its heartbeat thread, which knows the
    job but not the owner name the job was claimed under). False once the job is finished: a
    job failed as lost is never brought back. In the caller's unit of work."""
    n = _rowcount(
        db.execute(
            update(PlannerJob)
            .where(PlannerJob.id == job_id, PlannerJob.status.in_(ACTIVE_JOB))
            .values(heartbeat_at=utcnow())
        )
    )
    return bool(n)


def check(db: Session, job_id: str, owner: str) -> bool | None:
    """A searching worker's look at its job: True if a cancel was asked for (the fallback when
    Redis cannot deliver it), None if the job is no longer this worker's (failed as lost,
    say). Reads only: the heartbeat is `keep_alive`'s."""
    row = db.execute(
        select(PlannerJob.owner, PlannerJob.status, PlannerJob.cancel_requested).where(
            PlannerJob.id == job_id
        )
    ).one_or_none()
    if row is None or row.owner != owner or row.status not in ACTIVE_JOB:
        return None
    return bool(row.cancel_requested)


def is_orphan(job: PlannerJob, stale: float, now: datetime | None = None) -> bool:
    """An unfinished job whose holder has not been heard of for `stale` seconds."""
    if job.status not in ACTIVE_JOB:
        return False
    seen = job.heartbeat_at or job.created_at
    return seen < (now or utcnow()) - timedelta(seconds=stale_limit(job.owner, stale))


def record_final(
    db: Session,
    job: PlannerJob,
    status: str,
    error: str | None = None,
    *,
    result: dict[str, Any] | None = None,
    seconds: float | None = None,
    only: tuple[str, ...] = ACTIVE_JOB,
    event: dict[str, Any] | None = None,
    amend: bool = False,
) -> bool:
    """The one write of a job's final status, whoever ends it (its outcome, a cancel while
    queued, a worker's cancel, the lost-job sweeps): a conditional update of a job in one of
    the `only` states, so that two writers (two processes, a late outcome, a worker's claim)
    cannot both end or take it, with its `job_finished` event (`event`: that event's fields,
    when they say more than the status). `amend`: the job is already final as `status` and
    only gets the `error` it lacks (a hard stop after a recorded cancel), with no event.
    In the caller's transaction; False if another writer got there first."""
    now = utcnow()
    where = [PlannerJob.id == job.id, PlannerJob.status.in_(only)]
    if amend:
        where.append(PlannerJob.error.is_(None))
        values: dict[str, Any] = {"error": error}
    else:
        values = {"status": status, "error": error, "finished_at": now}
        if result is not None:
            values["result"] = result
        if seconds is not None:
            values["seconds"] = seconds
    won = _rowcount(db.execute(update(PlannerJob).where(*where).values(**values)))
    db.refresh(job)
    if won and not amend:
        if job.started_at is None:
            job.started_at = job.created_at
        session = db.get(StudySession, job.session_id)
        payload = event or {
            "job_id": job.id,
            "status": status,
            **({"error": error} if error else {}),
        }
        events.log(db, job.experiment_id, "job_finished", {"job_id": job.id, **payload}, session)
    return bool(won)


def fail_orphans(db: Session, stale: float) -> int:
    """Fail every unfinished job whose holder has been silent too long (`stale` seconds;
    an RQ worker: STALE_WORKER)."""
    cutoff = utcnow() - timedelta(seconds=min(stale, STALE_WORKER))
    candidates = list(
        db.scalars(
            select(PlannerJob).where(
                PlannerJob.status.in_(ACTIVE_JOB),
                or_(
                    PlannerJob.heartbeat_at < cutoff,
                    PlannerJob.heartbeat_at.is_(None) & (PlannerJob.created_at < cutoff),
                ),
            )
        )
    )
    now = utcnow()
    lost = [job for job in candidates if is_orphan(job, stale, now)]
    return sum(record_final(db, job, JobStatus.ERROR, LOST) for job in lost)
