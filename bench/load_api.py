"""The study server under load: simulated participants over real HTTP, on SQLite and Postgres.

Why: a Prolific study fills up in minutes, so 50 people may be in a session at once, each
page polling its state every second while they run programs and searches. The issue's
targets: no errors at all, p95 under 100 ms for every endpoint that does not wait for the
planner (and none does: searches are jobs, submitted and polled), and a cancel that the
participant sees take effect within 100 ms (p99). Unit tests cannot show this: they run one
request at a time in-process; this starts the real server (`natprog serve --migrate`, its
uvicorn, its worker pool) as a subprocess on a fresh database and talks to it over loopback.

What runs, per database:

- the server, with NATPROG_WORKERS=2 and the embedding model off (NATPROG_EMBEDDINGS=0, the
  naive proposer; `--embeddings` turns it on with the distance proposer);
- an experiment with conditions dp, ds, np and ceil(n / 3) batches, so every participant gets
  a slot; participants arrive over the first few seconds, read the consent and instructions
  pages, start the task, and then until their time is up (every session lasts as long, so
  the ends are as staggered as the arrivals): poll GET /api/session about every
  second (more than the participant app, which reloads the session only after a change),
  send a heartbeat every 20 s (as the app does), save their workspace every ~8 s (when the
  server has that endpoint), open the recipe book now and then, and
  - dp: run programs — valid ones (a 3-action item, a whole goal from raw materials, a macro
    they taught), programs that fail when run (craft with empty slots, a wrong recipe) and
    ones that do not parse (an unknown item: 422, expected);
  - ds/np: submit a search for an item of their recipe book (a 3-action item whose inputs are
    raw; sometimes a harder 6–9-action one), poll it every 250 ms until it is final, and
    sometimes cancel it 0–100 ms after submitting (these searches take milliseconds, so such
    cancels mostly find the job finished or still queued);
- a few "cancel probes" among the n participants, in a second experiment (np, r = 0, so every
  book is the all-A book): their chain's library is seeded, straight into the database this
  script created, with the "explosive" library of backend/tests/libraries.py, whose searches
  run until their timeout. A probe submits such a search, cancels it 50 ms – 1 s later, and
  polls every 10 ms until it reads "cancelled": the participant's Cancel button on a search
  that is really running. The measured latency runs from sending the cancel POST to receiving
  the poll that shows "cancelled", so it includes up to one poll interval and one poll's round
  trip; the server's own figure (event job_cancel_requested → event job_finished, both stamped
  by the server) is reported next to it.

Then, unless --no-burst, an arrival burst, as when a study is published: n new participants
(a third experiment) start at the same instant and each goes straight from entry through the
consent and instructions into the task (enter, GET /api/session, two phase changes, a
heartbeat; no reading time), so about n requests are in flight at once. Its figures and errors
are reported separately from the steady phase's.

Latency is measured by the client (send → response received) per method and route template.
The client is one asyncio process on the same machine, so its figures include its own
scheduling delays: the event loop's lag is reported too. An error is any 5xx, any 4xx that the
request did not expect, any connection error or timeout. The RSS of the API process and of
each worker (psutil: the server's child processes) is sampled every 0.5 s; CPU time is
reported for them, for the Postgres backends of the run's database, for this client and for
the whole machine, which is shared with other work: without that, latencies mean little.

Run: .venv/bin/python bench/load_api.py [--db sqlite|postgres|both] [--participants 50]
     [--seconds 60]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections import Counter, defaultdict
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
import psutil

from common import (
    REPO_DIR,
    RESULTS_DIR,
    machine_info,
    markdown_table,
    met,
    ms,
    print_table,
    summary,
)
from natprog.craftlite import CRAFT, RAW, book, parse_action
from natprog.systems import Decomposition, NPLibrary, SubProblem

NATPROG = REPO_DIR / ".venv" / "bin" / "natprog"
PG_ADMIN = "host=127.0.0.1 port=5432 user=root dbname=test"
PG_URL = "postgresql+psycopg://root@127.0.0.1:5432/{name}"
ADMIN_TOKEN = "load-test-" + uuid.uuid4().hex[:12]
TARGET_P95 = 0.100
TARGET_CANCEL_P99 = 0.100
FINAL = frozenset({"solved", "failed", "timeout", "cancelled", "error"})

# Think times and intervals, in seconds: what a person and the participant app would do.
ARRIVAL_SPREAD = 5.0  # participants arrive uniformly over this much time at the start
STATE_POLL = (0.8, 1.2)
HEARTBEAT = 20.0  # as the participant app (frontend SessionApp.tsx, HEARTBEAT_MS)
WORKSPACE_SAVE = (6.0, 10.0)
THINK = (2.0, 6.0)
JOB_POLL = 0.25
CANCEL_POLL = 0.01
CANCEL_SHARE = 0.2  # regular ds/np participants cancel this share of their searches
CANCEL_DELAY = (0.0, 0.1)
PROBE_CANCEL_DELAY = (0.05, 1.0)
PROBE_GOALS = ("bread", "bed", "clock")
JOB_WAIT_CAP = 60.0  # a job not final by then counts as an error
DRAIN_CAP = 15.0  # after the time is up, at most this long for in-flight work and finishing
# Longer than the server's own 30 s database timeouts (SQLite busy timeout, pool checkout),
# so that a request stuck on them gets the server's answer rather than a client timeout.
HTTP_TIMEOUT = 40.0
POST_RUN_CAP = 10.0  # reading the events for the server-side cancel figures
BURST_CAP = 33.0  # the arrival burst: longer than the server's 30 s database timeouts


# -- the databases and the server -----------------------------------------------------------
def free_port() -> int:
    """A port that is free on loopback now (the server binds it a moment later)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def fresh_database(kind: str, workdir: Path) -> Iterator[str]:
    """A new, empty database of `kind` (the server migrates it), dropped or deleted afterwards.

    Postgres gets a uniquely named database so that two runs, or a crashed earlier run, never
    share one; it is dropped WITH (FORCE) in case a connection outlives the server.
    """
    if kind == "sqlite":
        yield f"sqlite:///{workdir / 'natprog.db'}"
        return
    import psycopg

    name = f"natprog_bench_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield PG_URL.format(name=name)
    finally:
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


