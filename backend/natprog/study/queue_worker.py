"""`natprog worker`: planner searches taken from the RQ queue, with their outcomes written to
the database by the worker itself (see `natprog.jobs.rq_runner` for the API's side).

Each worker process runs one search at a time, in a work horse RQ forks per job. The horse
claims the job in the database (exactly one claim wins), listens for the cancel on Redis (and,
every second, in the database, in case Redis cannot deliver it), and records the outcome with
the API's own `apply_outcome`: what a search finds is recorded even while no API process is up.

How a worker's death is seen (each ends the job as an error, see `job_holders`):
- the horse dies alone (OOM, kill -9): its worker sees it exit and records the error at once;
- the worker dies: its horse dies with it (PR_SET_PDEATHSIG), and the job's heartbeat stops.
  The heartbeat is written by the worker's main process, not by the horse: idle while the
  horse searches, not niced (only the horse runs at NATPROG_WORKER_NICE) and without the
  search's GIL, it keeps beating on a saturated machine, so the stale limit can be short;
- the machine is lost or cut off: the heartbeat stops too.

Nothing here imports torch or the web stack: similarities arrive computed in the request.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys
import threading
from typing import Any

from redis import Redis
from redis.exceptions import RedisError
from rq import Worker
from rq.worker_pool import WorkerPool
from sqlalchemy.engine import Engine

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


def _watch(factory: Any, job_id: str, owner: str, flag: _Cancel, stop: threading.Event) -> None:
    """Stop the search if its cancel is in the database only, or the job is no longer ours."""
    while not stop.wait(job_holders.HORSE_CHECK):
        try:
            with factory() as db:
                state = job_holders.check(db, job_id, owner)
            if state is None or state:
                flag.set()  # cancelled, or no longer ours (failed as lost): stop searching
        except Exception:
            log.exception("database check of job %s failed", job_id)


def run_search(request: PlanRequest) -> str:
    """The RQ job: claim, search, record. Returns the job's final status (or why not run)."""
    settings = get_settings()
    # One connection, shared by the claim, the database check (a few ms a second) and the
    # outcome, which at worst waits for a check to end: with its worker's heartbeat, a
    # searching worker holds 2.
    engine = make_engine(settings.database_url, pool_size=1, max_overflow=0)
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
        watch = threading.Thread(
            target=_watch, args=(factory, request.job_id, owner, flag, stop), daemon=True
        )
        watch.start()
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


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with(parent: int) -> None:
    """Have the kernel SIGKILL this work horse when its worker dies (Linux).

    RQ puts each horse in a process group of its own, so a kill of the worker's group (or of
    the worker alone) would leave the horse searching with nobody to stop it hard or keep its
    job alive. Elsewhere (no prctl) a horse outlives its worker and records its outcome.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
            return
    except (OSError, AttributeError):
        log.warning("prctl is unavailable: a work horse may outlive its worker")
        return
    if os.getppid() != parent:
        os._exit(1)  # the worker died before the prctl: its job ends by the heartbeat


class _KeepAlive:
    """The worker's heartbeat on the job its horse runs, every WORKER_BEAT seconds, from a
    thread of the worker's main process that lives only while the horse does."""

    def __init__(self, engine: Engine, job_id: str) -> None:
        self._factory = session_factory(engine)
        self._job_id = job_id
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="job-heartbeat", daemon=True)

    def __enter__(self) -> _KeepAlive:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=10)  # a beat stuck on an unreachable database: leave it

    def _run(self) -> None:
        while True:
            try:
                with self._factory() as db:
                    if not job_holders.keep_alive(db, self._job_id):
                        return  # finished: nothing to keep alive
            except Exception:
                log.exception("heartbeat of job %s failed", self._job_id)
            if self._stop.wait(job_holders.WORKER_BEAT):
                return


class PlannerWorker(Worker):
    """An RQ worker that keeps its horse's job alive in the database, records a crashed
    search's error at once, and runs its horses (only them) at a lower CPU priority."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("work_horse_killed_handler", _record_crash)
        super().__init__(*args, **kwargs)
        self._beat_engine: Engine | None = None
        self._main_pid = os.getpid()

    def fork_work_horse(self, job: Any, queue: Any) -> None:
        self._main_pid = os.getpid()
        if self._beat_engine is None:
            # One connection, opened in this process and kept for its lifetime.
            url = get_settings().database_url
            self._beat_engine = make_engine(url, pool_size=1, max_overflow=0)
        super().fork_work_horse(job, queue)

    def main_work_horse(self, job: Any, queue: Any) -> None:
        """The horse, just forked: it must not use the worker's connection, dies with its
        worker, and searches at NATPROG_WORKER_NICE (threads it starts inherit it)."""
        if self._beat_engine is not None:
            self._beat_engine.dispose(close=False)  # the worker's socket: leave it to the worker
        _die_with(self._main_pid)
        nice = get_settings().worker_nice
        if nice:
            os.nice(nice)
        super().main_work_horse(job, queue)

    def monitor_work_horse(self, job: Any, queue: Any, execution: Any) -> None:
        assert self._beat_engine is not None
        with _KeepAlive(self._beat_engine, job.id):
            super().monitor_work_horse(job, queue, execution)

    def maintain_heartbeats(self, job: Any, execution: Any) -> None:
        """RQ's beat to Redis while the horse works. Redis down must not end the worker: its
        horse (which dies with it) would lose a search that can still record its outcome."""
        try:
            super().maintain_heartbeats(job, execution)
        except RedisError as err:
            log.warning("could not reach Redis while job %s runs: %s", job.id, err)

    def heartbeat(self, timeout: int | None = None, pipeline: Any = None) -> None:
        super().heartbeat(timeout, pipeline)
        if pipeline is None and not self.connection.hexists(self.key, "birth"):
            # Redis came back without its data (no persistence): register again, so that
            # the API counts this worker and can send it stop-job commands.
            self.connection.delete(self.key)
            self.register_birth()


def run_workers(processes: int) -> None:
    """Run `processes` worker processes (restarted if they die) until SIGINT/SIGTERM. Only
    their work horses are niced (`PlannerWorker.main_work_horse`): the workers themselves are
    idle, and keep their horses' jobs alive."""
    settings = get_settings()
    if not settings.queue_url:
        raise ValueError("set NATPROG_QUEUE_URL=redis://host:6379/0: the queue to take jobs from")
    pool = WorkerPool(
        [QUEUE],
        connection=connect(settings.queue_url),
        num_workers=processes,
        worker_class=PlannerWorker,
    )
    pool.start()
