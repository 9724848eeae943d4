"""A real, migrated study database with a small experiment that went through the study layer.

Shared by the export tests and the experimenter CLI's tests: everything is made by the same
functions the API calls (create, launch, enter, advance, dp_teach, finish, abandon), except
the goals built, which are set directly so the test does not have to solve recipes.
"""

from __future__ import annotations

import csv
import io
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from natprog.db import make_engine, session_factory
from natprog.db.models import PlannerJob, StudySession, utcnow
from natprog.db.unit_of_work import UnitOfWork
from natprog.study import events
from natprog.study.config import ExperimentConfig
from natprog.study.experiments import assignment, lifecycle
from natprog.study.sessions import access, activity, dp, phases
from tests.dbs import migrated_sqlite_file

REPO = Path(__file__).resolve().parents[3]

# Prolific-like IDs (24 hex digits), so that a raw one anywhere in an export is unmistakable.
P1 = ("5f0c1d2e3a4b5c6d7e8f9a01", "65aa00bb11cc22dd33ee44ff", "5f0c1d2e3a4b5c6d7e8f9b01")
P2 = ("5f0c1d2e3a4b5c6d7e8f9a02", "65aa00bb11cc22dd33ee44ff", "5f0c1d2e3a4b5c6d7e8f9b02")
# Enters when every place is taken: only their PID is recorded (in an entry_wait event).
P3 = ("5f0c1d2e3a4b5c6d7e8f9a03", "65aa00bb11cc22dd33ee44ff", "5f0c1d2e3a4b5c6d7e8f9b03")
OTHER = ("5f0c1d2e3a4b5c6d7e8f9a99", "65aa00bb11cc22dd33ee4499", "5f0c1d2e3a4b5c6d7e8f9b99")
BONUS_PER_GOAL = 0.35


def migrated_sqlite(directory: Path) -> str:
    """A new SQLite file at the latest schema: a copy of the one this process brought there
    with Alembic, as `natprog migrate` does (tests.dbs)."""
    return migrated_sqlite_file(directory / "study.db")


def unzip(data: bytes) -> dict[str, str]:
    """An export's files by name, after checking every member's CRC."""
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.testzip() is None
        return {name: zf.read(name).decode("utf-8") for name in zf.namelist()}


def csv_rows(files: dict[str, str], name: str) -> list[dict[str, str]]:
    """The rows of `<name>.csv` in unzipped export files (newline="" as the csv module asks)."""
    return list(csv.DictReader(io.StringIO(files[f"{name}.csv"], newline="")))


@dataclass
class Study:
    """What was made, for the assertions."""

    url: str
    experiment_id: str
    other_id: str
    completed_pid: str
    active_pid: str
    goals_built: int
    tokens: list[str] = field(default_factory=list)

    @property
    def raw_ids(self) -> set[str]:
        return {*P1, *P2, P3[0]}


def planner_job(session: StudySession, job_id: str, **fields: Any) -> PlannerJob:
    """A job row of the session: an NP search for wood_plank with the naive proposer, not
    cancelled, created now, unless `fields` say otherwise."""
    values: dict[str, Any] = {
        "goal": "wood_plank",
        "system": "np",
        "proposer": "naive",
        "cancel_requested": False,
        "created_at": utcnow(),
        **fields,
    }
    return PlannerJob(
        id=job_id, experiment_id=session.experiment_id, session_id=session.id, **values
    )


def _session(db: Session, token: str | None) -> StudySession:
    assert token is not None
    return access.by_token(db, token)


def populate(url: str) -> Study:
    """Experiment with a dp and an np chain of 3 generations and, in generation 1:

    - P1 (dp): consent, task, teaches a macro, builds 3 goals, answers the questionnaire
      (mentioning their own PID in a comment) — completed;
    - P2 (np): in the task, with a UI event and a finished planner job — active;
    - P3: enters when both places are leased and is told to wait (an entry_wait event that
      names their PID, and no participant row);
    - and a second experiment with a participant of its own, which the export must leave out.
    """
    engine = make_engine(url)
    factory = session_factory(engine)
    with UnitOfWork(factory) as db:
        config = ExperimentConfig(
            name="export test",
            conditions=["dp", "np"],
            generations=3,
            bonus_per_goal=BONUS_PER_GOAL,
            completion_code="DONE1234",
            no_place_code="FULL1234",
        )
        experiment = lifecycle.create(db, config)
        lifecycle.launch(db, experiment, 1)

        e1 = assignment.enter(db, experiment.id, *P1)
        e2 = assignment.enter(db, experiment.id, *P2)
        waiting = assignment.enter(db, experiment.id, *P3)
        assert (e1.kind, e2.kind, waiting.kind) == ("session", "session", "wait")

        s1 = _session(db, e1.token)
        assert s1.condition == "dp"
        phases.advance(db, s1, "instructions", agree=True)
        phases.advance(db, s1, "task")
        dp.dp_teach(db, s1, "two_wood", ["input wood", "input wood"])
        activity.record_ui_events(db, s1.token, [activity.UiEvent("open_recipe_book", {"page": 1})])
        goals = list(access.context_for(s1, config).goals)[:3]
        s1.built = goals
        db.commit()
        phases.advance(db, s1, "questionnaire")
        phases.finish(db, s1, {"difficulty": 5, "comments": f"fun! my prolific id is {P1[0]} btw"})

        s2 = _session(db, e2.token)
        assert s2.condition == "np"
        phases.advance(db, s2, "instructions", agree=True)
        phases.advance(db, s2, "task")
        s2.built = goals[:1]  # not completed: no bonus
        activity.record_ui_events(
            db, s2.token, [activity.UiEvent("filter_library", {"text": "plank"})]
        )
        now = utcnow()
        db.add(
            planner_job(
                s2,
                "job0000000000001",
                status="failed",
                hint="planks from wood",
                result={"actions": [], "reason": "no plan"},
                created_at=now,
                started_at=now,
                finished_at=now,
                seconds=0.25,
            )
        )
        events.log(db, experiment.id, "job_finished", {"job_id": "job0000000000001"}, s2)
        db.commit()

        other = lifecycle.create(db, ExperimentConfig(name="other", conditions=["dp"]))
        lifecycle.launch(db, other, 1)
        e_other = assignment.enter(db, other.id, *OTHER)
        assert e_other.kind == "session"

        study = Study(
            url=url,
            experiment_id=experiment.id,
            other_id=other.id,
            completed_pid=P1[0],
            active_pid=P2[0],
            goals_built=len(goals),
            tokens=[t for t in (e1.token, e2.token, e_other.token) if t],
        )
    engine.dispose()
    return study
