"""How fast the job runner reacts: cancel latency, submit-to-start, turnaround, worker cost.

Why: DESIGN.md §7 promises that cancelling a planner job stops it within 100 ms, and the
participant waits on every quick search, so the runner's own overhead (queue hand-over,
result pipe, monitor thread) must stay far below what a person notices. The planner benchmark
(cancel_latency.py) measures solve() itself; this one measures the whole path the server uses:
`LocalProcessRunner.submit/cancel` → worker process → `on_done` in the server process.

With a LocalProcessRunner of 2 workers (spawned, as the server's):

- cancel: a search that would run for minutes (the "explosive" NP library, bread, naive
  proposer) is submitted; once its worker has taken it (`on_start`) and a random delay
  (uniform 20-500 ms) has passed, `cancel()` is called; the latency runs from that call to
  `on_done` receiving status "cancelled";
- quick: a search solved in well under a millisecond (bread with a taught library), submitted
  to an idle runner: submit → `on_start` (submit-to-start) and submit → `on_done` (turnaround),
  and turnaround minus the worker's own wall time (the runner's overhead);
- burst: as many quick jobs submitted at once, to see the throughput of the pool;
- startup: seconds from spawning a worker to its "ready" message, for the first workers and
  for replacements after a SIGKILL;
- memory: each worker's RSS when idle at the start and after the long searches.

Run: .venv/bin/python bench/job_latency.py [--samples 100] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from natprog.craftlite import (
    EMPTY,
    book,
    hint_for,
)
from natprog.jobs import JobOutcome, LocalProcessRunner, PlanRequest
from natprog.systems.examples import explosive_library, taught_library

WORKERS = 2
CANCEL_DELAY = (0.02, 0.5)
TARGET = 0.100
QUICK_BOOK = book(1, 0.5)
LONG_BOOK = book(0, 0.0)


QUICK_LIBRARY = taught_library(QUICK_BOOK, ["bread"]).to_json()
LONG_LIBRARY = explosive_library().to_json()


def quick(job_id: str) -> PlanRequest:
    hint = hint_for(QUICK_BOOK, "bread")
    state = EMPTY.to_json()
    return PlanRequest(
        job_id, "np", QUICK_LIBRARY, QUICK_BOOK.choice, state, "bread", hint, "naive", None, 10.0
    )


def long(job_id: str) -> PlanRequest:
    state = EMPTY.to_json()
    return PlanRequest(
        job_id, "np", LONG_LIBRARY, LONG_BOOK.choice, state, "bread", "craft bread", "naive",
        None, 600.0,
    )  # fmt: skip


@dataclass
class Clock:
    """The runner's callbacks, stamping each event with the parent's clock."""

    started: dict[str, float] = field(default_factory=dict)
    done: dict[str, tuple[float, JobOutcome]] = field(default_factory=dict)
    cond: threading.Condition = field(default_factory=threading.Condition)

    def on_start(self, job_id: str, pid: int) -> None:
        with self.cond:
            self.started[job_id] = time.perf_counter()
            self.cond.notify_all()

    def on_done(self, outcome: JobOutcome) -> None:
        with self.cond:
            self.done[outcome.job_id] = (time.perf_counter(), outcome)
            self.cond.notify_all()

    def wait_started(self, job_id: str) -> float:
        with self.cond:
            if not self.cond.wait_for(lambda: job_id in self.started, 30):
                raise TimeoutError(f"{job_id} never started")
            return self.started[job_id]

    def wait_done(self, job_id: str) -> tuple[float, JobOutcome]:
        with self.cond:
            if not self.cond.wait_for(lambda: job_id in self.done, 30):
                raise TimeoutError(f"{job_id} never finished")
            return self.done[job_id]


def pct(values: list[float], p: float) -> float:
    """Nearest-rank percentile (p in 0-100)."""
    ordered = sorted(values)
    return ordered[max(0, min(len(ordered) - 1, round(p / 100 * len(ordered) + 0.5) - 1))]


def summary(values: list[float]) -> dict[str, float]:
    return {
        "n": len(values),
        "p50": pct(values, 50),
        "p95": pct(values, 95),
        "p99": pct(values, 99),
        "max": max(values),
    }


def row(name: str, values: list[float]) -> str:
    s = summary(values)
    cells = "".join(f"{s[k] * 1000:>10.2f}" for k in ("p50", "p95", "p99", "max"))
    return f"{name:<34}{s['n']:>6}{cells}"


def workers_rss(runner: LocalProcessRunner) -> list[tuple[int, int]]:
    return [(w["pid"], w["rss"]) for w in runner.stats()["workers"]]


def wait_workers_ready(runner: LocalProcessRunner, count: int) -> list[dict[str, Any]]:
    deadline = time.monotonic() + 30
    while True:
        workers = runner.stats()["workers"]
        if len(workers) == count and all(w["ready"] for w in workers):
            return workers
        if time.monotonic() > deadline:
            raise TimeoutError("workers never became ready")
        time.sleep(0.005)


def measure_cancel(runner: LocalProcessRunner, clock: Clock, n: int, rng: random.Random) -> dict:
    latencies: list[float] = []
    in_worker: list[float] = []
    statuses: dict[str, int] = {}
    for i in range(n):
        job = f"cancel-{i}"
        runner.submit(long(job))
        started = clock.wait_started(job)
        time.sleep(rng.uniform(*CANCEL_DELAY))
        t0 = time.perf_counter()
        runner.cancel(job)
        t1, outcome = clock.wait_done(job)
        statuses[outcome.status] = statuses.get(outcome.status, 0) + 1
        latencies.append(t1 - t0)
        # The worker's wall time runs from taking the job, just before it said "started":
        # an estimate (early by the pipe's latency) of when its search returned.
        in_worker.append(started + outcome.seconds - t0)
        progress("cancel", i + 1, n)
    return {"latency": latencies, "in_worker": in_worker, "statuses": statuses}


def measure_quick(runner: LocalProcessRunner, clock: Clock, n: int) -> dict:
    to_start: list[float] = []
    turnaround: list[float] = []
    overhead: list[float] = []
    for i in range(n):
        job = f"quick-{i}"
        t0 = time.perf_counter()
        runner.submit(quick(job))
        t2, outcome = clock.wait_done(job)
        if outcome.status != "solved":
            raise RuntimeError(f"quick job {job}: {outcome.status} {outcome.error}")
        to_start.append(clock.started[job] - t0)
        turnaround.append(t2 - t0)
        overhead.append(t2 - t0 - outcome.seconds)
        time.sleep(0.002)  # submitted to an idle runner, as a participant's click would be
        progress("quick", i + 1, n)
    return {"submit_to_start": to_start, "turnaround": turnaround, "overhead": overhead}


def measure_burst(runner: LocalProcessRunner, clock: Clock, n: int) -> dict:
    jobs = [f"burst-{i}" for i in range(n)]
    t0 = time.perf_counter()
    for job in jobs:
        runner.submit(quick(job))
    ends = [clock.wait_done(job)[0] for job in jobs]
    seconds = max(ends) - t0
    return {"jobs": n, "seconds": seconds, "jobs_per_second": n / seconds}


def measure_restart(runner: LocalProcessRunner, n: int) -> list[float]:
    """Seconds from a worker's SIGKILL until its replacement is ready."""
    out: list[float] = []
    for _ in range(n):
        victim = runner.stats()["workers"][0]["pid"]
        t0 = time.perf_counter()
        os.kill(victim, signal.SIGKILL)
        while True:
            workers = runner.stats()["workers"]
            pids = {w["pid"] for w in workers}
            if victim not in pids and len(workers) == WORKERS and all(w["ready"] for w in workers):
                break
            time.sleep(0.001)
        out.append(time.perf_counter() - t0)
    return out


