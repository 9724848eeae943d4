"""A JobRunner on this machine: a fixed pool of spawned worker processes.

Why processes: a search is CPU-bound pure Python, so threads would share one core and a
runaway search could not be stopped; a process can always be killed. Why `spawn`: the server
has threads (and, later, database connections) that a fork would copy in a broken state.

One monitor thread does all the bookkeeping: it hands queued jobs to idle workers (FIFO),
reads results, notices dead workers and starts replacements, enforces deadlines, and calls
`on_done`. The worker processes themselves (starting, killing, replacing them) are
`pool.py`'s; this module is about the jobs. It stays one file over 400 lines: the monitor
thread's state (queue, running jobs, deadlines) is one class, read as a whole.

What happens to a job, and the status reported:
- the search finishes: its own verdict ("solved", "failed", "timeout", "cancelled"), `result`
  set; a request the worker cannot rebuild or search gives "error" with the message;
- cancelled while queued: "cancelled" at once, `result` None;
- cancelled while running: the worker's flag is set and the search returns "cancelled" within
  milliseconds; a worker that has not answered `cancel_grace` seconds later is killed
  (outcome "cancelled", `error` says so);
- its worker dies (crash, OOM, kill): "error", "worker crashed (exit code …)", and a new
  worker takes the slot;
- still running `timeout + grace` seconds after it was handed to a worker (the search stops
  itself at `timeout`, so this means the worker is stuck): the worker is killed and the job
  reported as "timeout", with `error` saying it was killed; a new worker takes the slot;
- the runner shuts down: queued jobs "cancelled" at once, running ones are cancelled and get
  `timeout` seconds to answer before their workers are killed ("cancelled").
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import pickle
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing import get_context
from multiprocessing.connection import wait
from types import TracebackType
from typing import Any

import psutil

from natprog.jobs.pool import RESTART_MAX, PoolWorker, Slots, exit_reason, search_options
from natprog.jobs.runner import JobOutcome, PlanRequest, process_name
from natprog.jobs.worker import is_seconds
from natprog.states import JobStatus

GRACE = 5.0
CANCEL_GRACE = 2.0
# The monitor wakes at once for messages, submits and cancels; this bounds how late it
# notices a deadline.
POLL = 0.025

log = logging.getLogger(__name__)

OnDone = Callable[[JobOutcome], None]
OnStart = Callable[[str, int], None]
Event = tuple[str, Any]  # ("start", (job_id, pid)) or ("done", JobOutcome), delivered in order


@dataclass(eq=False)
class _Job:
    request: PlanRequest
    payload: bytes  # pickled at submit, so an unpicklable request fails in the caller
    seq: int
    submitted: float
    kill_after: float  # seconds after hand-over at which its worker is presumed stuck
    dispatched: float | None = None
    started: bool = False
    cancel_at: float | None = None

    @property
    def job_id(self) -> str:
        return self.request.job_id


class LocalProcessRunner:
    """`workers` planner processes on this machine, implementing `JobRunner`.

    `on_start(job_id, worker_pid)`, if given to `start`, is called when a worker takes a job,
    before its `on_done`, so a server can tell queued from running jobs. The workers search
    `nice` steps below this process's CPU priority (and with `idle` in the kernel's idle
    class): they share the machine with the API process that started them, which must keep
    answering participants while they search.
    """

    def __init__(
        self,
        workers: int = 2,
        *,
        grace: float = GRACE,
        cancel_grace: float = CANCEL_GRACE,
        poll: float = POLL,
        holder: str | None = None,
        nice: int = 0,
        idle: bool = False,
    ) -> None:
        if workers < 1:
            raise ValueError("a runner needs at least one worker")
        self.holder = holder or process_name("api")
        self._n = workers
        self._grace = grace
        self._cancel_grace = cancel_grace
        self._poll = poll
        self._ctx = get_context("spawn")
        self._lock = threading.Lock()
        self._state = "new"  # → running → closing → closed
        self._queued: OrderedDict[str, _Job] = OrderedDict()
        self._active: dict[str, _Job] = {}
        # Workers die with this process, even mid-search (`worker.main`): a server killed
        # with SIGKILL must not leave searches using the cores for their whole time limit.
        self._slots = Slots(self._ctx, search_options(nice, idle))
        self._events: list[Event] = []
        self._seq = itertools.count()
        self._counts = {"submitted": 0, "completed": 0, "crashed": 0, "killed": 0, "restarts": 0}
        self._close_deadline = 0.0
        self._on_done: OnDone | None = None
        self._on_start: OnStart | None = None
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)

    # -- the JobRunner interface --------------------------------------------------------------
    def start(self, on_done: OnDone, on_start: OnStart | None = None) -> None:
        with self._lock:
            if self._state != "new":
                raise RuntimeError(f"the runner cannot be started: it is {self._state}")
            self._on_done, self._on_start = on_done, on_start
            self._slots.fill(self._n)
            self._state = "running"
        self._thread = threading.Thread(target=self._monitor, name="job-monitor", daemon=True)
        self._thread.start()

    def submit(self, request: PlanRequest) -> None:
        """Queue a request. Raises (and reports nothing) only for the caller's own mistakes:
        a runner not running, a job id already active, a request that cannot be pickled."""
        if not isinstance(request, PlanRequest):
            raise TypeError(f"submit() takes a PlanRequest, not {type(request).__name__}")
        payload = pickle.dumps(request, protocol=pickle.HIGHEST_PROTOCOL)
        with self._lock:
            if self._state != "running":
                raise RuntimeError(f"the runner does not take jobs: it is {self._state}")
            if request.job_id in self._active:
                raise ValueError(f"job {request.job_id!r} is already queued or running")
            # Never trust the request's timeout here: a nonsense value must reach the worker
            # (which rejects it), not break the monitor's arithmetic.
            timeout = float(request.timeout) if is_seconds(request.timeout) else 0.0
            job = _Job(request, payload, next(self._seq), time.monotonic(), timeout + self._grace)
            self._queued[job.job_id] = job
            self._active[job.job_id] = job
            self._counts["submitted"] += 1
            self._wake()

    def cancel(self, job_id: str) -> bool:
        with self._lock:
            job = self._active.get(job_id)
            if job is None:
                return False
            if job.job_id in self._queued:
                self._finish(job, JobStatus.CANCELLED, None, None, None)
            else:
                w = self._slots.holding(job)
                if w is not None:
                    w.cancelled.set()
                    if job.cancel_at is None:
                        job.cancel_at = time.monotonic()
            self._wake()
        return True

    def active(self) -> list[str]:
        with self._lock:
            return [j.job_id for j in sorted(self._active.values(), key=lambda j: j.seq)]

    def stats(self) -> dict[str, Any]:
        """Pool health for an admin page: per-worker pid, RSS and job, queue and counters."""
        with self._lock:
            workers: list[dict[str, Any]] = [
                {
                    "slot": w.slot,
                    "pid": w.pid,
                    "ready": w.ready_after is not None,
                    "startup_seconds": w.ready_after,
                    "job_id": w.job.job_id if w.job else None,
                    "started": bool(w.job and w.job.started),
                    "jobs_done": w.jobs_done,
                }
                for w in self._slots.workers
                if w is not None
            ]
            out: dict[str, Any] = {
                "state": self._state,
                "queued": len(self._queued),
                "running": len(self._active) - len(self._queued),
                **self._counts,
            }
        for w in workers:  # psutil outside the lock: it reads /proc
            try:
                w["rss"] = psutil.Process(w["pid"]).memory_info().rss
            except psutil.Error:
                w["rss"] = None
        out["workers"] = workers
        out["rss_total"] = sum(w["rss"] or 0 for w in workers)
        return out

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop taking jobs, cancel the rest, stop the workers; safe to call again.

        Running jobs get `timeout` seconds to report their cancellation, the workers the rest
        of it to exit; then they are terminated. Every job still active is reported through
        `on_done` before this returns (unless called from `on_done` itself, which cannot wait
        for the monitor thread it runs on; the shutdown then completes just after it).
        """
        with self._lock:
            if self._state == "new":
                self._state = "closed"
                self._close_pipe()
            if self._state == "running":
                self._state = "closing"
                now = time.monotonic()
                self._close_deadline = now + timeout
                for job in list(self._queued.values()):
                    self._finish(job, JobStatus.CANCELLED, None, "the job runner shut down", None)
                for w in self._slots.workers:
                    if w is not None and w.job is not None:
                        w.cancelled.set()
            self._wake()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout + 10.0)
            if thread.is_alive():
                log.error("the job monitor did not stop")

    def __enter__(self) -> LocalProcessRunner:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.shutdown()

    # -- bookkeeping (under the lock) ----------------------------------------------------------
    def _finish(
        self,
        job: _Job,
        status: JobStatus,
        result: dict[str, Any] | None,
        error: str | None,
        w: PoolWorker | None,
        seconds: float | None = None,
    ) -> None:
        """The one place a job ends, so that each is reported exactly once."""
        if self._active.pop(job.job_id, None) is None:
            return
        self._queued.pop(job.job_id, None)
        if w is not None and w.job is job:
            w.job = None
        if seconds is None:
            seconds = time.monotonic() - job.submitted
        pid = w.pid if w is not None else None
        self._events.append(("done", JobOutcome(job.job_id, status, result, error, pid, seconds)))
        self._counts["completed"] += 1

    def _handle(self, w: PoolWorker, message: tuple[str, Any]) -> None:
        kind, body = message
        if kind == "ready":
            w.ready_after = time.monotonic() - w.spawned
        elif kind == "started" and w.job is not None and w.job.job_id == body:
            w.job.started = True
            self._events.append(("start", (body, w.pid)))
        elif kind == "done" and w.job is not None and w.job.job_id == body.job_id:
            out: JobOutcome = body
            w.jobs_done += 1
            self._finish(w.job, out.status, out.result, out.error, w, out.seconds)
        else:
            log.warning("unexpected message from worker %d: %r", w.pid, kind)

    def _bury(self, w: PoolWorker) -> None:
        """A worker died on its own: report its job, free its slot for a replacement."""
        w.process.join(1.0)
        reason = exit_reason(w.process.exitcode)
        self._counts["crashed"] += 1
        if w.job is not None:
            self._finish(
                w.job, JobStatus.ERROR, None, f"worker crashed ({reason}) while running the job", w
            )
        else:
            log.warning("idle planner worker %d died (%s); starting another", w.pid, reason)
        self._slots.discard(w)

    def _kill_overdue(self, now: float) -> None:
        for w in self._slots.workers:
            if w is None or w.job is None or w.job.dispatched is None:
                continue
            job = w.job
            if job.cancel_at is not None and now >= job.cancel_at + self._cancel_grace:
                error = f"the worker did not stop within {self._cancel_grace:g} s of the cancel"
                self._finish(job, JobStatus.CANCELLED, None, error + " and was killed", w)
            elif now >= job.dispatched + job.kill_after:
                error = (
                    f"the search did not stop at its {job.kill_after - self._grace:g} s "
                    f"timeout; its worker was killed after {now - job.dispatched:.1f} s"
                )
                self._finish(job, JobStatus.TIMEOUT, None, error, w)
            else:
                continue
            self._counts["killed"] += 1
            self._slots.discard(w)

    def _dispatch(self, now: float) -> None:
        for w in self._slots.workers:
            if not self._queued:
                return
            if w is None or w.job is not None:
                continue
            _, job = self._queued.popitem(last=False)
            w.cancelled.clear()  # here, not in the worker: see worker.main
            w.tasks.put(job.payload)
            job.dispatched = now
            w.job = job

    # -- the monitor thread --------------------------------------------------------------------
    def _monitor(self) -> None:
        try:
            while not self._step():
                pass
        except Exception as err:
            log.exception("the job monitor failed")
            self._fail(f"the job runner failed: {type(err).__name__}: {err}")
        finally:
            with self._lock:
                self._close_pipe()

    def _fail(self, error: str) -> None:
        """A bug in the monitor: report every job rather than leave the server waiting."""
        with self._lock:
            self._state = "closed"
            for job in list(self._active.values()):
                self._finish(job, JobStatus.ERROR, None, error, self._slots.holding(job))
            for w in self._slots.workers:
                if w is not None:
                    self._slots.discard(w)
            events, self._events = self._events, []
        self._deliver(events)

    def _step(self) -> bool:
        """One round of the monitor; True once the runner is closed."""
        live = self._slots.live()
        ready = set(wait([self._wake_r, *(w.results for w in live)], timeout=self._poll))
        self._drain_wake()
        inbox: list[tuple[PoolWorker, tuple[str, Any]]] = []
        broken: list[PoolWorker] = []
        for w in live:
            try:
                while w.results in ready and w.results.poll():
                    inbox.append((w, w.results.recv()))
            except (EOFError, OSError, pickle.UnpicklingError):
                broken.append(w)  # it died, possibly half-way through a message
        respawn: list[int] = []
        with self._lock:
            for w, message in inbox:
                if not w.dead:
                    self._handle(w, message)
            for w in live:
                if not w.dead and (w in broken or w.process.exitcode is not None):
                    self._bury(w)
            now = time.monotonic()
            self._kill_overdue(now)
            closing = self._state == "closing"
            if not closing:
                respawn = self._slots.due(now)
                self._dispatch(now)
            finished = closing and (
                now >= self._close_deadline
                or all(w is None or w.job is None for w in self._slots.workers)
            )
            if finished:
                self._abandon_running()
            events, self._events = self._events, []
        self._deliver(events)
        for slot in respawn:
            self._respawn(slot)
        if finished:
            self._stop_workers()
        return finished

    def _respawn(self, slot: int) -> None:
        try:
            w = self._slots.spawn(slot)
        except Exception:
            log.exception("could not start a planner worker")
            with self._lock:
                self._slots.restart_at[slot] = time.monotonic() + RESTART_MAX
            return
        with self._lock:  # even if closing began meanwhile: _stop_workers will stop it
            self._slots.workers[slot] = w
            self._counts["restarts"] += 1

    def _abandon_running(self) -> None:
        for w in self._slots.workers:
            if w is not None and w.job is not None:
                error = "the job runner shut down; its worker was killed"
                self._finish(w.job, JobStatus.CANCELLED, None, error, w)
                self._slots.discard(w)

    def _stop_workers(self) -> None:
        """Ask every worker to exit, wait until the close deadline, then terminate."""
        with self._lock:
            workers = self._slots.live()
        for w in workers:
            w.tasks.put(None)
        for w in workers:
            w.process.join(max(0.0, self._close_deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.terminate()
                w.process.join(1.0)
        with self._lock:
            for w in workers:
                self._slots.discard(w)
            self._slots.restart_at.clear()
            self._state = "closed"
            events, self._events = self._events, []
        self._deliver(events)

    def _deliver(self, events: list[Event]) -> None:
        for kind, body in events:
            try:
                if kind == "done" and self._on_done is not None:
                    self._on_done(body)
                elif kind == "start" and self._on_start is not None:
                    self._on_start(*body)
            except Exception:
                log.exception("the %s callback raised", kind)

    def _wake(self) -> None:
        """Interrupt the monitor's wait. Called under the lock, so the pipe cannot be closed
        (and its number reused by another file) between the check and the write."""
        if self._wake_w < 0:
            return
        with contextlib.suppress(BlockingIOError):  # full: the monitor will wake anyway
            os.write(self._wake_w, b"x")

    def _drain_wake(self) -> None:
        with contextlib.suppress(BlockingIOError):  # empty
            while os.read(self._wake_r, 4096):
                pass

    def _close_pipe(self) -> None:
        """Under the lock (see _wake)."""
        fds, self._wake_r, self._wake_w = (self._wake_r, self._wake_w), -1, -1
        for fd in fds:
            if fd >= 0:
                os.close(fd)
