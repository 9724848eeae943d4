"""LocalProcessRunner with real worker processes: verdicts, FIFO, cancel, timeouts, crashes.

Latencies are asserted generously (well within a second); the targets themselves are measured
by bench/job_latency.py.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import psutil
import pytest

from natprog.craftlite import book
from natprog.jobs import JobOutcome, JobRunner, LocalProcessRunner
from tests.jobs.conftest import (
    TAUGHT_BOOK,
    Collector,
    ds_plank_library,
    long,
    makes,
    quick,
    started_runner,
)

Shared = tuple[LocalProcessRunner, Collector]


def _worker_pids(runner: LocalProcessRunner) -> list[int]:
    return [w["pid"] for w in runner.stats()["workers"]]


def _wait_for(predicate: object, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():  # type: ignore[operator]
        assert time.monotonic() < deadline, "condition never held"
        time.sleep(0.01)


def test_is_a_job_runner() -> None:
    runner = LocalProcessRunner(1)
    assert isinstance(runner, JobRunner)
    runner.shutdown()  # never started: nothing to stop, and no error
    runner.shutdown()
    with pytest.raises(RuntimeError):
        runner.start(Collector().on_done)


def test_np_job_is_solved_with_a_plan_that_makes_the_goal(shared: Shared) -> None:
    runner, got = shared
    runner.submit(quick("np-solved"))
    out = got.wait("np-solved")
    assert out.status == "solved" and out.error is None
    assert out.result is not None and out.result["status"] == "solved"
    assert makes(TAUGHT_BOOK, "bread", out.result["actions"]) == 1
    assert len(out.result["actions"]) == 18  # the taught recipe tree, not a lucky short cut
    assert out.worker_pid in _worker_pids(runner)
    assert got.started["np-solved"] == out.worker_pid
    assert "job-monitor" in got.threads and len(got.threads) == 1


def test_ds_job_is_solved_with_a_library_program(shared: Shared) -> None:
    runner, got = shared
    bk = book(1, 0.5)
    # A stick takes 9 actions: out of reach of five primitives, within reach with planks.
    library = ds_plank_library(bk).to_json()
    request = quick(
        "ds-solved",
        system="ds",
        library=library,
        book_choice=bk.choice,
        goal="wood_stick",
        hint="make a stick from planks",
    )
    runner.submit(request)
    out = got.wait("ds-solved")
    assert out.status == "solved", out
    assert makes(bk, "wood_stick", out.result["actions"]) == 1  # type: ignore[index]


def test_an_unsolvable_job_fails() -> None:
    runner, got = started_runner(1)
    with runner:
        bk = book(1, 0.5)
        runner.submit(
            quick(
                "stick",
                book_choice=bk.choice,
                library={"system": "np"},
                goal="wood_stick",
                hint="make a stick",
            )
        )
        out = got.wait("stick")
    assert out.status == "failed" and out.result is not None and out.result["actions"] == []


def test_jobs_beyond_the_workers_all_complete_on_both_workers(shared: Shared) -> None:
    runner, got = shared
    # The first two keep a worker each busy for a while, so both must take jobs.
    runner.submit(long("many-busy-1", timeout=0.3))
    runner.submit(long("many-busy-2", timeout=0.3))
    ids = [f"many-{i}" for i in range(8)]
    for i in ids:
        runner.submit(quick(i))
    assert runner.stats()["queued"] >= 6  # at most two can be running
    busy = [got.wait(j) for j in ("many-busy-1", "many-busy-2")]
    assert {o.status for o in busy} == {"timeout"}
    assert {o.worker_pid for o in busy} == set(_worker_pids(runner))  # one each, in parallel
    outcomes = [got.wait(i) for i in ids]
    assert all(o.status == "solved" for o in outcomes)
    assert {o.worker_pid for o in outcomes} <= set(_worker_pids(runner))
    assert runner.active() == []
    got.assert_once()


def test_one_worker_runs_jobs_in_submission_order() -> None:
    runner, got = started_runner(1)
    with runner:
        ids = [f"fifo-{i}" for i in range(6)]
        runner.submit(long("fifo-blocker", timeout=0.3))  # the rest queue up behind it
        for i in ids:
            runner.submit(quick(i))
        assert runner.active() == ["fifo-blocker", *ids]
        for i in ids:
            got.wait(i)
    assert got.order == ["fifo-blocker", *ids]


def test_cancelling_a_running_job_reports_cancelled_at_once(shared: Shared) -> None:
    runner, got = shared
    runner.submit(long("cancel-running"))
    got.wait_started("cancel-running")
    time.sleep(0.3)  # well into the search
    assert "cancel-running" not in got.done
    assert runner.cancel("cancel-running")
    # Uncancelled, the search would run into its 60 s timeout, well past the wait's deadline
    # (its cancel latency is bench/rq_cancel.py's to measure).
    out = got.wait("cancel-running")
    assert out.status == "cancelled" and out.error is None
    assert out.result is not None and out.result["status"] == "cancelled"
    assert out.result["stats"]["expansions"] > 1000  # it really was searching
    assert not runner.cancel("cancel-running")  # finished: nothing to cancel
    # The worker is reused, and its flag does not cancel the next job.
    runner.submit(quick("after-cancel"))
    assert got.wait("after-cancel").status == "solved"


def test_cancelling_a_queued_job_removes_it(shared: Shared) -> None:
    runner, got = shared
    runner.submit(long("q-busy-1"))
    runner.submit(long("q-busy-2"))
    runner.submit(quick("q-waiting"))
    got.wait_started("q-busy-1")
    got.wait_started("q-busy-2")
    assert runner.stats()["queued"] == 1
    assert runner.cancel("q-waiting")
    out = got.wait("q-waiting")  # else it would wait a minute for a busy worker
    assert out.status == "cancelled" and out.result is None and out.worker_pid is None
    assert "q-waiting" not in got.started  # it never reached a worker
    assert runner.active() == ["q-busy-1", "q-busy-2"]
    assert not runner.cancel("q-waiting") and not runner.cancel("no-such-job")
    for j in ("q-busy-1", "q-busy-2"):
        runner.cancel(j)
        assert got.wait(j).status == "cancelled"


def test_a_search_past_its_timeout_reports_timeout(shared: Shared) -> None:
    runner, got = shared
    runner.submit(long("deadline", timeout=0.4))
    out = got.wait("deadline")
    assert out.status == "timeout" and out.error is None
    assert out.result is not None and out.result["status"] == "timeout"
    # Stopped at its deadline: it would search for minutes otherwise (the margin is generous,
    # for a loaded machine).
    assert 0.4 <= out.result["stats"]["seconds"] < 10.0


def test_a_killed_worker_gives_an_error_and_is_replaced(fresh: Shared) -> None:
    runner, got = fresh
    runner.submit(long("crash"))
    pid = got.wait_started("crash")
    time.sleep(0.2)
    os.kill(pid, signal.SIGKILL)
    out = got.wait("crash")
    assert out.status == "error" and out.result is None
    assert "crashed" in out.error and "-9" in out.error  # type: ignore[operator]
    assert out.worker_pid == pid
    _wait_for(lambda: len(runner.stats()["workers"]) == 2)
    assert pid not in _worker_pids(runner)
    stats = runner.stats()
    assert stats["crashed"] == 1 and stats["restarts"] == 1
    for i in range(3):  # both workers, the new one included, take jobs
        runner.submit(quick(f"after-crash-{i}"))
    assert all(got.wait(f"after-crash-{i}").status == "solved" for i in range(3))


def test_a_stuck_worker_is_killed_after_timeout_and_grace(fresh: Shared) -> None:
    runner, got = fresh  # grace 0.5 s
    # Warm both workers first: the kill counts from dispatch, and a worker still starting up
    # on a loaded machine took longer than timeout + grace to report the job (killed first).
    for i in range(2):
        runner.submit(quick(f"warm-{i}"))
    assert all(got.wait(f"warm-{i}").status == "solved" for i in range(2))
    runner.submit(long("stuck", timeout=2.0))
    pid = got.wait_started("stuck")
    os.kill(pid, signal.SIGSTOP)  # it can no longer notice its deadline
    out = got.wait("stuck")  # a stopped worker never reports: only the kill ends the job
    assert out.status == "timeout" and out.result is None
    assert "killed" in out.error  # type: ignore[operator]
    assert not psutil.pid_exists(pid)
    runner.submit(quick("after-stuck"))
    assert got.wait("after-stuck").status == "solved"


def test_a_worker_deaf_to_a_cancel_is_killed(fresh: Shared) -> None:
    runner, got = fresh  # cancel grace 0.5 s
    runner.submit(long("deaf"))
    pid = got.wait_started("deaf")
    os.kill(pid, signal.SIGSTOP)
    t0 = time.monotonic()
    runner.cancel("deaf")
    out = got.wait("deaf")
    assert out.status == "cancelled" and "killed" in out.error  # type: ignore[operator]
    assert got.done_at["deaf"] - t0 >= 0.5  # the grace is given; the kill ends the wait
    _wait_for(lambda: not psutil.pid_exists(pid))


def test_bad_requests_are_errors_and_the_worker_survives() -> None:
    runner, got = started_runner(1)
    with runner:
        pid = _worker_pids(runner)[0]
        runner.submit(quick("bad-item", goal="unobtanium"))
        runner.submit(quick("bad-library", library={"system": "np", "entries": [{"x": 1}]}))
        runner.submit(quick("bad-timeout", timeout="soon"))  # the monitor must not trip on it
        runner.submit(quick("good"))
        item, library, timeout, good = (
            got.wait(j) for j in ("bad-item", "bad-library", "bad-timeout", "good")
        )
        assert _worker_pids(runner) == [pid]
    assert item.status == "error" and "unobtanium" in item.error  # type: ignore[operator]
    assert library.status == "error" and "invalid np library" in library.error  # type: ignore[operator]
    assert timeout.status == "error" and "timeout" in timeout.error  # type: ignore[operator]
    assert good.status == "solved" and good.worker_pid == pid


def test_the_callback_may_call_the_runner_and_may_raise() -> None:
    """on_done runs without the runner's lock held (else these calls would deadlock), and
    an exception in it does not stop later reports."""
    runner = LocalProcessRunner(1)
    seen: list[tuple[str, list[str], bool, str]] = []
    done = threading.Event()

    def on_done(outcome: JobOutcome) -> None:
        seen.append((outcome.job_id, runner.active(), runner.cancel("x"), runner.stats()["state"]))
        if len(seen) == 1:
            raise RuntimeError("a database error")
        done.set()

    runner.start(on_done)
    with runner:
        runner.submit(quick("cb-1"))
        runner.submit(quick("cb-2"))
        assert done.wait(10)
    assert [s[0] for s in seen] == ["cb-1", "cb-2"]
    assert all(job not in active and not cancelled for job, active, cancelled, _ in seen)
    assert {s[3] for s in seen} == {"running"}


def test_submit_rejects_duplicates_and_a_stopped_runner() -> None:
    runner = LocalProcessRunner(1)
    with pytest.raises(RuntimeError):
        runner.submit(quick("early"))
    got = Collector()
    runner.start(got.on_done)
    runner.submit(long("dup"))
    with pytest.raises(ValueError):
        runner.submit(long("dup"))
    with pytest.raises(RuntimeError):
        runner.start(got.on_done)
    runner.shutdown()
    with pytest.raises(RuntimeError):
        runner.submit(quick("late"))
    assert got.done["dup"][0].status == "cancelled"


def test_shutdown_reports_every_job_and_leaves_no_workers() -> None:
    runner, got = started_runner(2)
    pids = _worker_pids(runner)
    for j in ("sd-run-1", "sd-run-2", "sd-queued"):
        runner.submit(long(j))
    got.wait_started("sd-run-1")
    got.wait_started("sd-run-2")
    children = psutil.Process().children()
    assert set(pids) <= {c.pid for c in children}
    runner.shutdown(timeout=30.0)
    assert {j: got.done[j][0].status for j in got.done} == {
        "sd-run-1": "cancelled",
        "sd-run-2": "cancelled",
        "sd-queued": "cancelled",
    }
    # The running searches stopped on their cancel flags: no worker had to be killed.
    assert not any("killed" in (got.done[j][0].error or "") for j in ("sd-run-1", "sd-run-2"))
    assert not any(psutil.pid_exists(p) for p in pids)
    assert runner.stats()["workers"] == [] and runner.active() == []
    runner.shutdown()  # idempotent
    got.assert_once()


def test_shutdown_terminates_workers_that_do_not_stop() -> None:
    runner, got = started_runner(1)
    runner.submit(long("frozen"))
    pid = got.wait_started("frozen")
    os.kill(pid, signal.SIGSTOP)
    runner.shutdown(timeout=0.5)  # returns: a worker that never stops is killed, not waited for
    out = got.done["frozen"][0]
    assert out.status == "cancelled" and "shut down" in out.error  # type: ignore[operator]
    assert not psutil.pid_exists(pid)


def test_stats_report_workers_and_their_memory(shared: Shared) -> None:
    runner, _ = shared

    def loaded() -> bool:  # a worker respawned by an earlier test may still be starting up
        workers = runner.stats()["workers"]
        return len(workers) == 2 and all(w["rss"] > 5_000_000 for w in workers)

    _wait_for(loaded, timeout=30.0)
    stats = runner.stats()
    assert stats["state"] == "running"
    assert len(stats["workers"]) == 2
    for w in stats["workers"]:
        assert psutil.Process(w["pid"]).name().startswith("python")
        assert 5_000_000 < w["rss"] < 500_000_000
    assert stats["rss_total"] == sum(w["rss"] for w in stats["workers"])


@pytest.mark.parametrize("idle", [False, True])
def test_the_servers_own_workers_search_below_its_cpu_priority(tmp_path, idle: bool) -> None:
    """The embedded default's searches share the machine with the API process that started
    them: they search NATPROG_WORKER_NICE steps below it, as RQ's workers do, so that
    participants' requests come first (before, only RQ's search processes were niced); with
    NATPROG_WORKER_IDLE, in the kernel's idle class as well."""
    from natprog.api.services import Services
    from tests.study_server import make_settings

    url = f"sqlite:///{tmp_path / 'nice.db'}"
    settings = make_settings(url, NATPROG_WORKER_NICE=6, NATPROG_WORKER_IDLE=idle)
    runner = Services(settings).runner
    assert isinstance(runner, LocalProcessRunner)
    runner.start(Collector().on_done)
    policy = os.SCHED_IDLE if idle else os.sched_getscheduler(0)
    try:
        expected = min(19, psutil.Process().nice() + 6)

        def niced() -> bool:  # each worker lowers its own priority once it has started
            pids = _worker_pids(runner)
            return len(pids) == 2 and all(
                psutil.Process(p).nice() == expected and os.sched_getscheduler(p) == policy
                for p in pids
            )

        _wait_for(niced, timeout=30.0)
    finally:
        runner.shutdown()


def test_an_rq_workers_search_process_takes_the_same_priority() -> None:
    """RQ's worker keeps one search process (`Searcher`), niced and, if asked, idle-class."""
    from natprog.study.searches.search_process import Searcher

    searcher = Searcher(5, idle=True)
    child = searcher.child()
    try:
        expected = min(19, psutil.Process().nice() + 5)

        def lowered() -> bool:
            p = child.process.pid
            return (
                psutil.Process(p).nice() == expected and os.sched_getscheduler(p) == os.SCHED_IDLE
            )

        _wait_for(lowered, timeout=30.0)
    finally:
        searcher.close()
