"""One asyncio lock per name, kept only while someone holds it or waits for it.

Why: entries into one experiment wait for one another on its row lock; entries into another
must not wait behind them. The names come from URLs (an experiment id), so a lock exists only
while requests use it: made on the first, dropped when the last leaves, bounded by the
requests in flight rather than by every id anyone ever typed.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager


class KeyedLocks:
    def __init__(self) -> None:
        self._locks: dict[str, tuple[asyncio.Lock, int]] = {}  # name → lock, holders+waiters

    @asynccontextmanager
    async def hold(self, name: str) -> AsyncIterator[None]:
        lock, users = self._locks.get(name) or (asyncio.Lock(), 0)
        self._locks[name] = (lock, users + 1)
        try:
            async with lock:
                yield
        finally:
            _, users = self._locks[name]
            if users == 1:
                del self._locks[name]
            else:
                self._locks[name] = (lock, users - 1)

    def __len__(self) -> int:
        return len(self._locks)
