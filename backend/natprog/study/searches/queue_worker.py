"""`natprog worker`: planner searches taken from the RQ queue, with their outcomes written to
the database by the worker itself (see `natprog.jobs.rq_runner` for the API's side).

Each worker process runs one search at a time. It does not fork per job: RQ's fork and the
set-up a fresh process needs cost far more CPU than a quick search (docs/decisions.md D1).
A worker process instead owns,
for its whole life, two database connections (claim and outcome; heartbeat), one cancel
subscription on RQ's own pubsub connection, and ONE search process: a child of the local
pool's kind (`natprog.jobs.pool`, `natprog.jobs.worker.main`), spawned without the web or
database stacks, niced to NATPROG_WORKER_NICE and killed by the kernel if its worker dies.
The worker claims the job in the database (exactly one claim wins), hands the request to the
child, keeps the job alive and looks for a cancel in the database (in case Redis cannot
deliver it) while the child searches, and records the outcome with the API's own
`apply_outcome`: what a search finds is recorded even while no API process is up.

How a search is stopped or lost (each ends the job, see `job_holders`):
- cancelled: the cancel arrives on Redis (or in the database) and sets the child's flag;
- stopped hard (RQ's stop-job command, for a search that ignores its cancel): the worker
  SIGKILLs the child (`kill_horse`) and starts a fresh one; the API reports "cancelled";
- past RQ's job timeout (a stuck search): the worker kills the child and records an error;
- the child dies alone (OOM, kill -9): the worker sees its pipe close and records the error
  at once, then starts a fresh child;
- the worker dies: its child dies with it (PR_SET_PDEATHSIG) and the job's heartbeat stops.
  The heartbeat is written by the worker's main process, not by the child: idle while the
  child searches, not niced and without the search's GIL, it keeps beating on a saturated
  machine, so the stale limit can be short;
- the machine is lost or cut off: the heartbeat stops too.

Nothing here imports torch or the web stack: similarities arrive computed in the request.
"""

from __future__ import annotations

import logging
import secrets
import socket
import threading
import time
from functools import partial
from typing import Any

from redis import Redis
from redis.exceptions import RedisError
from rq import SimpleWorker
from rq.worker_pool import WorkerPool
from sqlalchemy.orm import Session, sessionmaker

from natprog.db import make_engine, session_factory, unit_of_work
from natprog.db.models import PlannerJob
from natprog.heap import freeze_startup_objects
from natprog.jobs.pool import PoolWorker
from natprog.jobs.rq_runner import CANCEL_CHANNEL, CANCEL_KEY, QUEUE, connect
from natprog.jobs.runner import JobOutcome, PlanRequest
from natprog.settings import get_settings
from natprog.states import JobStatus
from natprog.study.searches import job_holders, outcomes
from natprog.study.searches.search_process import ChildDied, Searcher

log = logging.getLogger(__name__)


class StoppedHard(Exception):
    """The search was stopped by RQ's stop-job command: RQ records the job as stopped, and
    the API (which sent the command) reports it as cancelled."""


class _Beat:
    """The heartbeat of the job the worker runs, every WORKER_BEAT seconds, and its look in
    the database for a cancel Redis could not deliver (or for the job having been ended
    without it) every HORSE_CHECK seconds: one thread and one connection for the worker's
    life, beating only while a job runs."""

    def __init__(self, factory: sessionmaker[Session], runtime: Runtime) -> None:
        self._factory = factory
        self._runtime = runtime
        self._cond = threading.Condition()
        self._job: tuple[str, str] | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="job-heartbeat", daemon=True)
        self._thread.start()

    def watch(self, job_id: str, owner: str) -> None:
        with self._cond:
            self._job = (job_id, owner)
            self._cond.notify()

    def unwatch(self) -> None:
        with self._cond:
            self._job = None

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._job = None
            self._cond.notify()

    def _run(self) -> None:
        checks_every = max(1, round(job_holders.HORSE_CHECK / job_holders.WORKER_BEAT))
        while True:
            with self._cond:
                while self._job is None and not self._closed:
                    self._cond.wait()
                if self._closed or self._job is None:
                    return
                job = self._job
            beats = 0
            while True:
                time.sleep(job_holders.WORKER_BEAT)
                with self._cond:
                    if self._job != job or self._closed:
                        break
                job_id, owner = job
                beats += 1
                due = beats % checks_every == 0
                try:
                    look = partial(_beat_and_look, job_id=job_id, owner=owner, look=due)
                    state = unit_of_work.run(self._factory, look)
                    if state is None or state:
                        # Cancelled (recorded), or no longer ours (only stopped).
                        self._runtime.cancel(job_id, record=state is not None)
                except Exception:
                    log.exception("heartbeat of job %s failed", job_id)


