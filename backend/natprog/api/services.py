"""What the API process holds for its lifetime: the database, the job runner, embeddings, and
the background loops (lease sweeper, job watcher)."""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import TypeVar

import anyio.to_thread
from anyio import CapacityLimiter
from sqlalchemy import bindparam, or_, select
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

from natprog.api.job_events import JobEvents
from natprog.db import make_engine, session_factory
from natprog.db.leader import Leadership
from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.db.unit_of_work import LockKey, WriteQueue, locked, run
from natprog.jobs import JobOutcome, JobRunner, PlanRequest, make_runner
from natprog.prolific.service import Poller
from natprog.settings import Settings
from natprog.study.searches import job_holders, outcomes
from natprog.study.sessions import sweeper

log = logging.getLogger("natprog.api")
T = TypeVar("T")
# How often the jobs this process runs or queued are checked for a stop asked elsewhere: a
# phase change, the experimenter, the lease sweeper, time running out, and, with local
# pools, a participant's cancel that reached another API process (WATCH_SECONDS). With the
# RQ queue the cancel route of any API process tells the job's worker at once over Redis,
# so what is left is never urgent (WATCH_SECONDS_QUEUE): twenty looks a second cost 5% of
# an API process's CPU under load (a py-spy profile), two cost a tenth of that.
WATCH_SECONDS = 0.05
WATCH_SECONDS_QUEUE = 0.5


def _queued_search() -> Callable[[PlanRequest], str]:
    """The search RQ's workers run (imported only for an RQ runner: it brings in RQ)."""
    from natprog.study.searches.queue_worker import run_search

    return run_search


