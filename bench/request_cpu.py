"""Server CPU per request, idle: one participant's requests, one at a time, against the real
server, with the server process's CPU time (psutil) read before and after each batch.

Why: the latency of a loaded server is its CPU per request times the queue in front of it; on
a 2-core machine shared with planner workers, each millisecond of CPU per request counts.
The issue's target: `GET /api/session` and the write endpoints a few ms each.

What is measured, on two servers per tree, one kind after the other:
- a DP participant in its task, alone on its server, with no search running anywhere, as
  issue 20 defines its target (view, heartbeat, UI event, workspace save, phase refresh, DP
  run);
- an NP participant whose chain has a 64-entry library and whose search is running (its
  view, and the job poll: under load the most frequent request, every 250 ms of every running
  search). The search never ends by itself (the explosive library under the all-A book,
  300 s timeout); its worker is set to the lowest CPU priority, so it takes only what the
  server and this client leave. The server's loops watching the search (20 looks a second)
  are counted in these rows, and in the "idle" row of that server.

Each endpoint is measured in `--rounds` batches of `--n` requests; the figure is the median
over batches of (server CPU in the batch) / n. With `--old-tree DIR` (a git worktree of an
earlier commit) a second server runs that tree's code on a database of its own, and the
batches alternate between the two servers, so both see the same machine load.

Run: .venv/bin/python bench/request_cpu.py [--db sqlite|postgres] [--n 100] [--rounds 7]
     [--old-tree /tmp/old-natprog] [--new-tree /tmp/new-natprog]
(`--new-tree`: a tree of a commit instead of this checkout, e.g. while others' uncommitted
work is in it: `git archive <commit> backend alembic.ini db | tar -x -C DIR`.)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import psutil

from api_setup import participant_in_task
from common import machine_info, markdown_table
from loadtest.server import Server, explosive_entries, fresh_database, seed_library
from loadtest.settings import ADMIN_TOKEN

ADMIN = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
IDLE = "(no requests: server CPU ms per second, its background loops)"
IDLE_SEARCHING = "(no requests, a search running: server CPU ms per second)"
DP_RUN = "POST /api/session/dp/run (3 steps)"
DP_PROGRAM = ["input wood", "input wood", "input wood"]
# Issue 20's target: the mean of these five ≤ 1.0 ms of API CPU (SQLite, one participant).
TARGET = (
    "GET /api/session (DP)",
    "POST /api/session/heartbeat",
    "POST /api/session/events",
    "PUT /api/session/workspace",
    DP_RUN,
)
TARGET_ROW = "mean of the five of issue 20's target (GET, heartbeat, event, save, DP run)"
DP_CONFIG = {"name": "cpu", "conditions": ["dp"], "generations": 2}
# The load test's probe experiment: r=0 is the all-A book, under which the explosive library
# keeps a search for bread running until its timeout.
NP_CONFIG = {
    "name": "cpu-np",
    "conditions": ["np"],
    "generations": 2,
    "r": 0.0,
    "proposer": "naive",
    "solver_timeout": 300,
}


@dataclass
class Target:
    """One server under test and the requests this benchmark sends it."""

    label: str
    server: Server
    client: httpx.Client
    calls: dict[str, Callable[[], httpx.Response]] = field(default_factory=dict)


def _dp_calls(c: httpx.Client) -> dict[str, Callable[[], httpx.Response]]:
    dp = participant_in_task(c, ADMIN, DP_CONFIG, "cpu-dp")
    h = {"Authorization": f"Bearer {dp['token']}"}
    rev = [c.get("/api/session", headers=h).json()["workspace_rev"]]

    def save() -> httpx.Response:
        r = c.put(
            "/api/session/workspace",
            json={"workspace": {"blocks": {"n": rev[0]}}, "base_rev": rev[0]},
            headers=h,
        )
        if r.status_code == 200:
            rev[0] = r.json()["workspace_rev"]
        return r

    body = {"kind": "open_recipe_book", "payload": {"x": 1}}
    return {
        "GET /api/session (DP)": lambda: c.get("/api/session", headers=h),
        "POST /api/session/heartbeat": lambda: c.post("/api/session/heartbeat", headers=h),
        "POST /api/session/events": lambda: c.post("/api/session/events", json=body, headers=h),
        "PUT /api/session/workspace": save,
        "POST /api/session/phase (task → task, a refresh)": lambda: c.post(
            "/api/session/phase", json={"phase": "task"}, headers=h
        ),
        DP_RUN: lambda: c.post("/api/session/dp/run", json={"program": DP_PROGRAM}, headers=h),
    }


def _np_calls(c: httpx.Client, url: str) -> dict[str, Callable[[], httpx.Response]]:
    np = participant_in_task(c, ADMIN, NP_CONFIG, "cpu-np")
    seed_library(url, np["session_id"], explosive_entries())
    hn = {"Authorization": f"Bearer {np['token']}"}
    job = c.post("/api/session/jobs", json={"goal": "bread", "hint": "make bread"}, headers=hn)
    assert job.status_code == 202, job.text
    job_path = f"/api/session/jobs/{job.json()['id']}"

    def poll() -> httpx.Response:
        r = c.get(job_path, headers=hn)
        assert r.json()["status"] in ("queued", "running"), "the search ended: measure anew"
        return r

    return {
        "GET /api/session (NP, 64 entries, search running)": lambda: c.get(
            "/api/session", headers=hn
        ),
        "GET /api/session/jobs/{id} (running)": poll,
    }


@contextmanager
def target(label: str, db: str, tree: Path | None, *, searching: bool) -> Iterator[Target]:
    """A server on a fresh database, running this repository's code or `tree`'s: with the
    DP participant alone, or (`searching`) with the NP participant and its running search."""
    with tempfile.TemporaryDirectory() as tmp, fresh_database(db, Path(tmp)) as url:
        server = Server(url, Path(tmp), workers=1, embeddings=False)
        if tree is not None:  # imported before the editable install's finder
            server.env["PYTHONPATH"] = str(tree / "backend")
        # One participant sending hundreds of events a second: past the per-session allowance
        # (a 429 costs less than an event written, and would flatter the figure).
        server.env.update(NATPROG_EVENT_BURST="1000000", NATPROG_EVENT_BURST_BYTES="1000000000")
        server.start()
        try:
            c = httpx.Client(base_url=server.base, timeout=30)
            t = Target(label, server, c, _np_calls(c, url) if searching else _dp_calls(c))
            if searching:
                time.sleep(0.5)  # the search's worker has started: lower its priority
                for kid in server.children():
                    kid.nice(19)
            yield t
        finally:
            server.stop()


def batch(t: Target, name: str, n: int) -> tuple[float, list[float]]:
    """Server CPU per request (s) over `n` calls of `name`, and each call's latency."""
    call = t.calls[name]
    for _ in range(5):  # warm-up
        call()
    proc = psutil.Process(t.server.pid)
    cpu = proc.cpu_times()
    lat = []
    for _ in range(n):
        t0 = time.perf_counter()
        r = call()
        lat.append(time.perf_counter() - t0)
        assert r.status_code in (200, 202), f"{t.label} {name}: {r.status_code} {r.text[:300]}"
    after = proc.cpu_times()
    return (after.user + after.system - cpu.user - cpu.system) / n, lat