def _beat_and_look(db: Session, job_id: str, owner: str, look: bool) -> bool | None:
    """One beat of the running job and, when `look`, the look at it (`job_holders.check`):
    one short transaction, since the look needs nothing of the beat to be durable first."""
    job_holders.keep_alive(db, job_id)
    return job_holders.check(db, job_id, owner) if look else False


class Runtime:
    """What a worker process keeps for its whole life: its connections, its heartbeat
    thread, its search process, and the job it runs (for the cancel listener)."""

    def __init__(self, name: str, redis: Redis | None) -> None:
        settings = get_settings()
        self.name = name
        self.redis = redis
        # Two connections, opened once: claims and outcomes on one, the heartbeat (and the
        # database cancel check) on the other, so that a slow outcome never delays a beat.
        # A searching worker holds 2: the `2 × W` of docs/scaling.md.
        self._engine = make_engine(settings.database_url, pool_size=1, max_overflow=0)
        self._beat_engine = make_engine(settings.database_url, pool_size=1, max_overflow=0)
        self._factory = session_factory(self._engine)
        self.searcher = Searcher(settings.worker_nice, settings.worker_idle)
        # The heartbeat's connection also records a cancel (`cancel`): both are brief.
        self._beat_factory = session_factory(self._beat_engine)
        self._beat = _Beat(self._beat_factory, self)
        self._lock = threading.Lock()
        self._current: tuple[str, PoolWorker] | None = None
        self._started = 0.0  # when the current job was claimed (time.monotonic)
        self._recorded: str | None = None  # the job whose cancel `cancel` has recorded
        self._killed: str | None = None  # the job whose child `kill_current` killed

    def cancel(self, job_id: str, *, record: bool = True) -> None:
        """Set the cancel flag of `job_id`'s search, if it is the one running here, and
        (`record`) record the job as cancelled at once.

        Why at once: the participant waits for the job to be final, and the search process
        runs at a low CPU priority (NATPROG_WORKER_NICE): on a busy machine it is scheduled late
        (docs/decisions.md D2), while this worker process, not niced, records the cancel in
        the time of one transaction. The search still stops by its
        flag (or is stopped hard, which `apply_outcome` then notes), and its own outcome,
        arriving later, finds the job final and is dropped. The record locks the session
        first as every writer does (`apply_outcome`), so it and a plan found at the same
        moment cannot both win."""
        with self._lock:
            if self._current is None or self._current[0] != job_id:
                return
            self._current[1].cancelled.set()
            if not record or self._recorded == job_id:
                return
            self._recorded = job_id
            seconds = time.monotonic() - self._started
        outcome = JobOutcome(job_id, JobStatus.CANCELLED, None, None, None, round(seconds, 3))
        try:
            unit_of_work.run(self._beat_factory, lambda db: outcomes.apply_outcome(db, outcome))
        except Exception:  # the search's own outcome records it instead
            log.exception("could not record the cancel of job %s", job_id)

    def kill_current(self) -> None:
        """SIGKILL the running search's process (the hard stop)."""
        with self._lock:
            if self._current is None:
                return
            job_id, w = self._current
            self._killed = job_id
        self.searcher.kill(w)

    def run(self, request: PlanRequest, stopped: Any = None) -> str:
        """Claim, search, record; the job's final status (or why it was not run).

        `stopped()` says whether RQ asked for this job to be stopped (its stop-job command).
        """
        job_id = request.job_id
        w = self.searcher.child()
        # The holder names the search process's pid (what a test or an operator would kill).
        owner = f"rq:{self.name[:12]}:{socket.gethostname()}:{w.pid}:{secrets.token_hex(3)}"
        # The claim is a unit of its own, committed before the hand-over: from then on the
        # job is this worker's (another worker's claim fails, the sweep sees its heartbeat).
        claimed = unit_of_work.run(self._factory, lambda db: job_holders.claim(db, job_id, owner))
        if not claimed:
            return "not run: no longer queued"
        with self._lock:
            w.cancelled.clear()  # before the hand-over: a cancel from now on is kept
            self._current = (job_id, w)
            self._started = time.monotonic()
            self._killed = None
        self._beat.watch(job_id, owner)
        try:
            if self.redis is not None:
                try:
                    if self.redis.exists(CANCEL_KEY.format(job_id)):
                        self.cancel(job_id)  # published before this job was current here
                except RedisError:
                    log.warning("cancels for job %s come from the database only", job_id)
            try:
                outcome = self.searcher.run(w, request)
            except ChildDied as died:
                with self._lock:
                    killed = self._killed == job_id
                if killed and (stopped is None or stopped()):
                    raise StoppedHard(
                        f"job {job_id} stopped hard: its search process was killed"
                    ) from None
                self._finish(job_id, f"worker crashed ({died}) while running the job")
                return "error"
            except BaseException as err:
                # RQ's job timeout (a stuck search), or the worker's cold shutdown.
                self.searcher.kill(w)
                self.searcher.discard(w)
                self._finish(job_id, f"the search was stopped by its worker: {err}")
                raise
            unit_of_work.run(self._factory, lambda db: outcomes.apply_outcome(db, outcome))
            return outcome.status
        finally:
            # Only once the outcome is recorded: the sweep must not take the job for lost.
            self._beat.unwatch()
            with self._lock:
                self._current = None
            self.searcher.prestart()  # a replaced child starts while the worker waits

    def _finish(self, job_id: str, reason: str) -> None:
        try:
            with unit_of_work.UnitOfWork(self._factory) as db:
                row = db.get(PlannerJob, job_id)
                if row is not None:
                    job_holders.record_final(db, row, "error", reason)
        except Exception:
            log.exception("could not record the end of job %s", job_id)

    def close(self) -> None:
        self._beat.close()
        self.searcher.close()
        self._engine.dispose()
        self._beat_engine.dispose()


