"""Fault injection against a real `natprog serve` process, on SQLite and Postgres.

- The server is killed with SIGKILL in the middle of a session, while the participant's
  page is sending events, and started again on the same database: the participant comes
  back to the same state, workspace, library and end time, and every event the server
  acknowledged before it died is in the database.
- A worker of the local pool is killed with SIGKILL in the middle of a search: the search
  is reported failed, and a new one is accepted and runs, all within 10 s.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from datetime import datetime

import httpx
import pytest

from tests.api.conftest import launch_experiment
from tests.api.test_participant import dp_program, seed_library
from tests.dbs import backends, fresh_database
from tests.libraries import explosive_library
from tests.live_server import ADMIN_TOKEN, LiveServer

ADMIN = {"Authorization": f"Bearer {ADMIN_TOKEN}"}


@pytest.fixture(params=backends())
def live(request, tmp_path) -> Iterator[LiveServer]:
    database = fresh_database(request.param, tmp_path)
    server = LiveServer(next(database), tmp_path)
    try:
        server.start()
        yield server
    finally:
        server.stop()
        database.close()  # drops the Postgres database


def _experiment(server: LiveServer, **config) -> str:
    body = {"name": "faults", "generations": 2, "proposer": "naive", **config}
    with httpx.Client(base_url=server.base) as client:
        return launch_experiment(client, body, batches=1, admin=ADMIN)


class Browser:
    """One participant's page: enters from the Prolific link and talks with its token."""

    def __init__(self, server: LiveServer, experiment_id: str, pid: str) -> None:
        self.server, self.experiment_id, self.pid = server, experiment_id, pid
        self.token = self.enter()["token"]

    def enter(self) -> dict:
        r = httpx.post(
            f"{self.server.base}/api/experiments/{self.experiment_id}/enter",
            json={"PROLIFIC_PID": self.pid, "STUDY_ID": "st", "SESSION_ID": f"s-{self.pid}"},
        )
        assert r.status_code == 200 and r.json()["status"] == "session", r.text
        return r.json()

    def call(self, method: str, path: str, json=None, timeout: float = 10) -> httpx.Response:
        return httpx.request(
            method,
            f"{self.server.base}{path}",
            json=json,
            headers={"Authorization": f"Bearer {self.token}"},
            timeout=timeout,
        )

    def ok(self, method: str, path: str, json=None) -> dict:
        r = self.call(method, path, json)
        assert r.status_code in (200, 202), r.text
        return r.json()

    def start_task(self) -> dict:
        self.ok("POST", "/api/session/phase", {"phase": "instructions", "agree": True})
        return self.ok("POST", "/api/session/phase", {"phase": "task"})


def _acknowledged_events(p: Browser, stop: threading.Event, acked: list[int]) -> None:
    """Send UI events back to back until the server dies or `stop`; keep the acknowledged."""
    seq = 0
    while not stop.is_set():
        seq += 1
        try:
            r = p.call(
                "POST",
                "/api/session/events",
                {"kind": "page_visible", "payload": {"seq": seq}},
                timeout=3,
            )
        except httpx.HTTPError:
            return  # the server is gone: what was not acknowledged may be lost
        if r.status_code == 200:
            acked.append(seq)


def test_a_killed_server_restarts_with_everything_it_acknowledged(live: LiveServer) -> None:
    p = Browser(live, _experiment(live, conditions=["dp"]), "k1")
    state = p.start_task()
    goal = state["goals"][0]["item"]
    program = dp_program(state["recipe_book"], goal)
    assert p.ok("POST", "/api/session/dp/teach", {"name": "make it", "program": program})
    assert p.ok("POST", "/api/session/dp/run", {"program": ["make it"]})["built"] == [goal]
    p.ok("PUT", "/api/session/workspace", {"workspace": {"blocks": ["make it"]}, "base_rev": 0})
    acked: list[int] = []
    stop = threading.Event()
    sender = threading.Thread(target=_acknowledged_events, args=(p, stop, acked))
    sender.start()
    time.sleep(0.5)
    before = p.ok("GET", "/api/session")
    while len(acked) < 5:
        time.sleep(0.05)
    live.kill()  # mid-traffic: the sender's next request dies with the server
    stop.set()
    sender.join(10)
    assert acked, "no event was acknowledged before the kill"

    live.start()
    again = p.enter()  # the page is reloaded from the same Prolific link
    assert again["token"] == p.token and again["resumed"] is True
    after = p.ok("GET", "/api/session")
    for key in ("phase", "inventory", "score", "submissions", "workspace", "workspace_rev"):
        assert after[key] == before[key], key
    assert [e["name"] for e in after["library"]] == ["make it"]
    assert after["task_ends_at"] == before["task_ends_at"]  # the remaining time ran on
    ends = datetime.fromisoformat(after["task_ends_at"])
    assert abs(after["seconds_left"] - (ends - datetime.now(ends.tzinfo)).total_seconds()) < 2
    events = httpx.get(
        f"{live.base}/api/admin/sessions/{again['session_id']}/events", headers=ADMIN
    ).json()["events"]
    stored = {e["payload"].get("seq") for e in events if e["kind"] == "ui_page_visible"}
    missing = [s for s in acked if s not in stored]
    assert not missing, f"{len(missing)} acknowledged events lost: {missing[:10]}"
    # and the session goes on
    assert p.ok("POST", "/api/session/dp/run", {"program": ["make it"]})["ok"]


def _job_status(p: Browser, job_id: str) -> str:
    return p.ok("GET", f"/api/session/jobs/{job_id}")["status"]


def test_a_killed_worker_fails_its_search_and_a_new_one_starts_within_10s(
    live: LiveServer,
) -> None:
    p = Browser(live, _experiment(live, conditions=["np"], r=0.0, solver_timeout=60), "w1")
    session_id = p.enter()["session_id"]
    seed_library(live.url, session_id, explosive_library())  # a search that runs for good
    p.start_task()
    job_id = p.ok("POST", "/api/session/jobs", {"goal": "bread", "hint": "bread please"})["id"]
    deadline = time.monotonic() + 20
    while _job_status(p, job_id) != "running":
        assert time.monotonic() < deadline, "the search never started"
        time.sleep(0.05)
    workers = live.workers()
    for w in workers:
        w.cpu_percent(None)
    time.sleep(0.5)
    busiest = max(workers, key=lambda w: w.cpu_percent(None))  # the one searching
    busiest.kill()
    killed = time.monotonic()
    while _job_status(p, job_id) in ("queued", "running"):
        assert time.monotonic() - killed < 10, "the killed search was still running after 10 s"
        time.sleep(0.05)
    job = p.ok("GET", f"/api/session/jobs/{job_id}")
    assert job["status"] in ("error", "failed"), job
    while True:
        r = p.call("POST", "/api/session/jobs", {"goal": "wood_plank", "hint": "planks"})
        if r.status_code == 202:
            break
        assert time.monotonic() - killed < 10, f"no new search within 10 s: {r.text}"
        time.sleep(0.1)
    new_id = r.json()["id"]
    while _job_status(p, new_id) in ("queued", "running"):
        assert time.monotonic() - killed < 30, "the new search did not finish"
        time.sleep(0.05)
    assert _job_status(p, new_id) == "solved"
