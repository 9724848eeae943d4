"""Bonuses are paid once per session, whatever happens between us and Prolific."""

from __future__ import annotations

from tests.prolific.fake_prolific import Fault

PAY = "/api/v1/bulk-bonus-payments/"


def _completed(study, fake, pids: list[str], goals: int = 2):
    s = study(batches=len(pids), generations=1)
    s.publish()
    for pid in pids:
        sub, entry = s.join(pid)
        s.complete(entry, built=[f"g{i}" for i in range(goals)])
        fake.set_status(sub, "AWAITING REVIEW")
    return s


def pay(s, dry_run: bool = False):
    return s.admin("POST", "/prolific/pay", json={"dry_run": dry_run})


def test_an_interrupted_payment_is_finished_by_the_rerun_without_paying_twice(study, fake) -> None:
    s = _completed(study, fake, ["PA", "PB"])
    fake.state.faults += [Fault(status=500, path=PAY) for _ in range(5)]  # beyond the retries
    r = pay(s)
    assert r.status_code == 502 and "bulk-bonus-payments" in r.json()["detail"]
    assert fake.state.paid_bonuses == []
    fake.state.faults.clear()
    preview = pay(s, dry_run=True).json()
    assert {line["status"] for line in preview["lines"]} == {"paying"}
    assert len(fake.state.bulks) == 1  # the rerun reuses the bulk set up before
    r = pay(s)
    assert r.status_code == 200 and r.json()["paid"]
    assert sorted(fake.state.paid_bonuses) == [("PA", 100), ("PB", 100)]
    assert len(fake.state.bulks) == 1


def test_a_payment_whose_answer_was_lost_is_not_paid_again(study, fake) -> None:
    s = _completed(study, fake, ["PA"])
    fake.state.faults.append(Fault(path=PAY, after=True))  # paid, but the answer is a 502
    r = pay(s)
    assert r.status_code == 200 and r.json()["paid"], r.text
    assert fake.state.paid_bonuses == [("PA", 100)]
    assert pay(s).json()["lines"] == []
    assert fake.state.paid_bonuses == [("PA", 100)]


def test_sessions_completed_after_a_payment_are_paid_next_time_alone(study, fake) -> None:
    s = study(batches=2, generations=1)
    s.publish()
    _, a = s.join("PA")
    s.complete(a, built=["x"])
    assert pay(s).json()["paid"]
    _sub, b = s.join("PB")
    s.complete(b, built=["x", "y", "z"])
    second = pay(s).json()
    assert [(line["prolific_pid"], line["amount"]) for line in second["lines"]] == [("PB", 1.5)]
    assert fake.state.paid_bonuses == [("PA", 50), ("PB", 150)]


def test_a_dry_run_shows_the_fees_and_pays_nothing(study, fake) -> None:
    s = _completed(study, fake, ["PA", "PB"], goals=3)
    preview = pay(s, dry_run=True).json()
    assert preview["currency"] == "GBP" and preview["amount"] == 3.0
    assert preview["fees"] == 1.0 and preview["total"] == 4.0 and not preview["paid"]
    assert fake.state.paid_bonuses == []


def test_no_bonus_no_payment(study, fake) -> None:
    s = _completed(study, fake, ["PA"], goals=0)
    report = pay(s).json()
    assert report["lines"] == [] and not report["paid"] and fake.state.bulks == {}