class Server:
    """`natprog serve --migrate` in its own process group, its log in a file.

    Its own process group, so that Ctrl-C in this terminal reaches only this script, which
    then stops the server in order (SIGINT: uvicorn's graceful shutdown, which stops the
    worker pool) rather than everything dying at once.
    """

    def __init__(self, url: str, workdir: Path, *, workers: int, embeddings: bool) -> None:
        self.url = url
        self.workdir = workdir
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log_path = workdir / "server.log"
        self.env = {
            **os.environ,
            "DATABASE_URL": url,
            "NATPROG_ADMIN_TOKEN": ADMIN_TOKEN,
            "NATPROG_WORKERS": str(workers),
            "NATPROG_EMBEDDINGS": "1" if embeddings else "0",
            "NATPROG_PUBLIC_URL": self.base,
            "NATPROG_DATA_DIR": str(workdir / "data"),
        }
        self.proc: subprocess.Popen[bytes] | None = None
        # psutil objects, not pids: they remember the creation time, so a pid reused by
        # another process after the child exited is never signalled.
        self.seen_children: dict[int, psutil.Process] = {}
        self.db_name = None if url.startswith("sqlite") else url.rsplit("/", 1)[1]

    def start(self, timeout: float = 90.0) -> float:
        """Start and wait for /api/health to say ok; returns the seconds it took."""
        cmd = [str(NATPROG), "serve", "--migrate", "--host", "127.0.0.1", "--port", str(self.port)]
        t0 = time.monotonic()
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(
                cmd,
                cwd=self.workdir,  # ./data and anything relative stays in the temporary dir
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = t0 + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited with {self.proc.returncode}:\n{self.tail()}")
            with suppress(httpx.HTTPError):
                r = httpx.get(f"{self.base}/api/health", timeout=2.0)
                if r.status_code == 200 and r.json().get("status") == "ok":
                    return time.monotonic() - t0
            time.sleep(0.2)
        raise RuntimeError(f"the server was not healthy after {timeout:.0f} s:\n{self.tail()}")

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def children(self) -> list[psutil.Process]:
        try:
            kids = psutil.Process(self.pid).children(recursive=True)
        except psutil.Error:
            return []
        for kid in kids:
            self.seen_children.setdefault(kid.pid, kid)
        return kids

    def tail(self, lines: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no server log)"

    def stop(self) -> None:
        """SIGINT and up to 10 s for a graceful exit; then SIGKILL to its process group; then
        any worker seen during the run that is still alive, by its pid."""
        if self.proc is None:
            return
        self.children()
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                print("the server did not stop within 10 s of SIGINT: killing it", flush=True)
                with suppress(ProcessLookupError):
                    os.killpg(self.pid, signal.SIGKILL)
                self.proc.wait(5.0)
        left = [kid for kid in self.seen_children.values() if kid.is_running()]
        # The resource tracker and the workers exit on their own once the server has gone;
        # give them a moment before killing what is left.
        _, alive = psutil.wait_procs(left, timeout=3.0)
        for child in alive:
            print(f"killing leftover server child {child.pid}", flush=True)
            with suppress(psutil.Error):
                child.kill()


def explosive_entries() -> list[dict[str, Any]]:
    """The explosive NP library of backend/tests/libraries.py, as committed library rows.

    Rebuilt here rather than imported from the tests, so this script does not depend on the
    test package's layout. Under the all-A book each simple item can be made "with a spare"
    of any other, so a search for bread, bed or clock never runs out of new states and runs
    until it is cancelled or times out: the long search a Cancel button is for.
    """
    items = ["wood_plank", "string", "sand", "fire", "wood_stick", "cloth", "paper", "iron"]
    bk = book(0, 0.0)

    def base(item: str) -> list[int | SubProblem]:
        steps: list[int | SubProblem] = []
        for x in bk.recipe(item):
            if x not in RAW:
                steps.append(SubProblem(x, f"make {x}"))
            steps.append(parse_action(f"input {x}"))
        return [*steps, CRAFT]

    library = NPLibrary()
    for item in items:
        library.add(Decomposition(item, f"make {item}", tuple(base(item))))
        for spare in items:
            if spare != item:
                steps = (SubProblem(spare, f"make {spare}"), *base(item))
                library.add(Decomposition(item, f"make {item} and a {spare}", steps))
    out = []
    for i, entry in enumerate(library.entries):
        data = entry.to_json(i)
        data.pop("id", None)
        out.append(data)
    return out


def seed_library(url: str, session_id: int, entries: list[dict[str, Any]]) -> None:
    """Give a probe's chain a committed library, as if earlier generations had built it.

    Written straight into the database (the API has no way to do it, by design), the way
    backend/tests/api seed theirs.
    """
    from natprog.db import make_engine, session_factory
    from natprog.db.models import LibraryEntry, StudySession, utcnow

    engine = make_engine(url)
    try:
        with session_factory(engine)() as db:
            session = db.get(StudySession, session_id)
            assert session is not None
            for entry in entries:
                db.add(
                    LibraryEntry(
                        chain_id=session.chain_id,
                        session_id=session.id,
                        generation=0,
                        system="np",
                        status="committed",
                        entry=entry,
                        created_at=utcnow(),
                    )
                )
            db.commit()
    finally:
        engine.dispose()


# -- what is measured -----------------------------------------------------------------------
@dataclass
class ProcessMemory:
    role: str  # api | worker | other
    first: int
    peak: int
    last: int
    cpu_first: float
    cpu_last: float


class RssSampler:
    """Samples the RSS and CPU time of the API process, its children and, on Postgres, the
    backends serving its database, from a thread; and the whole machine's CPU over the run.

    A thread rather than a task, so that a busy event loop does not skip samples; psutil reads
    /proc, which takes microseconds. The machine's CPU is recorded because this 2-core machine
    is shared: latencies mean little without knowing how busy it was.
    """

    def __init__(self, server: Server, interval: float = 0.5) -> None:
        self.server = server
        self.interval = interval
        self.procs: dict[int, ProcessMemory] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="rss-sampler", daemon=True)
        self._pg: list[psutil.Process] = []
        self._scan_at = 0.0
        self.t0 = self.t1 = 0.0
        self.machine0 = self.machine1 = psutil.cpu_times()
        self.client0 = self.client1 = 0.0
        self.load0 = self.load1 = os.getloadavg()
        self.cpu_at_mark: dict[int, float] = {}
        self._lock = threading.Lock()  # sample() runs on this thread and, from mark(), on another

    def __enter__(self) -> RssSampler:
        self.t0 = time.monotonic()
        self.machine0, self.client0, self.load0 = psutil.cpu_times(), _cpu(), os.getloadavg()
        self.sample()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.sample()
        if not self.t1:
            self.mark()

    def mark(self) -> None:
        """The end of the steady phase: CPU figures are taken up to here (the arrival burst
        that follows would blur them); RSS peaks keep being sampled."""
        self.sample()
        self.t1 = time.monotonic()
        self.machine1, self.client1, self.load1 = psutil.cpu_times(), _cpu(), os.getloadavg()
        with self._lock:
            self.cpu_at_mark = {pid: m.cpu_last for pid, m in self.procs.items()}

    def cpu(self) -> dict[str, Any]:
        """Cores busy over the steady phase: the whole machine, this client, the server's."""
        wall = max(self.t1 - self.t0, 1e-9)
        a, b = self.machine0, self.machine1
        total = sum(b) - sum(a)
        idle = (b.idle - a.idle) + (getattr(b, "iowait", 0.0) - getattr(a, "iowait", 0.0))
        cores = psutil.cpu_count() or 1
        out: dict[str, Any] = {
            "machine_cores_busy": cores * (1 - idle / total) if total > 0 else math.nan,
            "cores": cores,
            "client_cores": (self.client1 - self.client0) / wall,
            "load_start": [round(x, 2) for x in self.load0],
            "load_end": [round(x, 2) for x in self.load1],
        }
        for role in ("api", "worker", "postgres"):
            used = [
                self.cpu_at_mark.get(pid, m.cpu_last) - m.cpu_first
                for pid, m in self.procs.items()
                if m.role == role
            ]
            out[f"{role}_cores"] = sum(used) / wall
        return out

    def _postgres(self) -> list[psutil.Process]:
        """The Postgres backends of this run's database (their titles name it); rescanned
        every 2 s, as the pool opens connections."""
        name = self.server.db_name
        if name is None:
            return []
        now = time.monotonic()
        if now >= self._scan_at:
            self._scan_at = now + 2.0
            found = []
            for proc in psutil.process_iter(["cmdline"]):
                with suppress(psutil.Error, TypeError):
                    if name in " ".join(proc.info["cmdline"] or ()):
                        found.append(proc)
            self._pg = found
        return self._pg

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self.sample()

    def sample(self) -> None:
        with self._lock:
            self._sample()

    def _sample(self) -> None:
        try:
            api = psutil.Process(self.server.pid)
        except psutil.Error:
            return
        postgres = {p.pid for p in self._postgres()}
        for proc in [api, *self.server.children(), *self._postgres()]:
            try:
                with proc.oneshot():
                    rss = proc.memory_info().rss
                    t = proc.cpu_times()
                    cpu = t.user + t.system
                    cmd = " ".join(proc.cmdline()) if proc.pid != api.pid else ""
            except psutil.Error:
                continue
            m = self.procs.get(proc.pid)
            if m is None:
                if proc.pid == api.pid:
                    role = "api"
                elif proc.pid in postgres:
                    role = "postgres"
                else:
                    role = _role(cmd)
                self.procs[proc.pid] = ProcessMemory(role, rss, rss, rss, cpu, cpu)
            else:
                m.peak, m.last, m.cpu_last = max(m.peak, rss), rss, cpu


