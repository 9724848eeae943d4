"""A stopped search is reported at once: its end must not pay for collecting its own garbage.

Why: the planner pauses the cyclic garbage collector while it searches. Re-enabled as it was,
the next allocation collected the youngest generation, which then held every object the search
had made — 55–170 ms after 1–3 s of search, spent between a cancel (or the deadline) and the
worker reporting it, and the main share of the RQ cancel's latency (bench/rq_cancel.py). The
search's objects are now frozen out of the collector until `release()`, after the report.
The test counts the objects the collector had to scan, not milliseconds, so it does not depend
on the machine's load.
"""

from __future__ import annotations

import gc
from typing import Any

from natprog.jobs.worker import execute
from natprog.planning.search import release
from tests.jobs.conftest import long


class _Flag:
    """A cancel that arrives after the planner checked it `after` times (128 expansions
    each): the same search, and the same objects, whatever the machine's load."""

    def __init__(self, after: int) -> None:
        self.checks = 0
        self.after = after

    def is_set(self) -> bool:
        self.checks += 1
        return self.checks > self.after


def test_a_cancelled_search_returns_without_scanning_its_objects() -> None:
    scans: list[tuple[int, int]] = []  # (generation, objects counted in the youngest)

    def record(phase: str, info: dict[str, Any]) -> None:
        if phase == "start" and flag.checks > flag.after:
            scans.append((info["generation"], gc.get_count()[0]))

    flag = _Flag(after=4000)
    assert gc.isenabled()
    gc.callbacks.append(record)
    try:
        outcome = execute(long("gc-probe"), flag)  # type: ignore[arg-type]
        young_after = gc.get_count()[0]
    finally:
        gc.callbacks.remove(record)
    try:
        assert outcome.status == "cancelled"
        assert gc.isenabled()
        # The search made more than 100 000 objects (about 180 000); none of them was scanned
        # on the way out, and none is left in the youngest generation for the next allocation.
        assert all(young < 100_000 for _, young in scans), scans
        assert young_after < 100_000
        assert gc.get_freeze_count() > 100_000
    finally:
        release()
    assert gc.get_freeze_count() == 0
