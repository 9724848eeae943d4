"""The planner worker process: rebuilds each request's objects and runs one search at a time.

Only the planner's pure-Python packages are imported here (no web, database, numpy or torch),
so a spawned worker is ready in a fraction of a second and a replacement after a crash costs
little. Caveat: `spawn` also re-imports the parent's `__main__` module in the worker (standard
multiprocessing behaviour), so the server's entry module must not import heavy libraries at
module level.

Messages to the parent, on the worker's own pipe:
    ("ready", pid)           once, when the imports are done
    ("started", job_id)      as soon as a request is taken, before it is rebuilt
    ("done", JobOutcome)     when the request has a verdict (or failed to be one)
"""

from __future__ import annotations

import ctypes
import logging
import math
import os
import pickle
import queue
import signal
import sys
import threading
import time
from multiprocessing import parent_process
from multiprocessing.connection import Connection
from multiprocessing.context import BaseContext
from typing import Any, Protocol

from natprog.craftlite import RecipeBook, State
from natprog.jobs.runner import JobOutcome, PlanRequest
from natprog.logs import scrub_logs
from natprog.planning.search import release, solve
from natprog.states import JobStatus
from natprog.systems import library_from_json
from natprog.upstream import UpstreamError, public_message

SEARCH_SYSTEMS = ("ds", "np")  # DP has no planner: its macros are run, never searched
# How often a worker checks that the server is still alive (idle, and during a search), so
# that a server killed outright leaves no worker blocked on its queue or searching on.
PARENT_CHECK = 0.5

log = logging.getLogger(__name__)


class TaskQueue(Protocol):
    def get(self, block: bool = True, timeout: float | None = None) -> Any: ...


class CancelFlag:
    """A cancel flag shared with one worker: an Event without a lock.

    `multiprocessing.Event` takes a semaphore inside `is_set()`, which the planner calls every
    128 expansions. A worker killed (SIGKILL, OOM) while holding it leaves it held for ever,
    and the next `set()` in the server would block for ever. A single shared byte, written by
    the server and read by the worker, needs no lock: reads and writes of a byte are atomic.
    """

    def __init__(self, ctx: BaseContext) -> None:
        self._value = ctx.RawValue("b", 0)

    def set(self) -> None:
        self._value.value = 1

    def clear(self) -> None:
        self._value.value = 0

    def is_set(self) -> bool:
        return bool(self._value.value)


def is_seconds(value: object) -> bool:
    """A usable timeout: a finite positive number (the parent's watchdog relies on it too)."""
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    )


def _rebuild(request: PlanRequest) -> tuple[Any, RecipeBook, State]:
    """The request's objects, or ValueError/TypeError/KeyError saying what is wrong with it.

    Checks here what `solve` would only trip over later (and report as its own failure).
    """
    if request.system not in SEARCH_SYSTEMS:
        raise ValueError(f"unknown system {request.system!r}: the planner searches ds or np")
    if not is_seconds(request.timeout):
        raise ValueError(f"the timeout must be a positive number of seconds: {request.timeout!r}")
    if not isinstance(request.max_len, int) or isinstance(request.max_len, bool):
        raise ValueError(f"max_len must be a whole number: {request.max_len!r}")
    if request.similarity is not None and not isinstance(request.similarity, dict):
        raise ValueError("similarity must map library hints to numbers")
    library = library_from_json(request.library, request.system)
    book = RecipeBook(tuple(request.book_choice))
    if not isinstance(request.state, dict):
        raise ValueError("a state is {'inventory': {item: count}, 'slots': [at most 2 items]}")
    return library, book, State.from_json(request.state)


