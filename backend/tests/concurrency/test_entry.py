"""Entering a study: many arrivals at once (defect 5), and resuming only from the same
Prolific session (defect 10)."""

from __future__ import annotations

import time

from tests.study_server import ADMIN


def _enter(client, experiment_id: str, pid: str, session_id: str | None = None):
    return client.post(
        f"/api/experiments/{experiment_id}/enter",
        json={"PROLIFIC_PID": pid, "STUDY_ID": "study", "SESSION_ID": session_id or f"s-{pid}"},
    )


def test_resume_needs_the_same_prolific_session(client, experiment) -> None:
    exp = experiment()
    first = _enter(client, exp, "victim")
    assert first.status_code == 200 and first.json()["token"]
    again = _enter(client, exp, "victim")  # a refresh from the same Prolific session
    assert again.status_code == 200 and again.json()["token"] == first.json()["token"]
    assert again.json()["resumed"] is True
    stolen = _enter(client, exp, "victim", session_id="someone-else")
    assert stolen.status_code == 409, stolen.text
    assert first.json()["token"] not in stolen.text
    assert "SESSION_ID" in stolen.json()["detail"]
    assert stolen.json()["code"] == "other_prolific_session"


def test_fifty_simultaneous_arrivals_all_get_a_session(client, experiment, fire) -> None:
    """Fifty participants open the link at once and each goes on to the task: no request
    fails and none waits long (the 2 s target itself is measured by bench/load_api.py)."""
    exp = experiment(batches=50, conditions=["dp"])

    def arrive(i: int) -> float:
        start = time.monotonic()
        r = _enter(client, exp, f"burst{i}")
        assert r.status_code == 200, r.text
        headers = {"Authorization": f"Bearer {r.json()['token']}"}
        for body in ({"phase": "instructions", "agree": True}, {"phase": "task"}):
            step = client.post("/api/session/phase", json=body, headers=headers)
            assert step.status_code == 200, step.text
        assert client.post("/api/session/heartbeat", headers=headers).status_code == 200
        return time.monotonic() - start

    answers = fire([lambda i=i: arrive(i) for i in range(50)])
    errors = [a for a in answers if isinstance(a, BaseException)]
    assert not errors, errors[:3]
    # Generous: a request stuck behind a lock until a timeout fails above; this only catches
    # arrivals that queue for minutes (29 s was seen for the slowest of fifty at load 9-14).
    assert max(answers) < 120.0, sorted(answers)[-5:]
    grid = client.get(f"/api/admin/experiments/{exp}/grid", headers=ADMIN).json()
    leased = [s for c in grid["chains"] for s in c["slots"] if s["status"] == "leased"]
    assert len(leased) == 50