def progress(name: str, i: int, n: int) -> None:
    if i % 25 == 0 or i == n:
        print(f"  {name}: {i}/{n}", file=sys.stderr, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=100, help="cancel samples (≥ 100)")
    parser.add_argument("--quick", type=int, default=200, help="quick-job samples")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="also write the raw figures here")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    load_before = os.getloadavg()[0]
    clock = Clock()
    t_spawn = time.perf_counter()
    with LocalProcessRunner(WORKERS) as runner:
        runner.start(clock.on_done, clock.on_start)
        first = wait_workers_ready(runner, WORKERS)
        all_ready = time.perf_counter() - t_spawn
        for i in range(10):  # warm up: first imports, first searches
            runner.submit(quick(f"warm-{i}"))
            clock.wait_done(f"warm-{i}")
        rss_idle = workers_rss(runner)
        quick_fig = measure_quick(runner, clock, args.quick)
        burst = measure_burst(runner, clock, 1000)
        cancel = measure_cancel(runner, clock, args.samples, rng)
        rss_after = workers_rss(runner)
        restarts = measure_restart(runner, 10)
        final = runner.stats()

    load = f"{load_before:.2f} before, {os.getloadavg()[0]:.2f} after"
    print(f"\nLocalProcessRunner, {WORKERS} workers, {os.cpu_count()} CPUs, 1-min load {load}")
    print(f"{'':<34}{'n':>6}{'p50 ms':>10}{'p95 ms':>10}{'p99 ms':>10}{'max ms':>10}")
    print(row("cancel → on_done (running job)", cancel["latency"]))
    print(row("  … until the search returned*", cancel["in_worker"]))
    print(row("quick: submit → start", quick_fig["submit_to_start"]))
    print(row("quick: submit → on_done", quick_fig["turnaround"]))
    print(row("quick: runner overhead", quick_fig["overhead"]))
    print(row("SIGKILL → replacement ready", restarts))
    print(f"cancel statuses: {cancel['statuses']}; within {TARGET * 1000:.0f} ms: "
          f"{sum(x <= TARGET for x in cancel['latency'])}/{len(cancel['latency'])}")  # fmt: skip
    print("* estimated from the worker's own wall time (early by the pipe's latency)")
    print(f"burst: {burst['jobs']} quick jobs in {burst['seconds']:.2f} s "
          f"({burst['jobs_per_second']:.0f} jobs/s)")  # fmt: skip
    startup = ", ".join(f"{w['startup_seconds'] * 1000:.0f} ms" for w in first)
    print(f"worker startup (spawn → ready): {startup}; all ready {all_ready * 1000:.0f} ms")
    mib = 1024 * 1024
    print("worker RSS idle:  " + ", ".join(f"pid {p}: {r / mib:.1f} MiB" for p, r in rss_idle))
    print("worker RSS after: " + ", ".join(f"pid {p}: {r / mib:.1f} MiB" for p, r in rss_after))
    print(f"counters: { {k: final[k] for k in ('submitted', 'completed', 'crashed', 'restarts')} }")
    if args.json:
        figures = {
            "cancel": summary(cancel["latency"]) | {"statuses": cancel["statuses"]},
            "cancel_in_worker": summary(cancel["in_worker"]),
            **{f"quick_{k}": summary(v) for k, v in quick_fig.items()},
            "restart": summary(restarts),
            "burst": burst,
            "startup_seconds": [w["startup_seconds"] for w in first],
            "rss_idle": rss_idle,
            "rss_after": rss_after,
        }
        args.json.write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
