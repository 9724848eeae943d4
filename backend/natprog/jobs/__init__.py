"""Planner jobs for the study server: searches run in worker processes, reported once each.

The server depends on `JobRunner`, `PlanRequest` and `JobOutcome` only; `LocalProcessRunner`
is today's implementation (a local process pool), to be swapped for a distributed queue.
Nothing here imports the web, database or embedding stacks, so workers start fast.
"""

from natprog.jobs.local import LocalProcessRunner
from natprog.jobs.runner import STATUSES, JobOutcome, JobRunner, PlanRequest

__all__ = ["STATUSES", "JobOutcome", "JobRunner", "LocalProcessRunner", "PlanRequest"]