def _cpu() -> float:
    t = psutil.Process().cpu_times()
    return t.user + t.system


def _role(cmdline: str) -> str:
    if "resource_tracker" in cmdline:
        return "resource tracker"
    if "spawn_main" in cmdline:
        return "worker"
    return "other"


@dataclass
class JobSample:
    who: str  # regular | probe
    kind: str  # easy | hard | long
    status: str
    client: float  # submit POST sent → final status received by a poll
    server: float | None  # the job's own elapsed (finished_at - created_at)


@dataclass
class CancelSample:
    who: str
    job_id: str
    session_id: int
    at_cancel: str  # the job's status in the cancel POST's response
    final: str
    client: float  # cancel POST sent → a poll shows the final status
    post: float  # the cancel POST's own round trip
    server: float | None = None  # job_cancel_requested → job_finished, server clock


@dataclass
class Metrics:
    latency: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    errors: list[tuple[str, str, str]] = field(default_factory=list)
    expected: Counter[tuple[str, int]] = field(default_factory=Counter)
    jobs: list[JobSample] = field(default_factory=list)
    cancels: list[CancelSample] = field(default_factory=list)
    loop_lag: list[float] = field(default_factory=list)
    health: list[dict[str, Any]] = field(default_factory=list)
    dp_runs: Counter[str] = field(default_factory=Counter)
    entries: Counter[str] = field(default_factory=Counter)
    finished: int = 0
    notes: list[str] = field(default_factory=list)
    # (seconds since the start, endpoint, latency, error?) for every request: when it happened
    timeline: list[tuple[float, str, float, bool]] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)

    def request(self, endpoint: str, started: float, ok: bool) -> None:
        latency = time.perf_counter() - started
        self.latency[endpoint].append(latency)
        self.timeline.append((started - self.t0, endpoint, latency, not ok))

    def error(self, endpoint: str, what: str, detail: str) -> None:
        self.errors.append((endpoint, what, detail[:300]))


# -- the participants -----------------------------------------------------------------------
def dp_program(recipes: dict[str, list[str]], item: str) -> list[str]:
    """The actions that make `item` from raw materials (its crafting tree, inputs first)."""
    if item in RAW:
        return []
    a, b = recipes[item]
    return [*dp_program(recipes, a), *dp_program(recipes, b), f"input {a}", f"input {b}", "craft"]


def min_actions(recipes: dict[str, list[str]], item: str) -> int:
    return len(dp_program(recipes, item))


