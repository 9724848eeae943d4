"""Experimenter writes in the middle of a burst of participant writes (defect 5's rule for
the admin routes): they queue with the participants' writes (on SQLite: the write gate), so
nothing fails, nothing acknowledged is lost, and no request waits in SQLite's busy handler."""

from __future__ import annotations

import sqlite3
import threading
import time
from typing import Any

import pytest

from tests.study_server import ADMIN

WAIT_LIMIT = 5.0  # seconds any one request may take (the busy handler's wait is 30 s)
# The held write lock is let go once the reads have answered, or at this deadline: reads that
# wait behind the writes (every pool thread waiting, as before) answer only after it.
HOLD_DEADLINE = 60.0


def _timed(call) -> tuple[float, Any]:
    start = time.monotonic()
    response = call()
    return time.monotonic() - start, response


def test_admin_writes_during_a_participant_burst(client, experiment, participant, fire) -> None:
    exp = experiment(batches=6, conditions=["dp"])
    people = [participant(exp, f"adm{i}") for i in range(6)]
    for p in people:
        p.start_task()
    writers, leavers = people[:3], people[3:]
    grid = client.get(f"/api/admin/experiments/{exp}/grid", headers=ADMIN).json()
    slot_of = {s["session_id"]: s["id"] for c in grid["chains"] for s in c["slots"]}
    leaver_slots = [slot_of[p.entry["session_id"]] for p in leavers]

    participant_calls = []
    for i in range(30):
        p = writers[i % 3]
        if i % 2:
            participant_calls.append(lambda p=p: p.post("/api/session/heartbeat"))
        else:
            body = {"kind": "open_recipe_book", "payload": {"mark": f"burst-{i}"}}
            participant_calls.append(lambda p=p, body=body: p.post("/api/session/events", body))

    def new_experiment(n: int):
        body = {"name": f"during-{n}", "conditions": ["np"], "generations": 2, "proposer": "naive"}
        made = client.post("/api/admin/experiments", json=body, headers=ADMIN)
        if made.status_code != 201:
            return made
        eid = made.json()["id"]
        for path, payload in (("launch", {"batches": 2}), ("status", {"status": "paused"})):
            step = client.post(f"/api/admin/experiments/{eid}/{path}", json=payload, headers=ADMIN)
            if step.status_code != 200:
                return step
        return made

    admin_calls = [
        *(
            lambda s=s: client.post(f"/api/admin/slots/{s}/fail", headers=ADMIN)
            for s in leaver_slots
        ),
        *(lambda n=n: new_experiment(n) for n in range(3)),
        lambda: client.get(f"/api/admin/experiments/{exp}/grid", headers=ADMIN),
        lambda: client.get(f"/api/admin/experiments/{exp}/export", headers=ADMIN),
    ]
    answers = fire([lambda c=c: _timed(c) for c in participant_calls + admin_calls])

    failures = [a for a in answers if isinstance(a, BaseException)]
    assert not failures, failures[:3]
    bad = [(r.request.url.path, r.status_code, r.text[:200]) for _, r in answers if r.is_error]
    assert not bad, bad
    slowest = max(seconds for seconds, _ in answers)
    assert slowest < WAIT_LIMIT, sorted(seconds for seconds, _ in answers)[-5:]

    # Every acknowledged write is stored.
    for p in writers:
        sid = p.entry["session_id"]
        log = client.get(f"/api/admin/sessions/{sid}/events", headers=ADMIN).json()
        marks = {
            e["payload"].get("mark") for e in log["events"] if e["kind"] == "ui_open_recipe_book"
        }
        i = writers.index(p)
        assert marks == {f"burst-{j}" for j in range(0, 30, 2) if j % 3 == i}
        assert log["session"]["status"] == "active"
    for p in leavers:
        sid = p.entry["session_id"]
        log = client.get(f"/api/admin/sessions/{sid}/events", headers=ADMIN)
        assert log.json()["session"]["status"] == "abandoned"
    listed = client.get("/api/admin/experiments", headers=ADMIN).json()
    during = [e for e in listed if e["name"].startswith("during-")]
    assert len(during) == 3 and all(e["status"] == "paused" for e in during)


@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)  # its single write lock
def test_reads_answer_while_admin_writes_wait_for_sqlite(
    client, database_url, experiment, participant, fire
) -> None:
    """While another writer holds SQLite's write lock, 45 experimenter writes wait for it:
    they wait in the event loop, not on pool threads, so a participant's page still loads."""
    exp = experiment(batches=1, conditions=["dp"])
    reader = participant(exp, "reader")
    reader.start_task()
    held, reads_done = threading.Event(), threading.Event()
    read_at: list[float] = []  # when each read was answered
    released_at: list[float] = []

    def hold_the_write_lock() -> None:  # a slow writer: a big launch, a sweep, another process
        conn = sqlite3.connect(database_url.split("///", 1)[1], isolation_level=None)
        conn.execute("BEGIN IMMEDIATE")
        held.set()
        reads_done.wait(HOLD_DEADLINE)
        released_at.append(time.monotonic())
        conn.rollback()
        conn.close()

    holder = threading.Thread(target=hold_the_write_lock)
    holder.start()
    assert held.wait(10)

    def create(n: int):
        body = {"name": f"queued-{n}", "conditions": ["np"], "generations": 2, "proposer": "naive"}
        return client.post("/api/admin/experiments", json=body, headers=ADMIN)

    def read_later():
        time.sleep(0.5)  # once the writes have queued
        response = reader.get("/api/session")
        read_at.append(time.monotonic())
        if len(read_at) == 5:
            reads_done.set()
        return response

    calls = [lambda n=n: _timed(lambda: create(n)) for n in range(45)]
    calls += [lambda: _timed(read_later) for _ in range(5)]
    answers = fire(calls)
    holder.join()

    assert not [a for a in answers if isinstance(a, BaseException)], answers[:3]
    bad = [(r.request.url.path, r.status_code, r.text[:200]) for _, r in answers if r.is_error]
    assert not bad, bad
    # Every read was answered while the writes still waited for the lock (an order of events,
    # not a latency: bench/RESULTS.md has the figures).
    assert max(read_at) < released_at[0], [t - released_at[0] for t in read_at]
    listed = client.get("/api/admin/experiments", headers=ADMIN).json()
    assert len([e for e in listed if e["name"].startswith("queued-")]) == 45
