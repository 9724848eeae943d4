"""NATPROG_DB_THREADS bounds how many requests of one API process run database work at once.

Why: the pool threads share one interpreter lock; under the 200-participant load (bench
RESULTS §12) forty of them interleaved in 5 ms slices and every request took as long as the
slowest. Requests beyond the limit wait on the event loop, holding no thread or connection.
"""

from __future__ import annotations

import asyncio
import threading
import time

from natprog.api.services import Services

from .conftest import make_settings


def test_at_most_db_threads_transactions_run_at_once(database_url) -> None:
    services = Services(make_settings(database_url, NATPROG_DB_THREADS=2))
    lock = threading.Lock()
    running, peak = 0, 0

    def work(db) -> int:
        nonlocal running, peak
        with lock:
            running += 1
            peak = max(peak, running)
        time.sleep(0.15)
        with lock:
            running -= 1
        return 1

    async def burst() -> list[int]:
        reads = [services.read(work) for _ in range(4)]
        writes = [services.write(work) for _ in range(2)]
        return await asyncio.gather(*reads, *writes)

    try:
        assert asyncio.run(burst()) == [1] * 6
    finally:
        services.engine.dispose()
        services.read_engine.dispose()
    assert peak == 2  # 6 without the limit (the default thread pool has 40 threads)
