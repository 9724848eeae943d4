"""A whole run: the experiments, every participant until the time is up, the arrival burst."""

from __future__ import annotations

import argparse
import asyncio
import gc
import math
import re
import shutil
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from loadtest.metrics import CancelSample, Metrics, ProcessMemory, RssSampler
from loadtest.participant import Client, Participant, Run
from loadtest.server import Server, explosive_entries, fresh_database
from loadtest.settings import ADMIN_TOKEN, BURST_CAP, DRAIN_CAP, POST_RUN_CAP


async def monitor(run: Run, admin: Client) -> None:
    """The event loop's lag (how late a 50 ms sleep wakes) and the server's job queue."""
    last_health = 0.0
    while time.monotonic() < run.deadline:
        t = time.perf_counter()
        await asyncio.sleep(0.05)
        run.metrics.loop_lag.append(time.perf_counter() - t - 0.05)
        if time.monotonic() - last_health >= 1.0:
            last_health = time.monotonic()
            r = await admin.call("GET", "/api/health")
            if r is not None:
                run.metrics.health.append(r.json())


async def create_experiment(admin: Client, config: dict[str, Any], batches: int) -> str:
    r = await admin.call("POST", "/api/admin/experiments", body=config, expect=(201,))
    if r is None:
        raise RuntimeError(f"could not create the experiment: {admin.metrics.errors[-1]}")
    experiment_id = r.json()["id"]
    r = await admin.call(
        "POST",
        "/api/admin/experiments/{id}/launch",
        f"/api/admin/experiments/{experiment_id}/launch",
        {"batches": batches},
    )
    if r is None:
        raise RuntimeError(f"could not launch the experiment: {admin.metrics.errors[-1]}")
    return experiment_id


async def server_cancel_latency(admin: Client, cancels: list[CancelSample]) -> None:
    """Fill in each cancel's server-side latency from the session's events (server clock)."""
    for session_id in sorted({c.session_id for c in cancels}):
        path = f"/api/admin/sessions/{session_id}/events"
        r = await admin.call("GET", "/api/admin/sessions/{id}/events", path)
        if r is None:
            continue
        requested: dict[str, datetime] = {}
        finished: dict[str, datetime] = {}
        for e in r.json()["events"]:
            job_id = (e.get("payload") or {}).get("job_id")
            if e["kind"] == "job_cancel_requested":
                requested[job_id] = datetime.fromisoformat(e["server_time"])
            elif e["kind"] == "job_finished":
                finished[job_id] = datetime.fromisoformat(e["server_time"])
        for c in cancels:
            if c.session_id == session_id and c.job_id in requested and c.job_id in finished:
                c.server = (finished[c.job_id] - requested[c.job_id]).total_seconds()


async def arrival_burst(base: str, metrics: Metrics, experiment_id: str, n: int) -> float:
    """n new participants arrive in the same instant, as when a study is published, and each
    goes straight through entry, consent and instructions into the task (no reading time):
    five requests each, back to back. Returns the seconds until the last one is done (or the
    cap).

    Each opens its own connection, as each browser would; the requests of one participant are
    sequential, so about n are in flight at any moment.
    """
    go = asyncio.Event()

    async def arrive(i: int) -> None:
        client = Client(base, metrics)
        try:
            await go.wait()
            body = {"PROLIFIC_PID": f"burst{i:03d}", "STUDY_ID": "burst", "SESSION_ID": f"b{i}"}
            path = f"/api/experiments/{experiment_id}/enter"
            r = await client.call("POST", "/api/experiments/{id}/enter", path, body)
            if r is None:
                return
            entry = r.json()
            metrics.entries[entry["status"]] += 1
            if entry["status"] != "session":
                metrics.error("POST /api/experiments/{id}/enter", entry["status"], entry["message"])
                return
            client.auth(entry["token"])
            for method, template, payload in (
                ("GET", "/api/session", None),
                ("POST", "/api/session/phase", {"phase": "instructions", "agree": True}),
                ("POST", "/api/session/phase", {"phase": "task"}),
                ("POST", "/api/session/heartbeat", None),
            ):
                if await client.call(method, template, body=payload) is None:
                    return
            metrics.finished += 1  # here: reached the task
        finally:
            await client.close()

    tasks = [asyncio.create_task(arrive(i)) for i in range(n)]
    await asyncio.sleep(0.2)  # every task is waiting on the event
    t0 = time.perf_counter()
    go.set()
    _, pending = await asyncio.wait(tasks, timeout=BURST_CAP)
    for task in pending:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    if pending:
        metrics.error(
            "burst", "cut off", f"{len(pending)} of {n} not in the task after {BURST_CAP:.0f} s"
        )
    return time.perf_counter() - t0


