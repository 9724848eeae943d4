"""How fast a running search stops when it is cancelled or its deadline passes.

Why: DESIGN.md §4 and §7 promise that a cancel or a timeout returns within 100 ms — the
participant's Cancel button and the study's 30 s limit rely on it. The issue's target is a
p99 under 100 ms.

The search is a hard one: an NP library of ~1,000 entries (taught curricula of 8 books, see
common.teacher_library) and a query that runs for seconds before it fails: bed, bread or
pinwheel under book(0, 0.5), naive proposer, max_len 7 (at the study's max_len 5 these fail
within a second, too soon for cancels late in a search; the code path is the same). Three
measurements:

- cancel, thread: solve() runs in a thread with `cancelled=threading.Event().is_set`; the main
  thread sets the event after a random delay (uniform 20 ms – 1.5 s) and measures from the set
  to solve() returning;
- timeout: solve() with a random timeout (uniform 20 ms – 1.5 s); the overshoot is the wall time
  of the call minus the timeout (and, separately, PlanResult.seconds minus the timeout);
- cancel, process: solve() runs in a worker process (spawned, as the study server's pool
  will) with `cancelled=multiprocessing.Event().is_set`; the parent sets the event and the
  latency runs from the set to solve() returning in the worker (CLOCK_MONOTONIC is system-wide
  on Linux), and to the parent receiving the result.

In the thread case the flag can only be set once the main thread gets the GIL, so that
latency is given both from the set and from when the cancel was due (the end of the sleep).
Nothing is cleaned between samples (no gc.collect()), as in a long-running worker. A
diagnostic repeats the thread cancel and the deadline with Python's cyclic garbage
collector disabled during each search, to show how much of the latency is collector pauses.
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import random
import threading
import time
from dataclasses import asdict, dataclass
from multiprocessing.connection import Connection
from multiprocessing.synchronize import Event as MPEvent

from common import Report, ms, progress, summary, teacher_library
from natprog.craftlite import EMPTY, book, hint_for
from natprog.planning.search import solve
from natprog.systems import NPLibrary

LIBRARY_ENTRIES = 1000
QUERY_BOOK = (0, 0.5)
GOALS = ("bed", "bread", "pinwheel")
# Under the current planner no max_len-5 query tried (1,000-entry libraries, empty and rich
# inventories) runs longer than ~0.8 s; max_len 7 makes the same query run ~5 s through the
# same code, long enough that every cancel lands while it is running.
HARD_MAX_LEN = 7
DELAY = (0.02, 1.5)
SAMPLES = 100
DIAGNOSTIC_SAMPLES = 30
TARGET = 0.100


@dataclass(frozen=True)
class Sample:
    kind: str
    goal: str
    delay: float  # delay before the cancel, or the timeout
    status: str
    latency: float  # cancel: flag set → solve() returned; timeout: wall − timeout
    extra: float  # a second view of the same sample, see SPECS


def _query(i: int) -> tuple[str, str]:
    goal = GOALS[i % len(GOALS)]
    return goal, hint_for(book(*QUERY_BOOK), goal)


def cancel_in_thread(library: NPLibrary, i: int, delay: float, no_gc: bool = False) -> Sample:
    """Cancel a search running in a thread; `extra` is measured from when the cancel was due.

    The main thread needs the GIL to set the flag, so while the search thread holds it (during
    a garbage collection, for instance) the set itself is late: "due → returned" includes that
    wait, as a cancel arriving on a server's request thread would.
    """
    goal, hint = _query(i)
    flag = threading.Event()
    out: dict[str, object] = {}

    def run() -> None:
        out["result"] = solve(
            library,
            book(*QUERY_BOOK),
            EMPTY,
            goal,
            hint,
            proposer="naive",
            timeout=None,
            cancelled=flag.is_set,
            max_len=HARD_MAX_LEN,
        )
        out["returned"] = time.monotonic()

    if no_gc:
        gc.disable()
    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    due = time.monotonic() + delay
    time.sleep(delay)
    set_at = time.monotonic()
    flag.set()
    worker.join()
    if no_gc:
        gc.enable()
        gc.collect()  # outside the measured span: the diagnostic must not grow without bound
    returned: float = out["returned"]  # type: ignore[assignment]
    status: str = out["result"].status  # type: ignore[attr-defined]
    kind = "cancel, thread" + (" (gc off)" if no_gc else "")
    return Sample(kind, goal, delay, status, returned - set_at, returned - due)


def deadline(library: NPLibrary, i: int, timeout: float, no_gc: bool = False) -> Sample:
    """A search with a timeout; `extra` is PlanResult.seconds − timeout."""
    goal, hint = _query(i)
    if no_gc:
        gc.disable()
    t0 = time.perf_counter()
    res = solve(
        library,
        book(*QUERY_BOOK),
        EMPTY,
        goal,
        hint,
        proposer="naive",
        timeout=timeout,
        max_len=HARD_MAX_LEN,
    )
    wall = time.perf_counter() - t0
    if no_gc:
        gc.enable()
        gc.collect()
    kind = "timeout" + (" (gc off)" if no_gc else "")
    return Sample(kind, goal, timeout, res.status, wall - timeout, res.seconds - timeout)


# (kind, figure, label, checked against the target)
SPECS: tuple[tuple[str, str, str, bool], ...] = (
    ("cancel, thread", "latency", "cancel, thread: flag set → solve() returns", False),
    ("cancel, thread", "extra", "cancel, thread: cancel due → solve() returns", True),
    ("timeout", "latency", "deadline overshoot (wall − timeout)", True),
    ("timeout", "extra", "deadline overshoot (PlanResult.seconds − timeout)", False),
    ("cancel, process", "latency", "cancel, worker process: flag set → solve() returns", True),
    ("cancel, process", "extra", "cancel, worker process: flag set → parent has the result", False),
    (
        "cancel, thread (gc off)",
        "extra",
        "diagnostic, gc disabled: cancel, thread (from due)",
        False,
    ),
    ("timeout (gc off)", "latency", "diagnostic, gc disabled: deadline overshoot", False),
)


def worker_main(conn: Connection, flag: MPEvent) -> None:
    """A planner worker: builds its library, then runs one search per request until None."""
    library, _ = teacher_library("np", LIBRARY_ENTRIES)
    conn.send("ready")
    while (i := conn.recv()) is not None:
        goal, hint = _query(i)
        conn.send(("started", time.monotonic()))
        res = solve(
            library,
            book(*QUERY_BOOK),
            EMPTY,
            goal,
            hint,
            proposer="naive",
            timeout=None,
            cancelled=flag.is_set,
            max_len=HARD_MAX_LEN,
        )
        conn.send((res.status, time.monotonic()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=SAMPLES)
    parser.add_argument("--quick", action="store_true", help="20 samples each (a smoke test)")
    args = parser.parse_args()
    n = 20 if args.quick else args.samples
    n_diag = min(n, DIAGNOSTIC_SAMPLES)
    t_start = time.perf_counter()
    rng = random.Random(0)

    report = Report("cancel_latency", "4. Cancel and deadline latency", __doc__ or "")
    library, seeds = teacher_library("np", LIBRARY_ENTRIES)
    report.note(
        f"Library: {len(library)} NP entries (curricula of books {seeds[0]}…{seeds[-1]}, "
        f"r = 0.5); queries {', '.join(GOALS)} under book{QUERY_BOOK}, in turn."
    )
    samples: list[Sample] = []
    ctx = mp.get_context("spawn")
    flag = ctx.Event()
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=worker_main, args=(child, flag), daemon=True)
    proc.start()
    with progress() as bar:
        task = bar.add_task("cancel in a thread", total=n)
        for i in range(n):
            samples.append(cancel_in_thread(library, i, rng.uniform(*DELAY)))
            bar.advance(task)
        task = bar.add_task("deadline", total=n)
        for i in range(n):
            samples.append(deadline(library, i, rng.uniform(*DELAY)))
            bar.advance(task)
        task = bar.add_task("cancel in a worker process", total=n)
        assert parent.recv() == "ready"
        for i in range(n):
            delay = rng.uniform(*DELAY)
            flag.clear()
            parent.send(i)
            _, _started = parent.recv()
            time.sleep(delay)
            set_at = time.monotonic()
            flag.set()
            status, returned = parent.recv()
            received = time.monotonic()
            samples.append(
                Sample(
                    "cancel, process",
                    _query(i)[0],
                    delay,
                    status,
                    returned - set_at,
                    received - set_at,
                )
            )
            bar.advance(task)
        parent.send(None)
        proc.join(timeout=10)
        task = bar.add_task("diagnostic: gc off", total=2 * n_diag)
        for i in range(n_diag):
            samples.append(cancel_in_thread(library, i, rng.uniform(*DELAY), no_gc=True))
            bar.advance(task)
            samples.append(deadline(library, i, rng.uniform(*DELAY), no_gc=True))
            bar.advance(task)

    rows = []
    for kind in dict.fromkeys(k for k, *_ in SPECS):
        expected = "timeout" if kind.startswith("timeout") else "cancelled"
        early = sum(s.kind == kind and s.status != expected for s in samples)
        if early:
            report.note(f"{kind}: {early} searches ended on their own first (left out).")
    for kind, figure, label, checked in SPECS:
        expected = "timeout" if kind.startswith("timeout") else "cancelled"
        values = [getattr(s, figure) for s in samples if s.kind == kind and s.status == expected]
        st = summary(values)
        rows.append(
            (label, len(values), ms(st["p50"]), ms(st["p95"]), ms(st["p99"]), ms(st["max"]))
        )
        if checked:
            report.target(
                f"{label}: p99 (max)",
                f"{ms(st['p99'])} ({ms(st['max'])}), n = {len(values)}",
                "p99 < 100 ms",
                st["p99"] < TARGET,
            )
    report.table("Latency (wall clock)", ("measurement", "n", "p50", "p95", "p99", "max"), rows)
    over = sorted(
        (s for s in samples if max(s.latency, s.extra) >= TARGET),
        key=lambda s: -max(s.latency, s.extra),
    )
    report.table(
        "Samples at or above 100 ms (either view)",
        ("kind", "goal", "delay / timeout", "latency", "second view"),
        [(s.kind, s.goal, f"{s.delay:.3f} s", ms(s.latency), ms(s.extra)) for s in over],
    )
    report.data = {"samples": [asdict(s) for s in samples]}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