def execute(request: PlanRequest, cancelled: CancelFlag) -> JobOutcome:
    """Run one request to an outcome; never raises, so a bad request cannot end the worker."""
    t0 = time.perf_counter()

    def outcome(status: JobStatus, result: dict[str, Any] | None, error: str | None) -> JobOutcome:
        seconds = time.perf_counter() - t0
        return JobOutcome(request.job_id, status, result, error, os.getpid(), seconds)

    try:
        library, book, state = _rebuild(request)
    except (ValueError, TypeError, KeyError) as err:
        # Invalid library JSON, an unknown item, a malformed book or state: the request is
        # at fault, and the message is meant for whoever wrote it.
        return outcome(JobStatus.ERROR, None, f"invalid request: {err}")
    try:
        result = solve(
            library,
            book,
            state,
            request.goal,
            request.hint,
            proposer=request.proposer,
            similarity=request.similarity,
            timeout=request.timeout,
            max_expansions=request.max_expansions,
            cancelled=cancelled.is_set,
            max_len=request.max_len,
        )
    except ValueError as err:  # the planner's own checks: goal, hint, proposer, max_len
        return outcome(JobStatus.ERROR, None, f"invalid request: {err}")
    except MemoryError:
        raise  # the worker may be unusable: let it die and be replaced (reported as a crash)
    except UpstreamError as err:  # an LLM server's failure: its own text is in the log only
        return outcome(JobStatus.ERROR, None, err.public)
    except Exception as err:
        # Its text may quote anything (an upstream's answer): the job gets a reference.
        log.exception("planner error in job %s", request.job_id)
        return outcome(JobStatus.ERROR, None, public_message(err))
    return outcome(JobStatus(result.status), result.to_json(), None)


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with(parent: int) -> None:
    """Have the kernel SIGKILL this process when `parent` (its creating thread) dies (Linux).

    A search process must not outlive the process that runs its jobs (the API's local pool,
    an RQ worker): it would search on with nobody to stop it hard or take its outcome.
    Elsewhere (no prctl) `watch_parent` notices the parent's death within PARENT_CHECK.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
            return
    except (OSError, AttributeError):
        log.warning("prctl is unavailable: a search process may outlive its worker")
        return
    if os.getppid() != parent:
        os._exit(1)  # the parent died before the prctl


def watch_parent(parent: int) -> None:
    """Exit as soon as `parent` is gone, checked every PARENT_CHECK: the portable fallback to
    PR_SET_PDEATHSIG (no prctl, or not Linux), and also the cover for a search in progress
    (the loop in `main` checks only between jobs). A thread, so that a search in progress
    does not stop it: the search yields the interpreter every few milliseconds. A dead
    parent's orphan is re-parented, so its parent pid changes."""

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK)
            if os.getppid() != parent:
                os._exit(1)  # nobody is left to take the outcome or stop the search

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def main(
    tasks: TaskQueue,
    results: Connection,
    cancelled: CancelFlag,
    *,
    nice: int = 0,
    die_with_parent: int | None = None,
    idle: bool = False,
) -> None:
    """The worker loop: one pickled PlanRequest at a time from `tasks`, until None.

    The server clears `cancelled` before it hands over each job (clearing it here, after the
    job is taken, would lose a cancel sent between hand-over and take-up). SIGINT is ignored:
    Ctrl-C in the server's terminal reaches the whole process group, and the server stops its
    workers itself. A worker dies with the process that started it (`die_with_parent`, its
    pid: the API process for the local pool, the RQ worker for a queue's search process),
    by PR_SET_PDEATHSIG where there is one and by `watch_parent` everywhere, even
    mid-search. An RQ worker's search process also searches at a lower CPU priority
    (`nice`), so that API processes on the same machine come first; with `idle`, in the
    kernel's idle class as well (Linux), which gives way to any other task the moment it
    wakes, where a niced search may keep the core until its slice ends.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    scrub_logs()  # a proposer's upstream URL may carry a key in its query string
    if die_with_parent is not None:
        die_with(die_with_parent)
    watch_parent(os.getppid() if die_with_parent is None else die_with_parent)
    if nice:
        os.nice(nice)
    if idle and hasattr(os, "SCHED_IDLE"):
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    results.send(("ready", os.getpid()))
    parent = parent_process()
    while True:
        try:
            payload = tasks.get(timeout=PARENT_CHECK)
        except queue.Empty:
            if parent is not None and not parent.is_alive():
                return
            continue
        if payload is None:
            return
        request: PlanRequest = pickle.loads(payload)
        try:
            results.send(("started", request.job_id))
            results.send(("done", execute(request, cancelled)))
            release()  # free the finished search's memo now, while idle
        except (BrokenPipeError, EOFError):
            return  # the server closed our pipe: it has given up on us
