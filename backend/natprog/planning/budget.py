"""How long a search may run: a wall-clock deadline, a cancel flag, a count of expansions.

The planner calls `tick()` once per expansion. Checking the clock and the flag costs a system
call, so it happens every `CHECK_EVERY` expansions: an expansion takes microseconds, which
keeps the reaction to a cancel or a deadline far below 100 ms.
"""

from __future__ import annotations

import time
from collections.abc import Callable

CHECK_EVERY = 128


class Stop(Exception):
    """Raised inside the search to unwind it; `status` is 'timeout' or 'cancelled'."""

    def __init__(self, status: str) -> None:
        super().__init__(status)
        self.status = status


class Budget:
    def __init__(
        self,
        timeout: float | None = None,
        max_expansions: int | None = None,
        cancelled: Callable[[], bool] | None = None,
    ) -> None:
        if timeout is not None and timeout <= 0:
            raise ValueError("the timeout must be positive")
        if max_expansions is not None and max_expansions <= 0:
            raise ValueError("the budget of expansions must be positive")
        self.started = time.monotonic()
        self.deadline = None if timeout is None else self.started + timeout
        self.max_expansions = max_expansions
        self.cancelled = cancelled
        self.expansions = 0
        self._polls = 0
        self._next_check = self._next()

    def _next(self) -> int:
        nxt = self.expansions + CHECK_EVERY
        return nxt if self.max_expansions is None else min(nxt, self.max_expansions)

    def tick(self) -> None:
        self.expansions += 1
        if self.expansions >= self._next_check:
            self.check()

    def poll(self) -> None:
        """Check the clock and the cancel flag now and then without counting an expansion:
        for loops that replay memoised work, so that the deterministic count of expansions
        does not depend on how often they run, yet a cancel is still noticed in time."""
        self._polls += 1
        if self._polls & (CHECK_EVERY - 1) == 0:
            if self.cancelled is not None and self.cancelled():
                raise Stop("cancelled")
            if self.deadline is not None and time.monotonic() >= self.deadline:
                raise Stop("timeout")

    def check(self) -> None:
        if self.max_expansions is not None and self.expansions >= self.max_expansions:
            raise Stop("timeout")
        if self.cancelled is not None and self.cancelled():
            raise Stop("cancelled")
        if self.deadline is not None and time.monotonic() >= self.deadline:
            raise Stop("timeout")
        self._next_check = self._next()

    @property
    def seconds(self) -> float:
        return time.monotonic() - self.started
