"""An RQ job that claims its planner job and then ignores every cancel: what the hard stop
(RQ's stop-job command) is for. Imported by the test workers from the tests package; its
heartbeat is its worker's, as for every RQ job."""

from __future__ import annotations

import os
import time

from natprog.db import make_engine, session_factory
from natprog.jobs.runner import PlanRequest
from natprog.settings import get_settings
from natprog.study import job_holders


def run(request: PlanRequest) -> None:
    engine = make_engine(get_settings().database_url)
    owner = f"rq:stubborn:{os.getpid()}"
    with session_factory(engine)() as db:
        assert job_holders.claim(db, request.job_id, owner)
    while True:  # never looks for a cancel
        time.sleep(0.05)
