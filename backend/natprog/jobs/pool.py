"""The local runner's worker processes: each slot's process, its pipes and cancel flag, how it
is started, killed and replaced. The jobs they run are `local.py`'s business.

Each worker has its own task queue, result pipe and cancel flag, all replaced with the worker,
so a crashed worker cannot leave shared state (a held lock, half a message) behind. A worker
that dies before it is ready (a broken install, no memory) is restarted after a pause that
doubles up to RESTART_MAX, rather than in a hot loop; one that dies later is replaced at once.
The runner calls these methods under its own lock.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.context import SpawnContext
from multiprocessing.process import BaseProcess
from multiprocessing.queues import Queue
from typing import Any

from natprog.jobs import worker as worker_module
from natprog.jobs.worker import CancelFlag

RESTART_MIN, RESTART_MAX = 0.5, 10.0


@dataclass(eq=False)
class PoolWorker:
    slot: int
    process: BaseProcess
    tasks: Queue
    results: Connection
    cancelled: CancelFlag
    spawned: float
    ready_after: float | None = None  # seconds from spawn to its "ready" message
    job: Any = None  # the runner's job record while it runs one
    jobs_done: int = 0
    dead: bool = False
    pid: int = field(init=False)

    def __post_init__(self) -> None:
        assert self.process.pid is not None, "a worker is recorded once started"
        self.pid = self.process.pid  # kept: the process object is closed once it is reaped


def exit_reason(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"exit code {code}, {signal.Signals(-code).name}"
        except ValueError:
            pass
    return f"exit code {code}"


def search_options(nice: int, idle: bool) -> dict[str, Any]:
    """`worker.main`'s keywords for this process's search processes: they search `nice` steps
    below it (in the kernel's idle class with `idle`) and die with it."""
    return {"nice": nice, "idle": idle, "die_with_parent": os.getpid()}


class Slots:
    """A fixed number of worker slots; `workers[slot]` is None while it awaits a replacement,
    due at `restart_at[slot]`."""

    def __init__(self, ctx: SpawnContext, options: dict[str, Any] | None = None) -> None:
        self._ctx = ctx
        self._options = options or {}  # keyword arguments of each worker's `main`
        self.workers: list[PoolWorker | None] = []
        self.restart_at: dict[int, float] = {}
        self._restart_delay: dict[int, float] = {}

    def fill(self, n: int) -> None:
        """Start `n` workers, or none: no half-started pool is left behind."""
        try:
            for slot in range(n):
                self.workers.append(self.spawn(slot))
        except BaseException:
            for w in self.workers:
                if w is not None:
                    self.discard(w)
            self.workers, self.restart_at = [], {}
            raise

    def spawn(self, slot: int) -> PoolWorker:
        tasks = self._ctx.Queue()
        # A job a dead worker never read must not make the server's exit wait for the
        # queue's feeder thread to deliver it.
        tasks.cancel_join_thread()
        results, child_end = self._ctx.Pipe(duplex=False)
        flag = CancelFlag(self._ctx)
        process = self._ctx.Process(
            target=worker_module.main,
            args=(tasks, child_end, flag),
            kwargs=self._options,
            name=f"planner-worker-{slot}",
            daemon=True,  # never outlive the server, even if it forgets to shut down
        )
        process.start()
        child_end.close()  # the worker holds the only write end: its death reads as EOF
        return PoolWorker(slot, process, tasks, results, flag, time.monotonic())

    def discard(self, w: PoolWorker) -> None:
        """Kill a worker (if it is not dead yet), release everything that was its own, and
        schedule its slot's replacement."""
        w.dead = True
        if w.process.is_alive():
            w.process.kill()
        w.process.join(1.0)
        if w.process.exitcode is not None:
            w.process.close()  # its sentinel and pipes now, not whenever it is collected
        w.tasks.close()
        w.results.close()
        self.workers[w.slot] = None
        if w.ready_after is None:  # it never got going: whatever killed it may do so again
            delay = min(self._restart_delay.get(w.slot, RESTART_MIN / 2) * 2, RESTART_MAX)
            self._restart_delay[w.slot] = delay
        else:
            delay = 0.0
            self._restart_delay.pop(w.slot, None)
        self.restart_at[w.slot] = time.monotonic() + delay

    def due(self, now: float) -> list[int]:
        """The slots whose replacement is due now (no longer scheduled once returned)."""
        slots = [s for s, at in self.restart_at.items() if now >= at]
        for s in slots:
            del self.restart_at[s]
        return slots

    def live(self) -> list[PoolWorker]:
        return [w for w in self.workers if w is not None]

    def holding(self, job: Any) -> PoolWorker | None:
        return next((w for w in self.live() if w.job is job), None)
