"""Throughput of the RQ planner workers on quick searches: how many jobs per second two
`natprog worker` processes finish, and the worker CPU each job costs.

Why: the searches of a study are mostly quick (a library hit, a hint that names raw
materials: under 1 ms in `solve()`), so what a worker can serve is set by its per-job
overhead — the work horse RQ forks, the claim, heartbeat, cancel listener and outcome
transactions — not by the planner. Under the 200-participant load the queue grew to 120 jobs
with 2 workers; this measures the overhead alone, with nothing else running.

N quick jobs (bread with a taught DS library, tests/jobs/conftest.py `quick`) are queued at
once through the API's RQ runner and run by `natprog worker --processes 2` (nice 10) on a
fresh Postgres database and Redis database 12. Reported: the wall time until every job is
final, jobs per second, the workers' CPU time per job (psutil: each worker process's own time
and that of the horses it reaped, read before and after), and submit → final turnaround.

Run: .venv/bin/python bench/rq_throughput.py [--n 200]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import psutil

BACKEND = Path(__file__).resolve().parents[1] / "backend"
sys.path.insert(0, str(BACKEND))

from redis import Redis  # noqa: E402
from sqlalchemy import select  # noqa: E402
from tests.dbs import fresh_database  # noqa: E402
from tests.jobs.conftest import quick  # noqa: E402
from tests.jobs.job_rows import insert_job  # noqa: E402
from tests.jobs.rq_fixtures import REDIS_HOST, Workers, in_task, launch, rq_app  # noqa: E402

from common import machine_info, markdown_table  # noqa: E402
from natprog.craftlite import RAW  # noqa: E402
from natprog.db import make_engine, session_factory  # noqa: E402
from natprog.db.models import PlannerJob, StudySession  # noqa: E402
from natprog.study.sessions import config_for, context_for  # noqa: E402
from natprog.study.states import FINAL_JOB  # noqa: E402


def tree_cpu(pid: int) -> float:
    """CPU seconds of a process tree: each live process's own time and that of the children
    it has reaped (the work horses a worker forks and waits for, however short-lived)."""
    root = psutil.Process(pid)
    total = 0.0
    for p in [root, *root.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system + t.children_user + t.children_system
    return total


def bench_queue(number: int = 12) -> Iterator[str]:
    """A Redis database of the benchmarks' own (the tests own 1-4), flushed before and after."""
    url = f"{REDIS_HOST}/{number}"
    with Redis.from_url(url) as r:
        r.flushdb()
        yield url
        r.flushdb()


def easy_search(view: dict, url: str) -> tuple[int, dict]:
    """A search solved at once in this session's own book: an item made of two raw
    materials, with the hint that names them (as most of a study's searches are quick)."""
    engine = make_engine(url)
    with session_factory(engine)() as db:
        session = db.get(StudySession, view["session_id"])
        ctx = context_for(session, config_for(db, session))
    engine.dispose()
    item, (a, b) = next((i, ab) for i, ab in view["recipe_book"].items() if set(ab) <= set(RAW))
    changes = {
        "book_choice": ctx.book.choice,
        "library": {"system": "np", "entries": []},
        "goal": item,
        "hint": f"craft {item} with {a} and {b}",
    }
    return int(view["session_id"]), changes


def pct(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, round(q * (len(values) - 1)))]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--processes", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        db = fresh_database("postgres", Path(tmp))
        url = next(db)
        queue = bench_queue()
        queue_url = next(queue)
        workers = Workers(url, queue_url, processes=args.processes)
        try:
            with rq_app(url, queue_url) as api:
                runner = api.app.state.services.runner
                exp = launch(api, session_minutes=30, conditions=["np"])
                people = [in_task(api, exp, f"tp{i:03d}") for i in range(4)]
                asks = [easy_search(p.get("/api/session").json(), url) for p in people]
                jobs = []
                for i in range(args.n):
                    session_id, changes = asks[i % len(asks)]
                    # Held by this API process, as search_jobs.submit does, so that its
                    # heartbeat keeps the queued jobs alive however long they wait.
                    job_id = insert_job(
                        url, session_id, status="queued", owner=runner.holder, heartbeat_at=None
                    )
                    jobs.append(quick(job_id, **changes))
                ids = [j.job_id for j in jobs]
                time.sleep(1.0)
                before = tree_cpu(workers.proc.pid)
                t0 = time.monotonic()
                for job in jobs:
                    runner.submit(job)
                engine = make_engine(url)
                factory = session_factory(engine)
                while True:
                    with factory() as s:
                        rows = s.scalars(select(PlannerJob).where(PlannerJob.id.in_(ids))).all()
                    if all(r.status in FINAL_JOB for r in rows):
                        break
                    if time.monotonic() - t0 > 300:
                        raise SystemExit("jobs not final after 300 s")
                    time.sleep(0.05)
                wall = time.monotonic() - t0
                time.sleep(0.5)  # the last horses reaped by their workers
                cpu = tree_cpu(workers.proc.pid) - before
                statuses = [r.status for r in rows]
                errors = {r.error for r in rows if r.error}
                turnaround = [(r.finished_at - r.created_at).total_seconds() for r in rows]
                engine.dispose()
        finally:
            workers.stop()
            for gen in (queue, db):
                for _ in gen:
                    pass
    m = machine_info()
    print(f"{m['date']}, commit {m['commit']}, {m['nproc']} cores, {sys.argv}")
    print(f"load average at the end: {psutil.getloadavg()}")
    print(f"final states: { {str(s): statuses.count(s) for s in set(statuses)} }")
    for error in sorted(errors)[:5]:
        print(f"error: {error}")
    rows_out = [
        ("jobs", args.n),
        ("wall time until all final", f"{wall:.2f} s"),
        ("jobs per second", f"{args.n / wall:.1f}"),
        ("worker CPU per job", f"{1000 * cpu / args.n:.1f} ms"),
        (
            "turnaround p50 / p99 (queue wait included)",
            f"{statistics.median(turnaround):.2f} s / {pct(turnaround, 0.99):.2f} s",
        ),
    ]
    print(markdown_table(("measure", "value"), rows_out))


if __name__ == "__main__":
    main()