class Services:
    def __init__(self, settings: Settings, runner: JobRunner | None = None) -> None:
        self.settings = settings
        self.engine: Engine = make_engine(
            settings.database_url,
            pool_size=settings.db_pool_size,
            max_overflow=settings.db_max_overflow,
            pool_timeout=settings.db_pool_timeout,
        )
        self.sessions: sessionmaker = session_factory(self.engine)
        self.read_engine: Engine = (
            make_engine(settings.database_url, read_only=True)
            if self.engine.dialect.name == "sqlite"
            else self.engine
        )
        self.read_sessions: sessionmaker = session_factory(self.read_engine)
        # Where request writes wait in the event loop before they take a pool thread: on
        # SQLite (one writer) all of them, on Postgres those that take the same row lock.
        self.writes = WriteQueue(sqlite=self.engine.dialect.name == "sqlite")
        self.write_gate: asyncio.Lock | None = self.writes.gate
        # What this process's job streams wait on: its runner's callbacks and cancels wake them.
        self.job_events = JobEvents()
        # A participant's own reads and writes (`quick`: a few indexed statements on one
        # session) run on the event loop itself on SQLite, under the write gate for writes:
        # there the hop to a pool thread and back cost more than the statements, and SQLite writes
        # one at a time anyway; the commit's sync then holds the loop briefly
        # (docs/decisions.md D8). Postgres keeps every statement off the loop: each waits on a
        # round trip to the server, which the loop would spend idle.
        self.inline = self.engine.dialect.name == "sqlite"
        # Database work of requests, NATPROG_DB_THREADS at a time (settings.db_threads).
        self.db_limiter = CapacityLimiter(settings.db_threads)
        self.admin_token = settings.resolved_admin_token()
        self.runner: JobRunner = runner or make_runner(
            settings.queue_url,
            settings.workers,
            _queued_search,
            nice=settings.worker_nice,
            idle=settings.worker_idle,
        )
        self.watch_seconds = WATCH_SECONDS_QUEUE if settings.queue_url else WATCH_SECONDS
        # Periodic tasks that must run once across API processes run only in the leader.
        self.leader = Leadership(self.engine)
        self.prolific = Poller(settings, self.sessions, self.leader.held)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    # -- lifecycle ------------------------------------------------------------------------
    def start(self) -> None:
        if self.engine.dialect.name == "sqlite":
            # SQLite means one server process: every unfinished job was this process's before
            # it restarted. With Postgres other processes may be running theirs.
            lost = run(self.sessions, outcomes.fail_lost)
            if lost:
                log.warning("marked %d jobs of a previous run as lost", lost)
        elif self.leader.held():
            lost = run(self.sessions, partial(job_holders.fail_orphans, stale=job_holders.STALE))
            if lost:
                log.warning("marked %d jobs of stopped processes as lost", lost)
        done = outcomes.make_callback(self.sessions)
        started = outcomes.make_start_callback(self.sessions)

        def on_done(outcome: JobOutcome) -> None:
            try:
                done(outcome)
            finally:  # committed (or failed): the job's streams read it now
                self.job_events.notify(outcome.job_id)

        def on_start(job_id: str, pid: int) -> None:
            try:
                started(job_id, pid)
            finally:
                self.job_events.notify(job_id)

        self.runner.start(on_done, on_start=on_start)
        self.prolific.start()
        for target in (self._sweep_loop, self._watch_loop, self._holder_loop):
            thread = threading.Thread(target=target, name=target.__name__, daemon=True)
            thread.start()
            self._threads.append(thread)
        if self.settings.embeddings:
            threading.Thread(
                target=self._warm_embeddings, name="warm-embeddings", daemon=True
            ).start()

    def stop(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=5)
        self.prolific.stop()
        self.runner.shutdown()
        self.leader.release()
        self.engine.dispose()
        self.read_engine.dispose()

    # -- transactions for requests -------------------------------------------------------
    async def write(
        self,
        work: Callable[[Session], T],
        *,
        locks: Sequence[LockKey] = (),
        quick: bool = False,
    ) -> T:
        """Run `work(db)` as one unit of work (`db/unit_of_work.py`) in one thread-pool call:
        the row `locks` taken first, committed before this returns (acknowledged = durable),
        then its after-commit hooks; so no transaction (on SQLite: the write lock) is held
        while the request waits for another pool thread. Writes wait for the SQLite gate, or
        for writes taking the same `locks`, in the event loop. `quick`: see `inline`."""
        unit = locked(work, locks) if locks else work
        async with self.writes.hold(locks):
            if quick and self.inline:
                return run(self.sessions, unit)
            return await self._in_thread(self.sessions, unit)

    async def read(self, work: Callable[[Session], T], *, quick: bool = False) -> T:
        """As `write`, for requests that only read (on SQLite: a snapshot, no write lock)."""
        if quick and self.inline:
            return run(self.read_sessions, work)
        return await self._in_thread(self.read_sessions, work)

    async def _in_thread(self, factory: sessionmaker[Session], work: Callable[[Session], T]) -> T:
        return await anyio.to_thread.run_sync(run, factory, work, limiter=self.db_limiter)

    # -- embeddings -----------------------------------------------------------------------
    def similarity(self, query: str, texts: list[str]) -> Mapping[str, float]:
        from natprog.embeddings import default_embedder

        return default_embedder().similarity_map(query, texts)

    def _warm_embeddings(self) -> None:
        """Load the model now, off the request path, so the first search does not wait 5 s."""
        try:
            from natprog.embeddings import default_embedder

            default_embedder().model  # noqa: B018 -- the property loads it
        except Exception:  # the server still works: searches fall back to the naive proposer
            log.exception("could not load the embedding model")

    # -- background loops -----------------------------------------------------------------
    def _sweep_loop(self) -> None:
        while not self._stop.wait(self.settings.sweep_seconds):
            if not self.leader.held():
                continue
            try:
                # One unit of work per session: each lock is held only for its own expiry.
                n = sum(
                    run(self.sessions, partial(sweeper.expire, session_id=sid))
                    for sid in run(self.read_sessions, sweeper.candidates)
                )
                if n:
                    log.info("expired %d leases", n)
            except Exception:
                log.exception("lease sweep failed")

    def _holder_loop(self) -> None:
        """Keep this process's jobs alive in the database, and (in the leader) fail the jobs
        of processes that have stopped, so their participants can search again."""
        while not self._stop.wait(job_holders.HEARTBEAT):
            try:  # one unit per beat: a single update of this process's jobs
                jobs = self.runner.active()
                run(
                    self.sessions, partial(job_holders.beat, owner=self.runner.holder, job_ids=jobs)
                )
            except Exception:  # e.g. Redis down: its queued jobs then end as lost
                log.exception("job heartbeat failed")
            if not self.leader.held():
                continue
            try:
                n = run(self.sessions, partial(job_holders.fail_orphans, stale=job_holders.STALE))
                if n:
                    log.warning("marked %d jobs of stopped processes as lost", n)
            except Exception:
                log.exception("lost-job sweep failed")

    def _watch_loop(self) -> None:
        """Relay cancel requests made through any API process, and time running out, to the
        runner, once per job.

        Only the ids of the jobs to stop are read (twenty times a second while this process
        has jobs: hydrating every active job's row each time was 9% of an API process's CPU
        under issue 11's load, with 25 searches queued)."""
        relayed: set[str] = set()
        while not self._stop.wait(self.watch_seconds):
            active = self.runner.active()
            relayed.intersection_update(active)
            pending = [a for a in active if a not in relayed]
            if not pending:
                continue
            try:
                with self.read_sessions() as db:
                    ids = db.scalars(_TO_STOP, {"ids": pending, "now": utcnow()}).all()
                for job_id in ids:
                    if self.runner.cancel(job_id):  # else tried again at the next look
                        relayed.add(job_id)
            except Exception:
                log.exception("job watch failed")


# The active jobs (of those given) whose participant asked to stop or whose time ran out.
_TO_STOP = (
    select(PlannerJob.id)
    .join(StudySession, StudySession.id == PlannerJob.session_id)
    .where(
        PlannerJob.id.in_(bindparam("ids", expanding=True)),
        or_(PlannerJob.cancel_requested, StudySession.task_ends_at < bindparam("now")),
    )
)
