"""An RQ job that claims its planner job and then ignores every cancel: what the hard stop
(RQ's stop-job command) is for. Imported by the test workers from the tests package."""

from __future__ import annotations

import os
import threading
import time

from natprog.db import make_engine, session_factory
from natprog.jobs.runner import PlanRequest
from natprog.settings import get_settings
from natprog.study import job_holders
from natprog.study.queue_worker import _Cancel, _heartbeat


def run(request: PlanRequest) -> None:
    engine = make_engine(get_settings().database_url)
    factory = session_factory(engine)
    owner = f"rq:stubborn:{os.getpid()}"
    with factory() as db:
        assert job_holders.claim(db, request.job_id, owner)
    ignored = _Cancel()
    threading.Thread(
        target=_heartbeat,
        args=(factory, request.job_id, owner, ignored, threading.Event()),
        daemon=True,
    ).start()
    while True:  # never looks at `ignored`
        time.sleep(0.05)
