"""The RQ worker's one search process (`queue_worker`): started once, handed one request at
a time, replaced only when it dies or is killed."""

from __future__ import annotations

import logging
import pickle
import time
from multiprocessing import get_context
from multiprocessing.connection import wait

from natprog.jobs.pool import PoolWorker, Slots, exit_reason, search_options
from natprog.jobs.runner import JobOutcome, PlanRequest

log = logging.getLogger(__name__)

# How long the worker waits at a time for its child's outcome (it also wakes when the child
# dies); RQ's job timeout (SIGALRM) interrupts the wait.
POLL = 1.0


class ChildDied(Exception):
    """The search process died while it ran the job (OOM, kill -9)."""


class Searcher:
    """The worker's one search process, started once and replaced only when it dies or is
    killed: one slot of the local pool's `Slots`, running `natprog.jobs.worker.main`.

    Started and replaced from the worker's main thread only: PR_SET_PDEATHSIG fires when the
    thread that started the child exits, and the main thread lives as long as the worker.
    `kill` may be called from any thread (RQ's command listener).
    """

    def __init__(self, nice: int, idle: bool = False) -> None:
        ctx = get_context("spawn")
        self._slots = Slots(ctx, search_options(nice, idle))
        self._slots.workers = [None]
        self._slots.restart_at = {0: 0.0}
        self.started = 0  # search processes started by this worker

    def child(self) -> PoolWorker:
        """The live child, started (after the pool's back-off, if one died before it got
        going) if there is none."""
        w = self._slots.workers[0]
        if w is not None and not w.dead and w.process.is_alive():
            return w
        if w is not None:
            self._slots.discard(w)
        delay = self._slots.restart_at.get(0, 0.0) - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        self._slots.restart_at.pop(0, None)
        w = self._slots.spawn(0)
        self._slots.workers[0] = w
        self.started += 1
        if self.started > 1:
            log.info("search process %d started (replacement %d)", w.pid, self.started - 1)
        return w

    def prestart(self) -> None:
        """Start the child now, so that its imports overlap with waiting for a job."""
        if self._slots.workers[0] is None and time.monotonic() >= self._slots.restart_at.get(0, 0):
            self.child()

    def kill(self, w: PoolWorker) -> None:
        try:
            if not w.dead and w.process.is_alive():
                w.process.kill()
        except ValueError:
            pass  # discarded (and closed) by the main thread meanwhile: dead already

    def discard(self, w: PoolWorker) -> None:
        if self._slots.workers[0] is w:
            self._slots.discard(w)

    def close(self) -> None:
        w = self._slots.workers[0]
        if w is not None:
            self._slots.discard(w)
        self._slots.restart_at.clear()

    def run(self, w: PoolWorker, request: PlanRequest) -> JobOutcome:
        """Hand `request` to child `w` and wait for its outcome; ChildDied if it dies first.
        The caller has cleared its cancel flag."""
        w.job = request.job_id
        try:
            w.tasks.put(pickle.dumps(request))
            while True:
                ready = wait([w.results, w.process.sentinel], POLL)
                if not ready:
                    continue
                if w.results in ready or w.results.poll():
                    try:
                        kind, value = w.results.recv()
                    except (EOFError, OSError):
                        raise self._died(w) from None
                    if kind == "ready":
                        w.ready_after = time.monotonic() - w.spawned
                    elif kind == "done":
                        w.jobs_done += 1
                        assert isinstance(value, JobOutcome)
                        return value
                    continue
                raise self._died(w)
        finally:
            w.job = None

    def _died(self, w: PoolWorker) -> ChildDied:
        w.process.join(1.0)
        reason = exit_reason(w.process.exitcode)
        self.discard(w)
        return ChildDied(reason)
