"""A JobRunner on RQ over Redis: searches run by `natprog worker` processes on any machine.

Chosen by `NATPROG_QUEUE_URL=redis://…`. The API process enqueues a request; a worker takes
it, marks the job running, runs the search and writes the outcome to the database itself
(`natprog.study.searches.queue_worker`), so a result found while every API process is down
is still recorded. Redis holds only the queue and the signals; the job's state is in the database.

What happens to a job, and who reports it:
- queued, then taken by a worker: the worker records the start, its heartbeat and the outcome;
- cancelled while queued: removed from the queue and reported "cancelled" here, at once;
- cancelled while running: the cancel is published on Redis (and left as a key, for a worker
  that subscribes late); the worker's search sees it through the planner's cancel flag and
  the worker records "cancelled". A search still running `cancel_grace` seconds later is
  stopped hard with RQ's stop-job command (the worker kills its search process and starts a
  fresh one) and reported here as "cancelled", with `error` saying it was stopped hard;
- its search process dies: the worker sees it exit and records "error" at once;
- its worker dies (the search process with it), or the machine goes silent: the worker's
  heartbeat stops and the API's sweep reports "error" within 5 s
  (`natprog.study.searches.job_holders`);
- Redis unreachable: `submit` raises `QueueUnavailable` (the server answers 503 and records
  the job as an error); running searches go on and record their outcomes in the database.
"""

from __future__ import annotations

import heapq
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from redis import Redis
from redis.exceptions import RedisError
from rq import Queue, Worker
from rq.command import send_stop_job_command
from rq.exceptions import InvalidJobOperation, NoSuchJobError
from rq.job import Job, JobStatus
from rq.registry import StartedJobRegistry

from natprog import states  # its JobStatus, apart from rq's
from natprog.jobs.runner import JobOutcome, PlanRequest, RunnerUnavailable
from natprog.jobs.worker import is_seconds
from natprog.upstream import upstream_error

QUEUE = "natprog-planner"
CANCEL_CHANNEL = "natprog:cancel"  # published: a job id whose search must stop
CANCEL_KEY = "natprog:cancel:{}"  # set too, for a worker that subscribes after the publish
CANCEL_KEY_TTL = 3600
HOLDER = "rq:queued"  # the holder recorded on a job while it waits in the queue
CANCEL_GRACE = 2.0
# RQ's job timeout: this long past the search's own timeout, the worker kills its search
# process and records an error (a stuck search).
JOB_TIMEOUT_MARGIN = 30
# After Redis failed, submits fail at once for this long instead of each holding a request
# thread for the connection timeout (2 s): an outage must not fill the API's thread pool.
FAIL_FAST_SECONDS = 2.0

log = logging.getLogger(__name__)

OnDone = Callable[[JobOutcome], None]
# What a worker runs for a request (`natprog.study.searches.queue_worker.run_search`): handed
# in by the server, since jobs sits below study; RQ stores it by its import path.
QueuedSearch = Callable[[PlanRequest], Any]


class QueueUnavailable(RunnerUnavailable):
    """Redis could not be reached: the request was not queued."""


def connect(url: str) -> Redis:
    """A Redis client that fails fast (2 s) rather than hang a request when Redis is down."""
    return Redis.from_url(
        url, socket_timeout=2.0, socket_connect_timeout=2.0, health_check_interval=10
    )