async def drive(
    server: Server, args: argparse.Namespace, sampler: RssSampler
) -> tuple[Metrics, Metrics | None, dict[str, Any]]:
    """Set up the experiments, run every participant to the deadline, collect the figures;
    then, unless disabled, the arrival burst."""
    metrics = Metrics()
    burst: Metrics | None = None
    admin = Client(server.base, metrics, ADMIN_TOKEN)
    info: dict[str, Any] = {}
    try:
        openapi = await admin.call("GET", "/openapi.json")
        paths = openapi.json().get("paths", {}) if openapi is not None else {}
        workspace = "put" in paths.get("/api/session/workspace", {})
        probes = min(args.probes, args.participants)
        regular = args.participants - probes
        proposer = "distance" if args.embeddings else "naive"
        main_id = await create_experiment(
            admin,
            {
                "name": "load test",
                "conditions": ["dp", "ds", "np"],
                "generations": 2,
                "proposer": proposer,
            },
            max(1, math.ceil(regular / 3)),
        )
        probe_id = ""
        if probes:
            probe_id = await create_experiment(
                admin,
                {
                    "name": "load test: cancel probes",
                    "conditions": ["np"],
                    "generations": 2,
                    "r": 0.0,
                    "proposer": "naive",
                    "solver_timeout": 10,
                },
                probes,
            )
        burst_id = ""
        if args.burst:
            burst_id = await create_experiment(
                admin,
                {
                    "name": "load test: arrival burst",
                    "conditions": ["dp", "ds", "np"],
                    "generations": 1,
                    "proposer": proposer,
                },
                math.ceil(args.participants / 3),
            )
        now = time.monotonic()
        run = Run(
            base=server.base,
            url=server.url,
            metrics=metrics,
            start=now,
            deadline=now + args.seconds,
            hard_deadline=now + args.seconds + DRAIN_CAP,
            workspace=workspace,
            arrival_spread=args.arrival_spread,
            probe_entries=explosive_entries() if probes else [],
        )
        info.update(workspace=workspace, probes=probes, regular=regular)
        people = [Participant(run, i, main_id) for i in range(regular)]
        people += [Participant(run, regular + i, probe_id, probe=True) for i in range(probes)]
        # The load generator is the measuring instrument: its own full collections (up to
        # 270 ms with 200 participants' clients) stalled every participant's clock at once.
        # What exists now lives for the whole run; later collections skip it (natprog.heap).
        gc.collect()
        gc.freeze()
        tasks = [asyncio.create_task(p.main()) for p in people]
        watch = asyncio.create_task(monitor(run, admin))
        done, pending = await asyncio.wait(tasks, timeout=args.seconds + DRAIN_CAP)
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)
        await asyncio.gather(watch, return_exceptions=True)
        sampler.mark()
        if pending:
            metrics.notes.append(f"{len(pending)} participants were still busy at the hard limit")
        for task in done:
            if task.exception() is not None:
                err = task.exception()
                metrics.error("participant", type(err).__name__, repr(err))
        info["modes"] = dict(Counter(p.mode for p in people))
        try:  # bounded: a server that stopped answering must not hold the run up
            await asyncio.wait_for(server_cancel_latency(admin, metrics.cancels), POST_RUN_CAP)
        except TimeoutError:
            metrics.notes.append(
                f"the server-side cancel figures are incomplete: reading the sessions' events "
                f"took over {POST_RUN_CAP:.0f} s"
            )
        failed = [e for e in metrics.errors if e[1].startswith("5") or "Timeout" in e[1]]
        if args.burst and failed:
            # The server is already failing: a burst would show nothing new, and the run must
            # stay short (each stuck request takes the server's 30 s timeouts).
            info["burst_skipped"] = f"{len(failed)} 5xx/timeouts in the steady phase"
        elif args.burst:
            burst = Metrics()
            info["burst_n"] = args.participants
            info["burst_seconds"] = await arrival_burst(
                server.base, burst, burst_id, args.participants
            )
    finally:
        gc.unfreeze()  # a second scenario in this process (load_api.py --db both) starts anew
        await admin.close()
    return metrics, burst, info