class Client:
    """One participant's (or the experimenter's) side of the HTTP API, timing every request.

    Its own connection pool per participant, as each browser would have.
    """

    def __init__(self, base: str, metrics: Metrics, token: str | None = None) -> None:
        self.metrics = metrics
        self.http = httpx.AsyncClient(
            base_url=base,
            timeout=HTTP_TIMEOUT,
            limits=httpx.Limits(max_connections=8, max_keepalive_connections=8),
        )
        self.headers: dict[str, str] = {}
        if token:
            self.auth(token)

    def auth(self, token: str) -> None:
        self.headers = {"Authorization": f"Bearer {token}"}

    async def call(
        self,
        method: str,
        template: str,
        path: str | None = None,
        body: Any = None,
        *,
        expect: Sequence[int] = (200,),
        allowed: Sequence[int] = (),
    ) -> httpx.Response | None:
        """Send one request; record its latency under "METHOD template" and any error.

        `allowed` are 4xx answers the request was meant to provoke (an invalid program): they
        are counted, not errors. Returns None when there was no usable answer.
        """
        endpoint = f"{method} {template}"
        t0 = time.perf_counter()
        try:
            r = await self.http.request(method, path or template, json=body, headers=self.headers)
        except httpx.HTTPError as err:
            self.metrics.request(endpoint, t0, ok=False)
            self.metrics.error(endpoint, type(err).__name__, str(err))
            return None
        good = r.status_code in expect or r.status_code in allowed
        self.metrics.request(endpoint, t0, ok=good)
        if r.status_code in expect:
            return r
        if r.status_code in allowed:
            self.metrics.expected[endpoint, r.status_code] += 1
            return r
        self.metrics.error(endpoint, str(r.status_code), r.text)
        return None

    async def close(self) -> None:
        await self.http.aclose()


@dataclass
class Run:
    """What every participant of one run shares."""

    base: str
    url: str
    metrics: Metrics
    start: float  # monotonic: when the participants start arriving
    deadline: float  # monotonic: the last participant's time is up
    hard_deadline: float  # monotonic: every loop stops by this
    workspace: bool  # the server has PUT /api/session/workspace
    probe_entries: list[dict[str, Any]]


