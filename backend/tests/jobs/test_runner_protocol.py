"""The `JobRunner` protocol is what the server calls: a runner written to it must work."""

from __future__ import annotations

import inspect

from natprog.api.services import Services
from natprog.jobs import JobRunner, LocalProcessRunner
from natprog.jobs.rq_runner import RqRunner


def test_start_declares_the_on_start_callback_the_server_passes() -> None:
    """`Services.start` passes `on_start=`: the protocol declared `start(on_done)` only, so a
    runner written to the protocol failed with a TypeError when the server started (mypy:
    'Unexpected keyword argument "on_start"')."""
    params = inspect.signature(JobRunner.start).parameters
    assert "on_start" in params and params["on_start"].default is None
    source = inspect.getsource(Services.start)
    assert "on_start=" in source
    for runner in (LocalProcessRunner, RqRunner):
        assert "on_start" in inspect.signature(runner.start).parameters, runner
