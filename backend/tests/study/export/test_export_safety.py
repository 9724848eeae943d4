"""An export never fails on what is stored, and its CSVs do not run in a spreadsheet (issue 8
#8 and #9), on SQLite and Postgres."""

from __future__ import annotations

import csv
import io
import json
import math

from sqlalchemy import text
from sqlalchemy.orm import Session

from natprog.db.models import Participant, StudySession, utcnow
from natprog.study import events
from natprog.study.export.archive import export_zip
from natprog.study.export.cells import clean_json, neutralise, text_cell
from tests.study.study_db import P2, Study, csv_rows, planner_job, unzip

SECRET = "server-secret"
# JSON texts an older server (or SQLite's tolerance) may have stored in a JSON column.
HOSTILE_JSON = {
    "lone_surrogate": '{"text": "a\\ud800b", "\\udfff": 1}',
    "nan": '{"score": NaN, "list": [Infinity, -Infinity]}',
    "nul": '{"text": "a\\u0000b"}',
}
FORMULAS = ['=HYPERLINK("http://x")', "+1+1", "-2+3", "@SUM(A1)", "\tx", "\rx"]


def strict_json(line: str):
    def refuse(constant: str):
        raise ValueError(f"{constant} is not JSON")

    return json.loads(line, parse_constant=refuse)


def store_raw_payloads(db: Session, study: Study) -> list[str]:
    """Write each hostile JSON text into an event's payload as the database takes it,
    bypassing the application; the names of those the database accepted."""
    stored = []
    dialect = db.get_bind().dialect.name
    for name, raw in HOSTILE_JSON.items():
        event_id = events.log(db, study.experiment_id, f"hostile_{name}", {})
        db.commit()
        cast = "CAST(:raw AS json)" if dialect == "postgresql" else ":raw"
        try:
            db.execute(
                text(f"UPDATE events SET payload = {cast} WHERE id = :id"),
                {"raw": raw, "id": event_id},
            )
            db.commit()
            stored.append(name)
        except Exception:  # Postgres refuses some: then they cannot be there to export
            db.rollback()
    return stored


def test_stored_values_json_cannot_carry_never_break_the_export(db, study) -> None:
    """A lone surrogate made the export 500 (UnicodeEncodeError); NaN made events.jsonl
    invalid JSON."""
    stored = store_raw_payloads(db, study)
    if db.get_bind().dialect.name == "sqlite":
        assert stored == list(HOSTILE_JSON)  # SQLite keeps them all
    assert "nul" in stored  # Postgres' json type keeps \u0000 too
    files = unzip(export_zip(db, study.experiment_id, secret=SECRET))
    lines = [strict_json(line) for line in files["events.jsonl"].split("\n")[:-1]]
    hostile = {
        e["kind"][len("hostile_") :]: e["payload"] for e in lines if e["kind"][:8] == "hostile_"
    }
    assert set(hostile) == set(HOSTILE_JSON)  # those not stored kept their first payload, {}
    if "lone_surrogate" in stored:
        assert hostile["lone_surrogate"] == {"text": "a\ufffdb", "\ufffd": 1}
    if "nan" in stored:
        assert hostile["nan"] == {"score": None, "list": [None, None]}
    assert hostile["nul"] == {"text": "a\ufffdb"}
    for name, content in files.items():
        if name.endswith(".csv"):
            assert "\x00" not in content
            list(csv.reader(io.StringIO(content, newline="")))  # every CSV parses
    rows = [r for r in csv_rows(files, "events") if r["kind"] == "hostile_nul"]
    assert strict_json(rows[0]["payload"]) == {"text": "a\ufffdb"}


def test_cells_starting_with_a_formula_character_are_neutralised(db, study) -> None:
    """A hint, an answer or a PID starting with = + - @ tab or CR reached the CSV raw."""
    s2 = db.query(StudySession).join(Participant).filter(Participant.prolific_pid == P2[0]).one()
    now = utcnow()
    for i, formula in enumerate(FORMULAS):
        db.add(planner_job(s2, f"formula{i:09d}", status="failed", hint=formula, created_at=now))
    participant = db.query(Participant).filter_by(prolific_pid=P2[0]).one()
    participant.study_id = "-" + participant.study_id[1:]
    s2.questionnaire = {"comments": "=1+2", "difficulty": 3}
    events.log(db, study.experiment_id, "@kind", {"note": "=json stays json"})
    db.commit()
    files = unzip(export_zip(db, study.experiment_id, secret=SECRET))
    jobs = csv_rows(files, "planner_jobs")
    hints = {j["id"]: j["hint"] for j in jobs if j["id"].startswith("formula")}
    assert [hints[f"formula{i:09d}"] for i in range(len(FORMULAS))] == ["'" + f for f in FORMULAS]
    people = csv_rows(files, "participants")
    assert any(p["study_id"].startswith("'-") for p in people)
    sessions = csv_rows(files, "sessions")
    row = next(s for s in sessions if s["id"] == str(s2.id))
    assert row["q_comments"] == "'=1+2" and row["q_difficulty"] == "3"
    # JSON cells are JSON, unchanged: a string inside starts with a quote, not a formula.
    assert json.loads(row["questionnaire"])["comments"] == "=1+2"
    kinds = [e for e in csv_rows(files, "events") if e["kind"] == "'@kind"]
    assert kinds and json.loads(kinds[0]["payload"]) == {"note": "=json stays json"}
    # Numbers and times are never prefixed.
    assert all(not j["created_at"].startswith("'") for j in jobs)
    assert "CSV injection, as OWASP recommends" in files["README.md"]


def test_the_cell_rules() -> None:
    assert [neutralise(f) for f in FORMULAS] == ["'" + f for f in FORMULAS]
    assert neutralise("plain =") == "plain ="
    assert text_cell("=\ud800\x00") == "'=\ufffd\ufffd"
    assert clean_json({"a": [math.nan, 1.5, math.inf], "\ud800": "x"}) == {
        "a": [None, 1.5, None],
        "\ufffd": "x",
    }