class Participant:
    """A simulated participant: entry, consent, instructions, the task, the questionnaire."""

    def __init__(self, run: Run, index: int, experiment_id: str, *, probe: bool = False) -> None:
        self.run = run
        self.m = run.metrics
        self.index = index
        self.experiment_id = experiment_id
        self.probe = probe
        self.pid = f"{'probe' if probe else 'load'}{index:03d}"
        self.rng = random.Random(f"load_api/{index}")
        self.client = Client(run.base, run.metrics)
        self.session_id = 0
        self.mode = ""
        self.recipes: dict[str, list[str]] = {}
        self.goals: list[str] = []
        self.workspace_rev = 0
        self.macros: list[str] = []
        # Arrivals are spread over ARRIVAL_SPREAD seconds and every session lasts as long, so
        # the ends are spread too: 50 questionnaires submitted in the same instant would be a
        # burst that a real study (each session with its own timer) does not see.
        self.arrival = self.rng.uniform(0.0, ARRIVAL_SPREAD)
        self.end = run.deadline - ARRIVAL_SPREAD + self.arrival

    # -- helpers ----------------------------------------------------------------------------
    def time_left(self) -> float:
        return self.end - time.monotonic()

    async def think(self, lo: float, hi: float) -> None:
        """A pause, cut short at the deadline so that the run ends on time."""
        await asyncio.sleep(max(0.0, min(self.rng.uniform(lo, hi), self.time_left())))

    async def call(
        self, method: str, template: str, path: str | None = None, body: Any = None, **kw: Any
    ) -> httpx.Response | None:
        return await self.client.call(method, template, path, body, **kw)

    # -- the session ------------------------------------------------------------------------
    async def main(self) -> None:
        try:
            if not await self.enter():
                return
            await self.call("GET", "/api/session")
            await self.think(1.0, 3.0)  # reads the consent page
            body = {"phase": "instructions", "agree": True}
            if await self.call("POST", "/api/session/phase", body=body) is None:
                return
            await self.ui_event("open_tutorial")
            await self.think(2.0, 5.0)  # reads the instructions
            r = await self.call("POST", "/api/session/phase", body={"phase": "task"})
            if r is None:
                return
            state = r.json()
            self.recipes = state["recipe_book"]
            self.goals = [g["item"] for g in state["goals"]]
            self.workspace_rev = state.get("workspace_rev") or 0
            background = [
                asyncio.create_task(self.poll_state()),
                asyncio.create_task(self.heartbeats()),
            ]
            if self.run.workspace:
                background.append(asyncio.create_task(self.save_workspace()))
            try:
                if self.probe:
                    await self.probe_loop()
                elif self.mode == "dp":
                    await self.dp_loop()
                else:
                    await self.search_loop()
            finally:
                for task in background:
                    task.cancel()
                await asyncio.gather(*background, return_exceptions=True)
            await self.finish()
        finally:
            await self.client.close()

    async def enter(self) -> bool:
        await asyncio.sleep(max(0.0, self.run.start + self.arrival - time.monotonic()))
        await self.call(
            "GET", "/api/experiments/{id}/public", f"/api/experiments/{self.experiment_id}/public"
        )
        body = {"PROLIFIC_PID": self.pid, "STUDY_ID": "loadtest", "SESSION_ID": f"s-{self.pid}"}
        path = f"/api/experiments/{self.experiment_id}/enter"
        r = await self.call("POST", "/api/experiments/{id}/enter", path, body)
        if r is None:
            return False
        entry = r.json()
        self.m.entries[entry["status"]] += 1
        if entry["status"] != "session":
            self.m.error("POST /api/experiments/{id}/enter", entry["status"], entry["message"])
            return False
        self.client.auth(entry["token"])
        self.session_id = int(entry["session_id"])
        if self.probe:
            self.mode = "np"
            await asyncio.to_thread(
                seed_library, self.run.url, self.session_id, self.run.probe_entries
            )
            return True
        view = await self.call("GET", "/api/session")
        if view is None:
            return False
        self.mode = view.json()["mode"]
        return True

    async def finish(self) -> None:
        """The questionnaire and the completion code, as a participant whose time is up."""
        r = await self.call("POST", "/api/session/phase", body={"phase": "questionnaire"})
        if r is None:
            return
        await asyncio.sleep(self.rng.uniform(0.0, 1.0))
        answers = {"difficulty": self.rng.randint(1, 7), "strategy": "load test"}
        r = await self.call("POST", "/api/session/finish", body={"answers": answers})
        if r is not None and r.json().get("phase") == "done":
            self.m.finished += 1

    # -- what the page does in the background -----------------------------------------------
    async def poll_state(self) -> None:
        while self.time_left() > 0:
            await asyncio.sleep(self.rng.uniform(*STATE_POLL))
            await self.call("GET", "/api/session")

    async def heartbeats(self) -> None:
        await asyncio.sleep(self.rng.uniform(0.0, HEARTBEAT))
        while self.time_left() > 0:
            await self.call("POST", "/api/session/heartbeat")
            await asyncio.sleep(HEARTBEAT)

    async def save_workspace(self) -> None:
        while self.time_left() > 0:
            await asyncio.sleep(self.rng.uniform(*WORKSPACE_SAVE))
            blocks = [{"type": "action", "id": f"b{i}"} for i in range(self.rng.randint(1, 30))]
            body = {"workspace": {"blocks": blocks}, "base_rev": self.workspace_rev}
            r = await self.call("PUT", "/api/session/workspace", body=body)
            if r is not None:
                self.workspace_rev = int(r.json()["workspace_rev"])

    async def ui_event(self, kind: str) -> None:
        await self.call("POST", "/api/session/events", body={"kind": kind, "payload": {}})

    # -- direct programming -----------------------------------------------------------------
    def easy_items(self) -> list[str]:
        return [i for i, (a, b) in self.recipes.items() if a in RAW and b in RAW]

    def no_recipe_pair(self) -> tuple[str, str] | None:
        """Two raw materials that no recipe of this book takes: crafting them must fail."""
        used = {tuple(sorted(ab)) for ab in self.recipes.values()}
        free = [
            (a, b) for i, a in enumerate(RAW) for b in RAW[i:] if tuple(sorted((a, b))) not in used
        ]
        return self.rng.choice(free) if free else None

    async def dp_loop(self) -> None:
        easy = self.easy_items()
        while self.time_left() > 0:
            await self.think(*THINK)
            if self.time_left() <= 0:
                break
            roll = self.rng.random()
            item = self.rng.choice(easy)
            if roll < 0.35:
                await self.dp_run("valid", dp_program(self.recipes, item))
            elif roll < 0.50:
                await self.dp_run(
                    "valid (whole goal)", dp_program(self.recipes, self.rng.choice(self.goals))
                )
            elif roll < 0.60:
                await self.dp_run("fails when run", ["craft"])
            elif roll < 0.70 and (pair := self.no_recipe_pair()):
                program = [f"input {pair[0]}", f"input {pair[1]}", "craft"]
                await self.dp_run("fails when run", program)
            elif roll < 0.78:
                await self.dp_run("does not parse", ["input dragon", "craft"], invalid=True)
            elif roll < 0.88 or not self.macros:
                name = f"make {item} {len(self.macros)}"
                path, body = (
                    "/api/session/dp/teach",
                    {"name": name, "program": dp_program(self.recipes, item)},
                )
                if await self.call("POST", path, body=body) is not None:
                    self.macros.append(name)
            elif roll < 0.95:
                await self.dp_run("valid (macro)", [self.rng.choice(self.macros)])
            else:
                await self.ui_event("open_recipe_book")

    async def dp_run(self, kind: str, program: list[str], *, invalid: bool = False) -> None:
        r = await self.call(
            "POST",
            "/api/session/dp/run",
            body={"program": program},
            allowed=(422,) if invalid else (),
        )
        if r is None:
            return
        if r.status_code == 422:
            self.m.dp_runs["does not parse (422, expected)"] += 1
            return
        ok = bool(r.json()["ok"])
        self.m.dp_runs[f"{kind}: {'ok' if ok else 'failed'}"] += 1
        if ok != kind.startswith("valid"):
            self.m.error(
                "POST /api/session/dp/run",
                "unexpected outcome",
                f"{kind} program {program} gave ok={ok}: {r.text[:200]}",
            )

    # -- search problems --------------------------------------------------------------------
    def hint(self, item: str) -> str:
        a, b = self.recipes[item]
        return f"craft {item} with {a} and {b}"

    async def search_loop(self) -> None:
        easy = self.easy_items()
        harder = [i for i in self.recipes if 6 <= min_actions(self.recipes, i) <= 9]
        while self.time_left() > 0:
            await self.think(*THINK)
            if self.time_left() <= 0:
                break
            if self.rng.random() < 0.1:
                await self.ui_event("open_recipe_book")
            hard = bool(harder) and self.rng.random() < 0.3
            item = self.rng.choice(harder if hard else easy)
            cancel = self.rng.random() < CANCEL_SHARE
            await self.search(
                "hard" if hard else "easy", item, self.hint(item), cancel=cancel, delay=CANCEL_DELAY
            )

    async def probe_loop(self) -> None:
        while self.time_left() > 0:
            item = self.rng.choice(PROBE_GOALS)
            await self.search("long", item, f"make {item}", cancel=True, delay=PROBE_CANCEL_DELAY)
            await self.think(1.0, 3.0)

    async def search(
        self, kind: str, goal: str, hint: str, *, cancel: bool, delay: tuple[float, float]
    ) -> None:
        t0 = time.perf_counter()
        r = await self.call(
            "POST", "/api/session/jobs", body={"goal": goal, "hint": hint}, expect=(202,)
        )
        if r is None:
            return
        job_id = r.json()["id"]
        path = f"/api/session/jobs/{job_id}"
        who = "probe" if self.probe else "regular"
        if cancel:
            await asyncio.sleep(self.rng.uniform(*delay))
            t1 = time.perf_counter()
            c = await self.call("POST", "/api/session/jobs/{id}/cancel", f"{path}/cancel")
            post = time.perf_counter() - t1
            if c is None:
                return
            at_cancel = c.json()["status"]
            job = c.json() if at_cancel in FINAL else await self.wait(path, CANCEL_POLL)
            if job is None:
                return
            client = time.perf_counter() - t1
            self.m.cancels.append(
                CancelSample(who, job_id, self.session_id, at_cancel, job["status"], client, post)
            )
        else:
            job = await self.wait(path, JOB_POLL)
            if job is None:
                return
        self.m.jobs.append(
            JobSample(who, kind, job["status"], time.perf_counter() - t0, job.get("elapsed"))
        )
        if job["status"] == "error":
            self.m.error("GET /api/session/jobs/{id}", "job error", str(job.get("error")))

    async def wait(self, path: str, interval: float) -> dict[str, Any] | None:
        """Poll a job until it is final; None (and an error) if it is not within the cap."""
        cap = min(time.monotonic() + JOB_WAIT_CAP, self.run.hard_deadline)
        while time.monotonic() < cap:
            r = await self.call("GET", "/api/session/jobs/{id}", path)
            if r is not None and r.json()["status"] in FINAL:
                return r.json()
            await asyncio.sleep(interval)
        self.m.error("GET /api/session/jobs/{id}", "not final", f"{path} not final in time")
        return None