def measure(
    db: str, n: int, rounds: int, old: Path | None, new: Path | None = None
) -> dict[str, dict[str, list[float]]]:
    """{label: {endpoint: [cpu per request of each batch…, then latencies under 'lat:']}}.

    Two phases, each with its own servers: first the DP servers alone (issue 20's target:
    one participant and nothing else running on the machine), then the NP servers with
    their searches. Before, all four ran at once, so the target's rows were measured beside
    two searches spinning at nice 19, which took the other core and inflated every figure."""
    trees = ([("old", old)] if old is not None else []) + [("new", new)]
    labels = [label for label, _ in trees]
    out: dict[str, dict[str, list[float]]] = {label: {} for label in labels}
    for searching in (False, True):
        with ExitStack() as stack:
            servers = {
                label: stack.enter_context(target(label, db, tree, searching=searching))
                for label, tree in trees
            }
            for r in range(rounds):
                for label, t in servers.items():  # the background loops alone
                    proc = psutil.Process(t.server.pid)
                    before = sum(proc.cpu_times()[:2])
                    time.sleep(1.0)
                    idle = sum(proc.cpu_times()[:2]) - before
                    out[label].setdefault(IDLE_SEARCHING if searching else IDLE, []).append(idle)
                for name in servers[labels[-1]].calls:
                    order = labels if r % 2 == 0 else labels[::-1]
                    for label in order:
                        cpu, lat = batch(servers[label], name, n)
                        out[label].setdefault(name, []).append(cpu)
                        out[label].setdefault("lat:" + name, []).extend(lat)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--db", choices=("sqlite", "postgres"), default="postgres")
    parser.add_argument("--n", type=int, default=100, help="requests per batch")
    parser.add_argument("--rounds", type=int, default=7, help="batches per endpoint")
    parser.add_argument("--old-tree", type=Path, help="a worktree of the code to compare with")
    parser.add_argument(
        "--new-tree", type=Path, help="a worktree to measure instead of this checkout"
    )
    args = parser.parse_args()
    load0 = psutil.getloadavg()[0]
    out = measure(args.db, args.n, args.rounds, args.old_tree, args.new_tree)
    m = machine_info()
    print(
        f"{args.db}, {m['date']}, commit {m['commit']}, {m['nproc']} cores {m['cpu_model']}, "
        f"load average {load0:.2f} before / {psutil.getloadavg()[0]:.2f} after, {sys.argv}"
    )
    labels = list(out)
    idles = (IDLE, IDLE_SEARCHING)
    names = [k for k in out[labels[-1]] if not k.startswith("lat:") and k not in idles]
    headers = ["endpoint"]
    for label in labels:
        headers += [f"CPU ms, median ({label})", f"min–max ({label})", f"latency p50 ({label})"]
    rows = []
    for name in names:
        row = [name]
        for label in labels:
            cpu = [1000 * x for x in out[label][name]]
            p50 = 1000 * statistics.median(out[label]["lat:" + name])
            row += [f"{statistics.median(cpu):.2f}", f"{min(cpu):.2f}–{max(cpu):.2f}", f"{p50:.2f}"]
        rows.append(row)
    target = [TARGET_ROW]
    for label in labels:
        # The mean, batch by batch, of the five; then the median over batches.
        per_batch = [
            1000 * statistics.fmean(out[label][name][i] for name in TARGET)
            for i in range(len(out[label][TARGET[0]]))
        ]
        target += [
            f"{statistics.median(per_batch):.2f}",
            f"{min(per_batch):.2f}–{max(per_batch):.2f}",
            "",
        ]
    rows.append(target)
    for name in idles:
        idle = [name]
        for label in labels:
            per_s = [1000 * x for x in out[label][name]]
            idle += [f"{statistics.median(per_s):.1f}", f"{min(per_s):.1f}–{max(per_s):.1f}", ""]
        rows.append(idle)
    print(f"{args.rounds} batches of {args.n} requests per endpoint and server")
    print(markdown_table(headers, rows))


if __name__ == "__main__":
    main()
