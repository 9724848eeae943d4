"""No database transaction is held while Prolific answers (issue 8): on SQLite a transaction
holds the one write lock, so a slow Prolific would make every participant's write wait.

Prolific's answer is held by the fake until the participant's write has been answered (a
`Hold`): the write must come back while the request is still held. Had the admin call kept a
transaction open across it, the write would wait for the hold to end on its own (HOLD
seconds, well under the client's 20 s timeout, so the call then succeeds) and find it ended.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import httpx

from tests.prolific.fake_prolific import Fault, Hold
from tests.prolific.test_poller import _poller

HOLD = 10.0  # seconds the fake holds Prolific's answer unless the test lets it go first


def _participant_write_while(
    s, fake, faults: list[Fault], admin_call: Callable[[], Any], entry: dict[str, Any]
) -> bool:
    """Start `admin_call` with Prolific holding its answer (the one fault in `faults`);
    make a participant's write meanwhile. Returns whether the write was answered while
    Prolific still held the admin call's request."""
    (fault,) = faults
    fault.hold, fault.delay = Hold(), HOLD
    fake.state.faults += faults
    answer: list[Any] = []
    worker = threading.Thread(target=lambda: answer.append(admin_call()))
    worker.start()
    try:
        assert fault.hold.begun.wait(30), "the admin call never reached Prolific"
        headers = {"Authorization": f"Bearer {entry['token']}"}
        r = s.app.post(
            "/api/session/phase", json={"phase": "instructions", "agree": True}, headers=headers
        )
        still_held = not fault.hold.ended.is_set()
    finally:
        fault.hold.release.set()
        worker.join(timeout=60)
    assert r.status_code == 200, r.text
    assert answer, "the admin call did not finish"
    assert getattr(answer[0], "status_code", 200) == 200, answer[0]
    return still_held


WAITED = "the participant's write waited for Prolific's answer"


def test_a_sync_waiting_on_prolific_does_not_hold_up_participants(study, fake) -> None:
    s = study(batches=2)
    s.publish()
    _sub, entry = s.join("PIDA")
    faults = [Fault(path=f"/api/v1/studies/{s.study_id}/", method="GET")]
    answered_first = _participant_write_while(
        s, fake, faults, lambda: s.admin("POST", "/prolific/sync"), entry
    )
    assert answered_first, WAITED


def test_the_background_poll_waiting_on_prolific_does_not_hold_up_participants(
    study, fake, prolific_db
) -> None:
    s = study(batches=2)
    s.publish()
    _sub, entry = s.join("PIDA")
    poller, engine = _poller(prolific_db, fake, lambda: True)  # polls only when told to
    faults = [Fault(path=f"/api/v1/studies/{s.study_id}/", method="GET")]
    try:
        answered_first = _participant_write_while(s, fake, faults, poller.poll_once, entry)
    finally:
        engine.dispose()
    assert answered_first, WAITED


def test_a_payment_waiting_on_prolific_does_not_hold_up_participants(study, fake) -> None:
    s = study(batches=2, generations=1)
    s.publish()
    sub, done = s.join("PA")
    s.complete(done, built=["g0"])
    fake.set_status(sub, "AWAITING REVIEW")
    _sub2, entry = s.join("PB")
    faults = [Fault(path="/api/v1/bulk-bonus-payments/")]
    answered_first = _participant_write_while(
        s, fake, faults, lambda: s.admin("POST", "/prolific/pay", json={"dry_run": False}), entry
    )
    assert answered_first, WAITED
    assert fake.state.paid_bonuses == [("PA", 50)]


def test_a_publish_waiting_on_prolific_does_not_hold_up_participants(study, fake) -> None:
    running = study()
    running.publish()
    _sub, entry = running.join("PIDA")
    s = study()  # a second experiment, published while the first runs
    faults = [Fault(path="/api/v1/studies/", method="POST")]
    publishing = lambda: s.admin("POST", "/prolific/publish", json={"draft": False})  # noqa: E731
    answered_first = _participant_write_while(running, fake, faults, publishing, entry)
    assert answered_first, WAITED
    assert s.admin("GET", "/prolific").json()["status"] == "ACTIVE"


def test_an_entry_waiting_on_prolific_to_vouch_for_it_does_not_hold_up_participants(
    study, fake
) -> None:
    """An entry is verified with Prolific before its transaction and outside the
    experiment's lock: a slow answer delays that entry only."""
    s = study(batches=2)
    s.publish()
    _sub, entry = s.join("PIDA")
    joined = fake.join(s.study_id, "PIDB")
    query = dict(httpx.URL(joined["url"]).params)
    faults = [Fault(path="/api/v1/submissions/", method="GET")]
    entering = lambda: s.app.post(f"/api/experiments/{s.id}/enter", json=query)  # noqa: E731
    answered_first = _participant_write_while(s, fake, faults, entering, entry)
    assert answered_first, WAITED
