"""Server CPU per request, idle: one participant's requests, one at a time, against the real
server, with the server process's CPU time (psutil) read before and after each batch.

Why: the latency of a loaded server is its CPU per request times the queue in front of it; on
a 2-core machine shared with planner workers, each millisecond of CPU per request counts.
The issue's target: `GET /api/session` and the write endpoints a few ms each.

Run: .venv/bin/python bench/request_cpu.py [--db sqlite|postgres] [--n 300]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
import psutil

from api_setup import participant_in_task
from common import machine_info, markdown_table
from loadtest.server import Server, fresh_database
from loadtest.settings import ADMIN_TOKEN


def measure(db: str, n: int) -> list[tuple[str, int, float, float]]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp, fresh_database(db, Path(tmp)) as url:
        server = Server(url, Path(tmp), workers=1, embeddings=False)
        server.start()
        try:
            admin = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
            c = httpx.Client(base_url=server.base, timeout=30)
            config = {"name": "cpu", "conditions": ["dp"], "generations": 2}
            entry = participant_in_task(c, admin, config, "cpu1")
            h = {"Authorization": f"Bearer {entry['token']}"}
            proc = psutil.Process(server.pid)
            calls = [
                ("GET /api/session", lambda: c.get("/api/session", headers=h)),
                (
                    "POST /api/session/heartbeat",
                    lambda: c.post("/api/session/heartbeat", headers=h),
                ),
                (
                    "POST /api/session/events",
                    lambda: c.post(
                        "/api/session/events",
                        json={"events": [{"type": "ui_click", "payload": {"x": 1}}]},
                        headers=h,
                    ),
                ),
                (
                    "POST /api/session/dp/run",
                    lambda: c.post(
                        "/api/session/dp/run", json={"program": ["input wood"]}, headers=h
                    ),
                ),
            ]
            for name, call in calls:
                for _ in range(10):  # warm-up
                    call()
                t = proc.cpu_times()
                cpu0 = t.user + t.system
                lat = []
                for _ in range(n):
                    t0 = time.perf_counter()
                    r = call()
                    lat.append(time.perf_counter() - t0)
                    assert r.status_code < 500, r.text
                t = proc.cpu_times()
                cpu = (t.user + t.system - cpu0) / n
                rows.append((name, n, 1000 * cpu, 1000 * statistics.median(lat)))
        finally:
            server.stop()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--db", choices=("sqlite", "postgres"), default="postgres")
    parser.add_argument("--n", type=int, default=300)
    args = parser.parse_args()
    rows = measure(args.db, args.n)
    m = machine_info()
    print(f"{args.db}, {m['date']}, load average {psutil.getloadavg()[0]:.1f}, {sys.argv}")
    print(
        markdown_table(
            ("endpoint", "n", "server CPU per request", "latency p50 (client)"),
            [(name, k, f"{cpu:.2f} ms", f"{p50:.2f} ms") for name, k, cpu, p50 in rows],
        )
    )


if __name__ == "__main__":
    main()