# -- one run ----------------------------------------------------------------------------------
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
            probe_entries=explosive_entries() if probes else [],
        )
        info.update(workspace=workspace, probes=probes, regular=regular)
        people = [Participant(run, i, main_id) for i in range(regular)]
        people += [Participant(run, regular + i, probe_id, probe=True) for i in range(probes)]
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
    wall = sampler.t1 - sampler.t0
    return Outcome(
        kind,
        time.perf_counter() - t0,
        startup,
        metrics,
        burst,
        info,
        sampler.procs,
        wall,
        sampler.cpu(),
        problems,
    )


# -- reporting --------------------------------------------------------------------------------
LOAD_ENDPOINT = re.compile(r"^(GET|POST|PUT) /api/(session|experiments)")
ENDPOINT_HEAD = ("endpoint", "n", "p50", "p95", "p99", "max", "errors", "expected 4xx", "p95 met?")
JOB_HEAD = ("who / search", "final", "n", "p50", "p95", "max", "server p50", "server p95")
CANCEL_HEAD = ("who", "at cancel", "final", "n", "p50", "p95", "p99", "max", "after POST p99")
CANCEL_HEAD += ("server p50", "server p99", "server max")
MEMORY_HEAD = ("process", "pid", "RSS at start", "RSS peak", "RSS at end", "CPU (cores)")


def mib(n: int) -> str:
    return f"{n / 2**20:.0f} MiB"


def is_load_endpoint(endpoint: str) -> bool:
    """The participant API, which the targets are about (not admin set-up or monitoring)."""
    return LOAD_ENDPOINT.match(endpoint) is not None


def endpoint_rows(m: Metrics) -> list[tuple[object, ...]]:
    """Per endpoint: latency figures, errors, expected 4xx, and the p95 target (participant
    endpoints only)."""
    errors = Counter(e[0] for e in m.errors)
    expected: Counter[str] = Counter()
    for (endpoint, _status), n in m.expected.items():
        expected[endpoint] += n
    rows: list[tuple[object, ...]] = []
    for endpoint in sorted(m.latency, key=lambda e: (not is_load_endpoint(e), e.split()[1], e)):
        values = m.latency[endpoint]
        load = is_load_endpoint(endpoint)
        name = endpoint if load else f"{endpoint} (set-up/monitor)"
        ok = met(summary(values)["p95"] < TARGET_P95) if load else "n/a"
        latency = figures(values, "p50", "p95", "p99", "max")
        counts = (errors.get(endpoint, 0), expected.get(endpoint, 0))
        rows.append((name, len(values), *latency, *counts, ok))
    return rows


def job_rows(m: Metrics) -> list[tuple[object, ...]]:
    """Per (who, kind of search, final status): turnaround as the client saw it and as the
    server recorded it."""
    groups: dict[tuple[str, str, str], list[JobSample]] = defaultdict(list)
    for j in m.jobs:
        groups[j.who, j.kind, j.status].append(j)
    rows: list[tuple[object, ...]] = []
    for (who, kind, status), js in sorted(groups.items()):
        client = figures([j.client for j in js], "p50", "p95", "max")
        server = figures([j.server for j in js if j.server is not None], "p50", "p95")
        rows.append((f"{who} / {kind}", status, len(js), *client, *server))
    return rows


def figures(values: Sequence[float], *keys: str) -> list[str]:
    """Chosen figures of summary(values), in milliseconds."""
    stats = summary(values)
    return [ms(stats[k]) for k in keys]


def cancel_rows(m: Metrics) -> list[tuple[object, ...]]:
    """Per (who, status when the cancel arrived, final status): the client's latency, its
    part after the cancel POST had returned, and the server's (events) latency."""
    groups: dict[tuple[str, str, str], list[CancelSample]] = defaultdict(list)
    for c in m.cancels:
        groups[c.who, c.at_cancel, c.final].append(c)
    rows: list[tuple[object, ...]] = []
    for (who, at, final), cs in sorted(groups.items()):
        client = figures([c.client for c in cs], "p50", "p95", "p99", "max")
        after = figures([c.client - c.post for c in cs], "p99")
        server = figures([c.server for c in cs if c.server is not None], "p50", "p99", "max")
        rows.append((who, at, final, len(cs), *client, *after, *server))
    return rows


def memory_rows(o: Outcome) -> list[tuple[object, ...]]:
    """One row per server process; Postgres backends summed into one row (their RSS counts
    shared buffers, so it is not reported)."""
    rows: list[tuple[object, ...]] = []
    wall = max(o.wall, 1e-9)
    order = {"api": 0, "worker": 1, "resource tracker": 2}
    backends = [m for m in o.memory.values() if m.role == "postgres"]
    for pid, m in sorted(o.memory.items(), key=lambda kv: (order.get(kv[1].role, 3), kv[0])):
        if m.role != "postgres":
            cpu = f"{(m.cpu_last - m.cpu_first) / wall:.2f}"
            rows.append((m.role, pid, mib(m.first), mib(m.peak), mib(m.last), cpu))
    if backends:
        rows.append(
            (
                f"Postgres backends ({len(backends)})",
                "–",
                "–",
                "–",
                "–",
                f"{o.cpu['postgres_cores']:.2f}",
            )
        )
    return rows


def counted_cancels(m: Metrics) -> list[CancelSample]:
    """Cancels of jobs still queued or running when the cancel arrived that ended cancelled:
    the ones a cancel latency is about (a job that finished first has none)."""
    return [c for c in m.cancels if c.at_cancel not in FINAL and c.final == "cancelled"]


