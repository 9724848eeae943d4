"""The export as an analysis starts from it (issue 9), on SQLite and Postgres: jobs in time
order, condition and generation on events and jobs, the sessions' analysis-ready measures,
refused and successful Teach attempts in the event log, and the software version."""

from __future__ import annotations

import json
import re
import subprocess
from datetime import timedelta
from importlib import metadata

import pytest
from sqlalchemy.orm import Session

from natprog.db.models import Experiment, PlannerJob, StudySession, utcnow
from natprog.study import events
from natprog.study.export.archive import export_zip
from natprog.study.sessions import activity
from tests.study.study_db import BONUS_PER_GOAL, P1, P2, REPO, Study, csv_rows, planner_job, unzip

SECRET = "server-secret"


def exported(db: Session, study: Study) -> dict[str, str]:
    return unzip(export_zip(db, study.experiment_id, secret=SECRET))


def by_pid(db: Session, study: Study, pid: str) -> StudySession:
    from natprog.db.models import Participant

    participant = db.query(Participant).filter_by(prolific_pid=pid).one()
    return db.query(StudySession).filter_by(participant_id=participant.id).one()


def test_planner_jobs_are_listed_in_the_order_they_were_submitted(db, study) -> None:
    """The README says oldest first; the CSV was ordered by the job's random id."""
    s2 = by_pid(db, study, P2[0])
    start = utcnow() + timedelta(hours=1)
    ids = ["zz00000000000003", "aa00000000000001", "mm00000000000002"]
    for i, job_id in enumerate(ids):
        db.add(
            planner_job(
                s2,
                job_id,
                status="cancelled",
                hint="order test",
                cancel_requested=True,
                created_at=start + timedelta(seconds=i),
            )
        )
    db.commit()
    jobs = [j for j in csv_rows(exported(db, study), "planner_jobs") if j["hint"] == "order test"]
    assert [j["id"] for j in jobs] == ids
    times = [j["created_at"] for j in csv_rows(exported(db, study), "planner_jobs")]
    assert times == sorted(times)


def test_events_and_jobs_carry_the_sessions_condition_and_generation(db, study) -> None:
    files = exported(db, study)
    s1, s2 = by_pid(db, study, P1[0]), by_pid(db, study, P2[0])
    rows = csv_rows(files, "events")
    for row in rows:
        if row["session_id"] == str(s1.id):
            assert (row["condition"], row["generation"]) == ("dp", "1")
        elif row["session_id"] == "":
            assert (row["condition"], row["generation"]) == ("", "")
    jobs = csv_rows(files, "planner_jobs")
    assert jobs and all(
        (j["condition"], j["generation"]) == ("np", str(s2.generation)) for j in jobs
    )
    lines = [json.loads(line) for line in files["events.jsonl"].splitlines()]
    mine = [e for e in lines if e["session_id"] == s1.id]
    assert mine and all(e["condition"] == "dp" and e["generation"] == 1 for e in mine)


def test_sessions_have_the_analysis_ready_columns(db, study) -> None:
    files = exported(db, study)
    s1, s2 = by_pid(db, study, P1[0]), by_pid(db, study, P2[0])
    rows = {r["id"]: r for r in csv_rows(files, "sessions")}
    done, active = rows[str(s1.id)], rows[str(s2.id)]
    assert done["goals_built"] == str(study.goals_built)
    assert float(done["bonus"]) == pytest.approx(BONUS_PER_GOAL * study.goals_built)
    assert float(done["duration_seconds"]) >= 0 and float(done["task_seconds"]) >= 0
    # The chain's library: empty at the start, the one macro taught passed on.
    assert (done["library_unique_start"], done["library_unique_end"]) == ("0", "1")
    assert done["library_added"] == "1" and done["dp_teaches"] == "1"
    assert done["q_difficulty"] == "5" and done["q_comments"].startswith("fun!")
    assert done["q_strategy"] == ""  # not answered
    assert active["bonus"] == "0.0"  # not completed: nothing earned yet
    assert int(active["searches"]) >= 1 and active["task_seconds"] != ""
    assert active["search_cancels"] == str(
        db.query(PlannerJob).filter_by(session_id=s2.id, status="cancelled").count()
    )


def test_a_taught_macro_and_refused_attempts_are_in_the_event_log(db, study) -> None:
    """A successful Teach was logged only as library_add; Run/Teach refused in the browser
    (posted by the app as UI events) were refused by the server as unknown kinds."""
    s1 = by_pid(db, study, P1[0])
    files = exported(db, study)
    teach = [
        json.loads(line)
        for line in files["events.jsonl"].splitlines()
        if json.loads(line)["kind"] == "dp_teach"
    ]
    assert [t["payload"]["ok"] for t in teach if t["session_id"] == s1.id] == [True]
    assert teach[0]["payload"]["name"] == "two_wood" and teach[0]["payload"]["entry_id"]
    s2 = by_pid(db, study, P2[0])
    activity.record_ui_events(
        db, s2.token, [activity.UiEvent("run_refused", {"mode": "np", "reasons": ["no goal"]})]
    )
    activity.record_ui_events(
        db, s2.token, [activity.UiEvent("teach_refused", {"name": "x", "reasons": ["empty"]})]
    )
    files = exported(db, study)
    kinds = [e["kind"] for e in csv_rows(files, "events") if e["session_id"] == str(s2.id)]
    assert "ui_run_refused" in kinds and "ui_teach_refused" in kinds
    row = next(r for r in csv_rows(files, "sessions") if r["id"] == str(s2.id))
    assert int(row["refused_attempts"]) >= 2
    readme = files["README.md"]
    assert "ui_run_refused" in readme and "dp_teach (a Teach: ok true" in readme


def test_the_proposer_column_says_when_it_differs_from_the_experiments(db, study) -> None:
    readme = exported(db, study)["README.md"]
    section = readme.split("## planner_jobs.csv")[1].split("\n## ")[0]
    proposer = next(line for line in section.splitlines() if line.startswith("| `proposer`"))
    assert "can differ from the configuration" in proposer and "empty library" in proposer


def test_the_export_records_the_software_version_and_the_config(db, study) -> None:
    files = exported(db, study)
    manifest = json.loads(files["export.json"])
    assert manifest["software"]["version"] == metadata.version("natprog")
    # The checkout's commit (other commits may land while the tests run: it must be one).
    commit = manifest["software"]["git_commit"]
    assert re.fullmatch(r"[0-9a-f]{40}", commit)
    known = subprocess.run(["git", "-C", str(REPO), "cat-file", "-e", f"{commit}^{{commit}}"])
    assert known.returncode == 0
    experiment = db.get(Experiment, study.experiment_id)
    assert manifest["config"] == experiment.config
    assert manifest["rows"]["sessions"] == len(csv_rows(files, "sessions"))
    assert f"natprog {metadata.version('natprog')}" in files["README.md"]


def test_events_logged_without_a_session_export_with_empty_joins(db, study) -> None:
    events.log(db, study.experiment_id, "note", {"text": "experiment-level"})
    db.commit()
    rows = [r for r in csv_rows(exported(db, study), "events") if r["kind"] == "note"]
    assert rows and (rows[-1]["condition"], rows[-1]["generation"]) == ("", "")