EXCEPTION_LINE = re.compile(r"^[A-Za-z_][\w.]*(Error|Exception|Timeout)\w*: ")
ACCESS_5XX = re.compile(r'"(GET|POST|PUT|DELETE) (\S+) HTTP/[\d.]+" (5\d\d)')


def server_log_problems(path: Path) -> list[str]:
    """What the server's log says went wrong: the final line of each traceback (the exception
    and its message), ERROR lines, and one line per 5xx response it sent."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        if access := ACCESS_5XX.search(line):
            out.append(f"{access[3]} response to {access[1]} {access[2]}")
        elif EXCEPTION_LINE.match(line) or (
            line.startswith("ERROR:") and "Exception in ASGI application" not in line
        ):
            out.append(line)
    return out


@dataclass
class Outcome:
    kind: str
    seconds: float
    startup: float
    metrics: Metrics
    burst: Metrics | None
    info: dict[str, Any]
    memory: dict[int, ProcessMemory]
    wall: float
    cpu: dict[str, Any]
    log_problems: list[str]


def outcome(
    kind: str,
    t0: float,
    startup: float,
    driven: tuple[Metrics, Metrics | None, dict[str, Any]],
    sampler: RssSampler,
    problems: list[str],
) -> Outcome:
    """The run's Outcome from what `drive` returned and what the sampler saw; `t0` is the
    run's start (time.perf_counter)."""
    metrics, burst, info = driven
    return Outcome(
        kind,
        time.perf_counter() - t0,
        startup,
        metrics,
        burst,
        info,
        sampler.procs,
        sampler.t1 - sampler.t0,
        sampler.cpu(),
        problems,
    )


def run_one(kind: str, args: argparse.Namespace) -> Outcome:
    """Start a server on a fresh database of `kind`, drive it, stop it, drop the database."""
    workdir = Path(tempfile.mkdtemp(prefix=f"natprog-load-{kind}-"))
    t0 = time.perf_counter()
    try:
        with fresh_database(kind, workdir) as url:
            server = Server(url, workdir, workers=args.workers, embeddings=args.embeddings)
            try:
                startup = server.start()
                print(
                    f"[{kind}] server up on {server.base} in {startup:.1f} s (pid {server.pid})",
                    flush=True,
                )
                with RssSampler(server) as sampler:
                    metrics, burst, info = asyncio.run(drive(server, args, sampler))
            finally:
                server.stop()
            problems = server_log_problems(server.log_path)
            if args.keep_logs:
                args.keep_logs.mkdir(parents=True, exist_ok=True)
                kept = args.keep_logs / f"load_api-{kind}-server.log"
                shutil.copy(server.log_path, kept)
                print(f"[{kind}] server log kept at {kept}")
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return outcome(kind, t0, startup, (metrics, burst, info), sampler, problems)


# -- reporting --------------------------------------------------------------------------------