def worst_p95(m: Metrics) -> tuple[str, float]:
    load = {e: summary(v)["p95"] for e, v in m.latency.items() if is_load_endpoint(e)}
    if not load:
        return "", math.nan
    worst = max(load, key=lambda e: load[e])
    return worst, load[worst]


def targets(o: Outcome) -> list[tuple[str, str, str, str]]:
    m = o.metrics
    worst, p95 = worst_p95(m)
    within = sum(
        1 for e, v in m.latency.items() if is_load_endpoint(e) and summary(v)["p95"] < TARGET_P95
    )
    total = sum(1 for e in m.latency if is_load_endpoint(e))
    counted = counted_cancels(m)
    client = summary([c.client for c in counted])
    server = summary([c.server for c in counted if c.server is not None])
    rows = [
        (
            "errors: 5xx, unexpected 4xx, connection errors",
            str(len(m.errors)),
            "0",
            met(not m.errors),
        ),
        (
            "participant endpoints with p95 < 100 ms; worst p95",
            f"{within} of {total}; {ms(p95)} ({worst})",
            "all < 100 ms",
            met(p95 < TARGET_P95) if worst else met(None),
        ),
        (
            "cancel of a queued/running search, seen by a 10 ms poll: p99",
            f"{ms(client['p99'])} (n = {client['n']})",
            "< 100 ms",
            met(client["p99"] < TARGET_CANCEL_P99) if counted else met(None),
        ),
        (
            "the same cancels on the server's clock (events): p99",
            ms(server["p99"]),
            "< 100 ms",
            met(server["p99"] < TARGET_CANCEL_P99) if server["n"] else met(None),
        ),
    ]
    if o.burst is not None:
        b = o.burst
        bw, bp95 = worst_p95(b)
        rows += [
            (
                f"arrival burst ({o.info.get('burst_n')} at once): errors",
                str(len(b.errors)),
                "0",
                met(not b.errors),
            ),
            (
                "arrival burst: worst p95",
                f"{ms(bp95)} ({bw})",
                "< 100 ms",
                met(bp95 < TARGET_P95) if bw else met(None),
            ),
        ]
    return rows


def error_lines(m: Metrics) -> list[str]:
    """Errors grouped by endpoint and kind, with the first example of each."""
    seen: dict[tuple[str, str], list[str]] = defaultdict(list)
    for endpoint, what, detail in m.errors:
        seen[endpoint, what].append(detail)
    return [
        f"- `{endpoint}` {what} × {len(details)}: `{details[0][:160]}`"
        for (endpoint, what), details in sorted(seen.items())
    ]


def section(o: Outcome, args: argparse.Namespace, *, echo: bool) -> str:
    """One database's figures: targets, endpoints, jobs, cancels, memory, burst, errors."""
    m = o.metrics
    title = "SQLite (file, WAL)" if o.kind == "sqlite" else "Postgres (127.0.0.1:5432)"
    lag = summary(m.loop_lag)
    queued = max((h["jobs"]["queued"] or 0 for h in m.health), default=0)
    running = max((h["jobs"]["running"] or 0 for h in m.health), default=0)
    load_requests = sum(len(v) for e, v in m.latency.items() if is_load_endpoint(e))
    c = o.cpu
    parts = [
        f"### {title}",
        "",
        f"{o.info.get('regular', 0)} participants ({_modes(o.info)}) and "
        f"{o.info.get('probes', 0)} cancel probes for {args.seconds:.0f} s: {load_requests} "
        f"participant requests ({load_requests / max(o.wall, 1e-9):.0f}/s), "
        f"{m.finished} sessions finished with a completion code; entries {dict(m.entries)}. "
        f"Workspace saves {'on' if o.info.get('workspace') else 'off (no such endpoint)'}. "
        f"Server ready {o.startup:.1f} s after start (migrations included). Job queue seen by "
        f"/api/health (1 s samples): at most {queued} queued, {running} running.",
        "",
        f"CPU over the steady phase ({o.wall:.0f} s; {c['cores']} cores): the machine "
        f"{c['machine_cores_busy']:.2f} cores busy, of which the API process "
        f"{c['api_cores']:.2f}, the workers {c['worker_cores']:.2f}"
        + (f", Postgres backends {c['postgres_cores']:.2f}" if o.kind == "postgres" else "")
        + f", this client {c['client_cores']:.2f} (the rest: other users of the machine); "
        f"load average {c['load_start'][0]} at the start, {c['load_end'][0]} at the end. "
        f"Client event-loop lag: p50 {ms(lag['p50'])}, p95 {ms(lag['p95'])}, max "
        f"{ms(lag['max'])}.",
        "",
        markdown_table(("figure", "measured", "target", "met?"), targets(o)),
    ]
    tables: list[tuple[str, Sequence[str], list[tuple[object, ...]]]] = [
        (
            "Latency per endpoint, steady phase (client: send → response)",
            ENDPOINT_HEAD,
            endpoint_rows(m),
        ),
        (
            "Search turnaround (client: submit POST sent → final status read by a poll; server: "
            "the job's elapsed)",
            JOB_HEAD,
            job_rows(m),
        ),
        (
            "Cancels (client: cancel POST sent → a poll, every 10 ms, reads the final status; "
            "server: job_cancel_requested → job_finished events)",
            CANCEL_HEAD,
            cancel_rows(m),
        ),
        (
            "Memory and CPU of the server's processes (CPU over the steady phase)",
            MEMORY_HEAD,
            memory_rows(o),
        ),
    ]
    if o.burst is not None:
        tables.append(
            (
                f"Arrival burst: {o.info.get('burst_n')} new participants at once, each entry → "
                f"session → instructions → task → heartbeat "
                f"({o.info.get('burst_seconds', 0):.1f} s until the last was done)",
                ENDPOINT_HEAD,
                endpoint_rows(o.burst),
            )
        )
    for name, head, rows in tables:
        if echo:
            print_table(f"[{o.kind}] {name}", head, rows)
        parts += ["", f"**{name}**", "", markdown_table(head, rows)]
    if m.dp_runs:
        parts += ["", "DP runs: " + ", ".join(f"{k} {v}" for k, v in sorted(m.dp_runs.items()))]
    for label, metrics in (("steady phase", m), ("arrival burst", o.burst)):
        if metrics is not None and metrics.errors:
            parts += ["", f"Errors, {label} ({len(metrics.errors)}), by endpoint and kind:", ""]
            parts += error_lines(metrics)
    if o.log_problems:
        counts = Counter(_participant_path(line)[:150] for line in o.log_problems)
        parts += ["", "Server log (the whole run), problems by kind:", ""]
        parts += [f"- {n} × `{line}`" for line, n in counts.most_common(10)]
    else:
        parts += ["", "Server log: no tracebacks, ERROR lines or 5xx responses."]
    if o.info.get("burst_skipped"):
        parts += ["", f"Arrival burst skipped: {o.info['burst_skipped']}."]
    parts += [f"\n{note}" for note in m.notes]
    if echo:
        for row in targets(o):
            print(f"[{o.kind}] {row[0]}: {row[1]} (target {row[2]}; met: {row[3].strip('*')})")
        for label, metrics in (("steady", m), ("burst", o.burst)):
            if metrics is not None and metrics.errors:
                print(f"[{o.kind}] {label} errors:\n" + "\n".join(error_lines(metrics)))
    return "\n".join(parts)