class RqRunner:
    """`JobRunner` over an RQ queue. `on_done` reports only the outcomes imposed here
    (cancelled while queued, stopped hard); workers record the rest in the database."""

    holder = HOLDER
    # A worker records a running job's cancel the moment it reaches it (queue_worker
    # `Runtime.cancel`): the API process need not (api/routes/participant.py `cancel_job`).
    records_cancels = True

    def __init__(
        self,
        url: str,
        search: QueuedSearch,
        *,
        queue: str = QUEUE,
        cancel_grace: float = CANCEL_GRACE,
    ) -> None:
        self.url = url
        self._search = search
        self._redis = connect(url)
        self._queue = Queue(queue, connection=self._redis)
        self._cancel_grace = cancel_grace
        self._on_done: OnDone | None = None
        self._cond = threading.Condition()
        self._stops: list[tuple[float, str, float]] = []  # (deadline, job id, cancel time)
        self._state = "new"
        self._thread: threading.Thread | None = None
        self._counts = {"submitted": 0, "cancelled_queued": 0, "stopped_hard": 0}
        self._down_since: float | None = None
        self._failed_at = -FAIL_FAST_SECONDS

    def start(self, on_done: OnDone, on_start: Callable[[str, int], None] | None = None) -> None:
        self._on_done = on_done
        self._state = "running"
        self._thread = threading.Thread(target=self._stop_loop, name="rq-hard-stop", daemon=True)
        self._thread.start()

    def submit(self, request: PlanRequest) -> None:
        if self._state != "running":
            raise RuntimeError(f"the runner does not take jobs: it is {self._state}")
        seconds = float(request.timeout) if is_seconds(request.timeout) else 1.0
        if time.monotonic() - self._failed_at < FAIL_FAST_SECONDS:
            raise QueueUnavailable("the search queue was unreachable a moment ago")
        try:
            self._queue.enqueue(
                self._search,
                request,
                job_id=request.job_id,
                job_timeout=int(seconds) + JOB_TIMEOUT_MARGIN,
                result_ttl=0,
                failure_ttl=3600,
            )
        except RedisError as err:
            self._failed_at = time.monotonic()
            raise upstream_error(
                "the search queue (Redis)",
                "the search queue is unreachable",
                f"{type(err).__name__}: {err}",
                QueueUnavailable,
            ) from err
        self._counts["submitted"] += 1

    def cancel(self, job_id: str) -> bool:
        t0 = time.monotonic()
        try:
            # One round trip for the usual case, a running job: the cancel's flag, its
            # message and the job's status. The job itself is read only if it is to be taken
            # off the queue.
            with self._redis.pipeline() as pipe:
                pipe.set(CANCEL_KEY.format(job_id), 1, ex=CANCEL_KEY_TTL)
                pipe.publish(CANCEL_CHANNEL, job_id)
                pipe.hget(Job.key_for(job_id), "status")
                raw = pipe.execute()[2]
            if raw is None:
                return False
            status = JobStatus(raw.decode())
            if status in (JobStatus.QUEUED, JobStatus.DEFERRED, JobStatus.SCHEDULED):
                Job.fetch(job_id, connection=self._redis).cancel()
                self._counts["cancelled_queued"] += 1
                self._report(JobOutcome(job_id, states.JobStatus.CANCELLED, None, None, None, 0.0))
                return True
            if status == JobStatus.STARTED:
                with self._cond:
                    heapq.heappush(self._stops, (t0 + self._cancel_grace, job_id, t0))
                    self._cond.notify()
                return True
        except NoSuchJobError:
            return False
        except (RedisError, InvalidJobOperation) as err:
            # The worker still sees the cancel in the database, at its next heartbeat.
            log.warning("could not publish the cancel of job %s: %s", job_id, err)
        return False

    def active(self) -> list[str]:
        """Ids of the jobs waiting in the queue (running ones are their workers' to keep).

        Empty while Redis is unreachable: the jobs it held are then no longer kept alive,
        and end as lost (their participants may search again once it is back)."""
        try:
            ids = list(self._queue.get_job_ids())
        except RedisError as err:
            self._failed_at = time.monotonic()
            if self._down_since is None:
                self._down_since = time.monotonic()
                log.error("the search queue is unreachable: %s", err)
            return []
        if self._down_since is not None:
            log.warning(
                "the search queue is back after %.1f s", time.monotonic() - self._down_since
            )
            self._down_since = None
        return ids

    def stats(self) -> dict[str, Any]:
        """Queue depth, running jobs and live workers, as Redis knows them; never raises."""
        out: dict[str, Any] = {"state": self._state, "queue": "redis", **self._counts}
        try:
            workers = Worker.all(connection=self._redis, queue=self._queue)
            out["queued"] = self._queue.count
            out["running"] = StartedJobRegistry(queue=self._queue).count
            out["workers"] = [{"name": w.name, "pid": w.pid, "state": w.state} for w in workers]
        except RedisError as err:
            out.update(queued=None, running=None, workers=[], error=f"redis: {err}")
        return out

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop this process's use of the queue. Queued and running jobs are left to the
        workers: they are not this process's to cancel."""
        with self._cond:
            self._state = "closed"
            self._cond.notify()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._redis.close()

    # -- hard stops ---------------------------------------------------------------------
    def _stop_loop(self) -> None:
        while True:
            with self._cond:
                while self._state == "running" and (
                    not self._stops or self._stops[0][0] > time.monotonic()
                ):
                    wait = self._stops[0][0] - time.monotonic() if self._stops else None
                    self._cond.wait(wait)
                if self._state != "running":
                    return
                _, job_id, cancelled_at = heapq.heappop(self._stops)
            try:
                self._stop_hard(job_id, cancelled_at)
            except Exception:
                log.exception("hard stop of job %s failed", job_id)

    def _stop_hard(self, job_id: str, cancelled_at: float) -> None:
        try:
            job = Job.fetch(job_id, connection=self._redis)
            if job.get_status() != JobStatus.STARTED:
                return  # it stopped by itself
            send_stop_job_command(self._redis, job_id)
        except (NoSuchJobError, InvalidJobOperation):
            return  # finished meanwhile
        self._counts["stopped_hard"] += 1
        error = (
            f"the search did not stop within {self._cancel_grace:g} s of the cancel; "
            "its worker stopped it hard"
        )
        log.warning("job %s: %s", job_id, error)
        seconds = time.monotonic() - cancelled_at
        self._report(JobOutcome(job_id, states.JobStatus.CANCELLED, None, error, None, seconds))

    def _report(self, outcome: JobOutcome) -> None:
        if self._on_done is None:
            return
        try:
            self._on_done(outcome)
        except Exception:
            log.exception("the done callback raised")