_runtime: Runtime | None = None  # the worker process's, while its PlannerWorker works


def _listen(redis: Redis, runtime: Runtime) -> Any:
    """A cancel subscription of its own, for a search run outside a PlannerWorker."""
    pubsub = redis.pubsub(ignore_subscribe_messages=True)

    def on_message(message: dict[str, Any]) -> None:
        data = message.get("data")
        runtime.cancel(data.decode() if isinstance(data, bytes) else str(data))

    pubsub.subscribe(**{CANCEL_CHANNEL: on_message})
    pubsub.get_message(timeout=1.0)  # the subscription's confirmation: it is active now
    return pubsub.run_in_thread(sleep_time=0.02, daemon=True)


def run_search(request: PlanRequest) -> str:
    """The RQ job: claim, search, record. Returns the job's final status (or why not run).

    In a PlannerWorker it runs on the worker's own connections and search process. Called
    anywhere else (a plain RQ worker, a script), it sets them up for this one search."""
    if _runtime is not None:
        worker = _worker
        return _runtime.run(
            request, stopped=lambda: worker is None or worker._stopped_job_id == request.job_id
        )
    settings = get_settings()
    redis = connect(settings.queue_url) if settings.queue_url else None
    runtime = Runtime("worker", redis)
    listener = None
    try:
        if redis is not None:
            try:
                listener = _listen(redis, runtime)
            except RedisError:
                log.warning("cancels for job %s come from the database only", request.job_id)
        return runtime.run(request)
    finally:
        if listener is not None:
            listener.stop()
        runtime.close()
        if redis is not None:
            redis.close()


_worker: PlannerWorker | None = None


class PlannerWorker(SimpleWorker):
    """An RQ worker that runs each job in its own process (no fork per job) on connections,
    a cancel subscription and a search process it keeps for its whole life."""

    def bootstrap(self, *args: Any, **kwargs: Any) -> None:
        global _runtime, _worker
        _runtime = Runtime(self.name, self.connection)
        _worker = self
        _runtime.searcher.prestart()
        super().bootstrap(*args, **kwargs)
        freeze_startup_objects()

    def subscribe(self) -> None:
        """RQ's command channel and the cancel channel on one pubsub connection and thread:
        subscribed once, before the first job, so a cancel published while a job runs here
        always reaches it (one published before is found as its key)."""

        def on_cancel(message: dict[str, Any]) -> None:
            data = message.get("data")
            if _runtime is not None and isinstance(data, bytes | str):
                _runtime.cancel(data.decode() if isinstance(data, bytes) else data)

        self.log.info("Worker %s: subscribing to %s", self.name, self.pubsub_channel_name)
        self.pubsub = self.connection.pubsub()
        self.pubsub.subscribe(
            **{self.pubsub_channel_name: self.handle_payload, CANCEL_CHANNEL: on_cancel}
        )
        self.pubsub_thread = self.pubsub.run_in_thread(  # type: ignore[assignment]
            sleep_time=60, daemon=True, exception_handler=self._pubsub_exception_handler
        )

    def kill_horse(self, sig: Any = None) -> None:
        """The hard stop (RQ's stop-job command, from its listener thread): SIGKILL the
        search process; the worker's main thread sees it die and starts a fresh one."""
        if _runtime is not None:
            _runtime.kill_current()

    def teardown(self) -> None:
        global _runtime, _worker
        try:
            super().teardown()
        finally:
            if _runtime is not None:
                _runtime.close()
            _runtime, _worker = None, None

    def heartbeat(self, timeout: int | None = None, pipeline: Any = None) -> None:
        super().heartbeat(timeout, pipeline)
        if pipeline is None and not self.connection.hexists(self.key, "birth"):
            # Redis came back without its data (no persistence): register again, so that
            # the API counts this worker and can send it stop-job commands.
            self.connection.delete(self.key)
            self.register_birth()


def run_workers(processes: int) -> None:
    """Run `processes` worker processes (restarted if they die) until SIGINT/SIGTERM. Only
    their search processes are niced (`Searcher`): the workers themselves are idle while a
    search runs, and keep its job alive."""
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
