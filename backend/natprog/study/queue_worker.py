"""`natprog worker`: planner searches taken from the RQ queue, with their outcomes written to
the database by the worker itself (see `natprog.jobs.rq_runner` for the API's side).

Each worker process runs one search at a time, in a work horse RQ forks per job. The horse
claims the job in the database (exactly one claim wins), keeps its heartbeat while the
search runs, listens for the cancel on Redis (and, at each heartbeat, in the database, in case
Redis cannot deliver it), and records the outcome with the API's own `apply_outcome`: what a
search finds is recorded even while no API process is up.

Nothing here imports torch or the web stack: similarities arrive computed in the request.
"""

from __future__ import annotations

import logging
import os
import threading
from typing import Any

from redis import Redis
from redis.exceptions import RedisError
from rq import Worker
from rq.worker_pool import WorkerPool

from natprog.db import make_engine, session_factory
from natprog.db.models import PlannerJob
from natprog.jobs.rq_runner import CANCEL_CHANNEL, CANCEL_KEY, QUEUE, connect
from natprog.jobs.runner import JobOutcome, PlanRequest, process_name
from natprog.jobs.worker import execute
from natprog.planning.search import release
from natprog.settings import get_settings
from natprog.study import job_holders, search_jobs

log = logging.getLogger(__name__)


class _Cancel:
    """The planner's cancel flag for one search: set by the Redis listener or the heartbeat."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def set(self) -> None:
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()


def _listen(redis: Redis, job_id: str, flag: _Cancel) -> Any:
    """Subscribe to cancels before checking the cancel key, so none falls in between."""
    pubsub = redis.pubsub(ignore_subscribe_messages=True)

    def on_message(message: dict[str, Any]) -> None:
        if message.get("data") in (job_id, job_id.encode()):
            flag.set()

    pubsub.subscribe(**{CANCEL_CHANNEL: on_message})
    pubsub.get_message(timeout=1.0)  # the subscription's confirmation: it is active now
    if redis.exists(CANCEL_KEY.format(job_id)):
        flag.set()
    return pubsub.run_in_thread(sleep_time=0.02, daemon=True)


def _heartbeat(factory: Any, job_id: str, owner: str, flag: _Cancel, stop: threading.Event):
    while not stop.wait(job_holders.HEARTBEAT):
        try:
            with factory() as db:
                state = job_holders.beat_and_check(db, job_id, owner)
            if state is None or state:
                flag.set()  # cancelled, or no longer ours (failed as lost): stop searching
        except Exception:
            log.exception("heartbeat of job %s failed", job_id)


def run_search(request: PlanRequest) -> str:
    """The RQ job: claim, search, record. Returns the job's final status (or why not run)."""
    settings = get_settings()
    # Two connections at most: the search's claim and outcome, and its heartbeat thread.
    engine = make_engine(settings.database_url, pool_size=2, max_overflow=0)
    factory = session_factory(engine)
    owner = process_name(f"rq:{os.environ.get('RQ_WORKER_ID', 'worker')[:12]}")
    try:
        with factory() as db:
            if not job_holders.claim(db, request.job_id, owner):
                return "not run: no longer queued"
        flag = _Cancel()
        listener = None
        redis = connect(settings.queue_url) if settings.queue_url else None
        if redis is not None:
            try:
                listener = _listen(redis, request.job_id, flag)
            except RedisError:
                log.warning("cancels for job %s come from the database only", request.job_id)
        stop = threading.Event()
        beat = threading.Thread(
            target=_heartbeat, args=(factory, request.job_id, owner, flag, stop), daemon=True
        )
        beat.start()
        try:
            outcome = execute(request, flag)  # type: ignore[arg-type]
            outcome = JobOutcome(
                outcome.job_id,
                outcome.status,
                outcome.result,
                outcome.error,
                os.getpid(),
                outcome.seconds,
            )
            stop.set()
            with factory() as db:
                search_jobs.apply_outcome(db, outcome)
        finally:
            # Only once the outcome is recorded: stopping the listener waits for its thread's
            # read of Redis to time out (20 ms), which would delay a cancel's report.
            stop.set()
            if listener is not None:
                listener.stop()
        release()
        if redis is not None:
            redis.close()
        return outcome.status
    finally:
        engine.dispose()


def _record_crash(job: Any, retpid: int, ret_val: int, rusage: Any) -> None:
    """RQ saw a work horse die (OOM, kill): fail its job now rather than at the sweep."""
    engine = make_engine(get_settings().database_url)
    try:
        with session_factory(engine)() as db:
            row = db.get(PlannerJob, job.id)
            if row is not None:
                reason = f"worker crashed (wait status {ret_val}) while running the job"
                job_holders.finish(db, row, "error", reason)
    except Exception:
        log.exception("could not record the crash of job %s", job.id)
    finally:
        engine.dispose()


class PlannerWorker(Worker):
    """An RQ worker that records a crashed search's error in the database at once."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("work_horse_killed_handler", _record_crash)
        super().__init__(*args, **kwargs)

    def heartbeat(self, timeout: int | None = None, pipeline: Any = None) -> None:
        super().heartbeat(timeout, pipeline)
        if pipeline is None and not self.connection.hexists(self.key, "birth"):
            # Redis came back without its data (no persistence): register again, so that
            # the API counts this worker and can send it stop-job commands.
            self.connection.delete(self.key)
            self.register_birth()


def run_workers(processes: int) -> None:
    """Run `processes` worker processes (restarted if they die) until SIGINT/SIGTERM."""
    settings = get_settings()
    if not settings.queue_url:
        raise ValueError("set NATPROG_QUEUE_URL=redis://host:6379/0: the queue to take jobs from")
    if settings.worker_nice:
        os.nice(settings.worker_nice)  # inherited by every worker and work horse
    pool = WorkerPool(
        [QUEUE],
        connection=connect(settings.queue_url),
        num_workers=processes,
        worker_class=PlannerWorker,
    )
    pool.start()