def _participant_path(line: str) -> str:
    """A 5xx line with the ids in its path replaced by {id}, so that lines group by route."""
    return re.sub(r"/(experiments|jobs|sessions|slots)/[^/\s]+", r"/\1/{id}", line)


def _modes(info: dict[str, Any]) -> str:
    modes = dict(info.get("modes") or {})
    return ", ".join(f"{n} {mode or '?'}" for mode, n in sorted(modes.items()))


def write_results(outcomes: list[Outcome], args: argparse.Namespace, seconds: float) -> Path:
    """bench/results/load_api.md: what was run where and when, then each database's section."""
    m = machine_info()
    command = " ".join([".venv/bin/python bench/load_api.py", *sys.argv[1:]])
    code = f"commit {m['commit']}"
    if m["backend_uncommitted_changes"]:
        code += ", with uncommitted changes under backend/ (the working tree was measured)"
    facts = [
        ("command", f"`{command}` (from the repository root)"),
        ("date", m["date"]),
        ("machine", f"{m['nproc']} cores (nproc), {m['cpu_model']}, {m['memory_gib']} GiB"),
        ("Python", f"{m['python']} ({m['platform']})"),
        ("code", code),
        (
            "server",
            f"`natprog serve --migrate`, NATPROG_WORKERS={args.workers}, "
            f"NATPROG_EMBEDDINGS={int(args.embeddings)}; ran {seconds:.0f} s in all",
        ),
    ]
    why = (__doc__ or "").split("\n\nRun:")[0].split("\n", 1)[1].strip()
    head = [
        f"## 7. Study server under load: {args.participants} participants over HTTP",
        "",
        markdown_table(("", ""), facts),
        "",
        why,
    ]
    body = "\n\n".join(section(o, args, echo=False) for o in outcomes)
    RESULTS_DIR.mkdir(exist_ok=True)
    path = RESULTS_DIR / "load_api.md"
    path.write_text("\n".join(head) + "\n\n" + body + "\n")
    return path


def write_json(outcomes: list[Outcome], path: Path) -> None:
    def raw(m: Metrics | None) -> dict[str, Any] | None:
        if m is None:
            return None
        return {
            "latency": m.latency,
            "timeline": m.timeline,
            "errors": m.errors,
            "jobs": [j.__dict__ for j in m.jobs],
            "cancels": [c.__dict__ for c in m.cancels],
            "loop_lag": m.loop_lag,
        }

    data = {
        o.kind: {
            "steady": raw(o.metrics),
            "burst": raw(o.burst),
            "memory": {pid: m.__dict__ for pid, m in o.memory.items()},
            "cpu": o.cpu,
            "info": o.info,
            "log_problems": o.log_problems[:200],
        }
        for o in outcomes
    }
    path.write_text(json.dumps(data, indent=1, default=str) + "\n")


def _interrupt(_signum: int, _frame: object) -> None:
    """SIGTERM behaves as Ctrl-C (asyncio's handler cancels the run; outside it, a
    KeyboardInterrupt), so it unwinds through the `finally`s that stop the server."""
    signal.raise_signal(signal.SIGINT)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--db", choices=("sqlite", "postgres", "both"), default="both")
    parser.add_argument("--participants", type=int, default=50)
    parser.add_argument(
        "--seconds",
        type=float,
        default=60.0,
        help="how long participants interact (each run also needs ~10–40 s "
        "for start-up, finishing and shutdown)",
    )
    parser.add_argument(
        "--probes", type=int, default=4, help="how many of the participants are cancel probes"
    )
    parser.add_argument("--workers", type=int, default=2, help="NATPROG_WORKERS")
    parser.add_argument(
        "--embeddings",
        action="store_true",
        help="NATPROG_EMBEDDINGS=1 and the distance proposer (loads the model)",
    )
    parser.add_argument(
        "--burst",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="after the steady phase, n new participants arriving at once",
    )
    parser.add_argument("--no-write", action="store_true", help="do not write the results file")
    parser.add_argument("--json", type=Path, help="also write the raw figures to this file")
    parser.add_argument(
        "--keep-logs", type=Path, metavar="DIR", help="copy each server's log into DIR"
    )
    args = parser.parse_args()
    if not 1 <= args.participants <= 500 or not 1 <= args.seconds <= 600:
        parser.error("--participants must be within 1–500 and --seconds within 1–600")
    if not NATPROG.exists():
        parser.error(f"{NATPROG} not found: run `make` (or install the backend) first")
    signal.signal(signal.SIGTERM, _interrupt)
    # Ctrl-C must reach the clean-up even when started in the background of a script, where
    # SIGINT is inherited as ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    kinds = ["sqlite", "postgres"] if args.db == "both" else [args.db]
    t0 = time.perf_counter()
    outcomes = []
    try:
        for kind in kinds:
            outcome = run_one(kind, args)
            print(f"[{kind}] done in {outcome.seconds:.0f} s", flush=True)
            section(outcome, args, echo=True)
            outcomes.append(outcome)
    except KeyboardInterrupt:
        print("interrupted: the server was stopped and its database removed", file=sys.stderr)
        raise SystemExit(130) from None
    if args.json:
        write_json(outcomes, args.json)
    if not args.no_write:
        print(f"wrote {write_results(outcomes, args, time.perf_counter() - t0)}")


if __name__ == "__main__":
    main()
