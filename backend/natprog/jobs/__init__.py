"""Planner jobs for the study server: searches run in worker processes, reported once each.

The server depends on `JobRunner`, `PlanRequest` and `JobOutcome` only; `LocalProcessRunner`
(a local process pool) is the embedded default, `RqRunner` (`rq_runner.py`, RQ over Redis)
the distributed one.
Nothing here imports the web, database or embedding stacks, so workers start fast.
"""

from collections.abc import Callable
from typing import Any

from natprog.jobs.local import LocalProcessRunner
from natprog.jobs.runner import STATUSES, JobOutcome, JobRunner, PlanRequest, RunnerUnavailable

__all__ = [
    "STATUSES",
    "JobOutcome",
    "JobRunner",
    "LocalProcessRunner",
    "PlanRequest",
    "RunnerUnavailable",
    "make_runner",
]


def make_runner(
    queue_url: str,
    workers: int,
    queued_search: Callable[[], Callable[[PlanRequest], Any]] | None = None,
    nice: int = 0,
    idle: bool = False,
) -> JobRunner:
    """The runner the settings ask for: RQ over Redis when a queue URL is set, else a local
    pool of `workers` processes, searching `nice` steps below this process's CPU priority (RQ's
    workers apply their own settings), in the kernel's idle class with `idle`. (RQ is imported
    only when used.)

    `queued_search` gives the function RQ's workers run for a request; it is called only for
    an RQ runner, so that the caller imports that function (and RQ) only then."""
    if queue_url:
        from natprog.jobs.rq_runner import RqRunner

        if queued_search is None:
            raise ValueError("an RQ runner needs the function its workers run (queued_search)")
        return RqRunner(queue_url, queued_search())
    return LocalProcessRunner(workers=workers, nice=nice, idle=idle)
