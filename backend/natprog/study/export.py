"""The data export of one experiment (DESIGN.md §9): a zip the analysis can start from.

The zip holds one CSV per table with only the experiment's rows, `events.jsonl` with full
payloads, `config.json`, `bonus.csv` in Prolific's bulk format, and a `README.md` whose column
list is generated from the SQLAlchemy models (descriptions in `export_columns`), so a new
column cannot be exported undocumented.

Session tokens are credentials and are never exported, in either variant: the column is left
out and any token found in a text or payload is redacted. The pseudonymised variant replaces
every Prolific ID (PID, study ID, Prolific session ID) with a stable keyed pseudonym, wherever
it occurs: ID columns, ID keys in payloads, and free text such as questionnaire answers.
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import io
import json
import os
import re
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO, Any

from sqlalchemy import JSON, Select, Table, select
from sqlalchemy.orm import Session

from natprog.db.models import (
    Batch,
    Chain,
    Event,
    Experiment,
    LibraryEntry,
    Participant,
    PlannerJob,
    Slot,
    StudySession,
    UTCDateTime,
    utcnow,
)
from natprog.study import experiments, prolific
from natprog.study.export_columns import DESCRIPTIONS, EXCLUDED
from natprog.study.states import SessionStatus

# The exported tables in the order a reader meets them; file name = table name + ".csv".
MODELS: tuple[type, ...] = (
    Experiment,
    Batch,
    Chain,
    Slot,
    Participant,
    StudySession,
    Event,
    LibraryEntry,
    PlannerJob,
)
# Payload keys under which the study layer records Prolific IDs (assignment.enter logs
# "prolific_pid"); the upper-case forms are the entry URL's parameter names.
ID_KEYS = frozenset(
    {
        "prolific_pid",
        "study_id",
        "prolific_session_id",
        "PROLIFIC_PID",
        "STUDY_ID",
        "SESSION_ID",
    }
)
# Free text is searched for IDs at least this long: a shorter one ("a1") would also match
# inside ordinary words and mangle the data. Real Prolific IDs are 24 characters.
MIN_SCRUB_LEN = 8
REDACTED_TOKEN = "[token removed]"
# A column added without a description still exports (a test makes sure none ships so).
UNDESCRIBED = "(not described yet)"
STREAM_ROWS = 1000


def _table(model: type) -> Table:
    table = model.__table__  # type: ignore[attr-defined]
    assert isinstance(table, Table)
    return table


def exported_columns(model: type) -> list[str]:
    """The columns of `model`'s table that go into its CSV, in the table's order."""
    table = _table(model)
    return [c.name for c in table.columns if c.name not in EXCLUDED.get(table.name, ())]


# -- pseudonyms and scrubbing -------------------------------------------------------------------
def pseudonym_key(experiment_id: str, secret: str) -> bytes:
    """The experiment's pseudonym key, derived from the server's secret.

    One key per experiment, so pseudonyms of the same person in two experiments cannot be
    linked; derived rather than stored, so every export (CLI or API) of the experiment gives
    the same pseudonyms for as long as the secret is unchanged.
    """
    message = f"natprog-pseudonym:{experiment_id}".encode()
    return hmac.new(secret.encode(), message, hashlib.sha256).digest()


def pseudonym(key: bytes, value: str) -> str:
    """ "P-" and 12 hex digits of HMAC-SHA256: stable, and not reversible without the key.

    All three kinds of Prolific ID share one namespace, so an ID found in free text (where its
    kind is unknown) gets the same pseudonym as in its own column.
    """
    return "P-" + hmac.new(key, value.encode(), hashlib.sha256).hexdigest()[:12]


class Scrubber:
    """Removes tokens from everything exported and, if asked, replaces Prolific IDs."""

    def __init__(self, tokens: Iterable[str], ids: Iterable[str], key: bytes | None) -> None:
        self.key = key
        self._replace: dict[str, str] = {t: REDACTED_TOKEN for t in tokens if t}
        if key is not None:
            for value in ids:
                if value and len(value) >= MIN_SCRUB_LEN:
                    self._replace[value] = pseudonym(key, value)
        # Longest first, so that an ID containing another is replaced whole.
        alternatives = sorted(self._replace, key=len, reverse=True)
        self._pattern = (
            re.compile("|".join(re.escape(a) for a in alternatives)) if alternatives else None
        )

    def id(self, value: str) -> str:
        """A value known to be a Prolific ID, whatever its length."""
        return self.text(value) if self.key is None else pseudonym(self.key, value)

    def text(self, value: str) -> str:
        if self._pattern is None:
            return value
        return self._pattern.sub(lambda m: self._replace[m.group(0)], value)

    def json(self, value: Any) -> Any:
        """A JSON value with every string scrubbed and every value under an ID key replaced."""
        if isinstance(value, str):
            return self.text(value)
        if isinstance(value, list):
            return [self.json(v) for v in value]
        if isinstance(value, dict):
            out = {}
            for k, v in value.items():
                if k in ID_KEYS and isinstance(v, str):
                    out[self.text(k)] = self.id(v)
                else:
                    out[self.text(k)] = self.json(v)
            return out
        return value


# -- reading the experiment's rows --------------------------------------------------------------
def _rows_query(model: type, experiment_id: str, include_pilot: bool = False) -> Select[Any]:
    table = _table(model)
    columns = [table.c[name] for name in exported_columns(model)]
    if model is Experiment:
        where = table.c.id == experiment_id
    elif model is LibraryEntry:  # the only table without experiment_id: through its chain
        chains = select(Chain.id).where(Chain.experiment_id == experiment_id)
        where = table.c.chain_id.in_(chains)
    else:
        where = table.c.experiment_id == experiment_id
    if not include_pilot:  # pilot sessions and all that is theirs are left out
        pilots = select(StudySession.id).where(
            StudySession.experiment_id == experiment_id, StudySession.pilot.is_(True)
        )
        if model is StudySession:
            where = where & table.c.pilot.is_(False)
        elif model is Participant:
            where = where & table.c.id.not_in(
                select(StudySession.participant_id).where(StudySession.id.in_(pilots))
            )
        elif "session_id" in table.c and model is not Slot:
            where = where & (table.c.session_id.is_(None) | table.c.session_id.not_in(pilots))
    return select(*columns).where(where).order_by(*table.primary_key.columns)


def _stream(db: Session, stmt: Select[Any]) -> Iterator[dict[str, Any]]:
    """Rows as dicts, fetched in chunks: an experiment's events need not fit in memory."""
    result = db.execute(stmt, execution_options={"yield_per": STREAM_ROWS})
    for row in result:
        yield dict(row._mapping)


def _known_ids(db: Session, experiment_id: str) -> set[str]:
    """Every Prolific ID the experiment has seen: participants, and entries without a place
    (entry_wait / entry_no_place events name a PID that never became a participant)."""
    ids: set[str] = set()
    for row in db.execute(
        select(
            Participant.prolific_pid, Participant.study_id, Participant.prolific_session_id
        ).where(Participant.experiment_id == experiment_id)
    ):
        ids.update(row)
    for (payload,) in db.execute(
        select(Event.payload).where(Event.experiment_id == experiment_id),
        execution_options={"yield_per": STREAM_ROWS},
    ):
        _collect_ids(payload, ids)
    return ids


def _collect_ids(value: Any, ids: set[str]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            if k in ID_KEYS and isinstance(v, str):
                ids.add(v)
            else:
                _collect_ids(v, ids)
    elif isinstance(value, list):
        for v in value:
            _collect_ids(v, ids)


def _tokens(db: Session, experiment_id: str) -> list[str]:
    return list(
        db.scalars(select(StudySession.token).where(StudySession.experiment_id == experiment_id))
    )


# -- formatting ---------------------------------------------------------------------------------
def _json_text(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))


def _cell_formatter(model: type, scrub: Scrubber) -> Callable[[str, Any], str]:
    """How each column's values are written: JSON columns as JSON text, times as ISO 8601,
    NULL as an empty cell; Participant's ID columns through the pseudonymiser."""
    table = _table(model)
    json_columns = {c.name for c in table.columns if isinstance(c.type, JSON)}
    id_columns = (
        {"prolific_pid", "study_id", "prolific_session_id"} if model is Participant else set()
    )

    def cell(name: str, value: Any) -> str:
        if value is None:
            return ""
        if name in json_columns:
            return _json_text(scrub.json(value))
        if name in id_columns:
            return scrub.id(value)
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, datetime):
            return value.isoformat()
        if isinstance(value, str):
            return scrub.text(value)
        return str(value)

    return cell


def _write_csv(out: IO[str], model: type, rows: Iterable[dict[str, Any]], scrub: Scrubber) -> int:
    columns = exported_columns(model)
    cell = _cell_formatter(model, scrub)
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    n = 0
    for row in rows:
        writer.writerow([cell(name, row[name]) for name in columns])
        n += 1
    return n


def _event_json(row: dict[str, Any], scrub: Scrubber) -> str:
    data = {
        k: v.isoformat() if isinstance(v, datetime) else v for k, v in row.items() if k != "payload"
    }
    data["payload"] = scrub.json(row["payload"])
    return _json_text(data)


# -- bonuses ------------------------------------------------------------------------------------
def bonus_rows(db: Session, experiment_id: str) -> list[tuple[str, float]]:
    """(raw PID, amount) per completed session: bonus_per_goal × goals built, in cents."""
    config = experiments.config_of(experiments.get(db, experiment_id))
    totals: dict[str, float] = {}
    for pid, built in db.execute(
        select(Participant.prolific_pid, StudySession.built)
        .join(Participant, Participant.id == StudySession.participant_id)
        .where(
            StudySession.experiment_id == experiment_id,
            StudySession.status == SessionStatus.COMPLETED,
            StudySession.pilot.is_(False),
        )
        .order_by(StudySession.id)
    ):
        totals[pid] = totals.get(pid, 0.0) + config.bonus_per_goal * len(built or [])
    return [(pid, round(amount, 2)) for pid, amount in totals.items()]


def bonus_csv_for(
    db: Session, experiment_id: str, pseudonymise: bool = False, secret: str | None = None
) -> str:
    """The bulk-bonus CSV to paste into Prolific (`PID,amount`, no header, zero amounts left
    out). Pseudonymised, it cannot be paid, but it matches the pseudonymised export."""
    rows = bonus_rows(db, experiment_id)
    if pseudonymise:
        key = pseudonym_key(experiment_id, _secret(secret))
        rows = [(pseudonym(key, pid), amount) for pid, amount in rows]
    return prolific.bonus_csv(rows)


# -- the zip ------------------------------------------------------------------------------------
def _secret(secret: str | None) -> str:
    """The server secret pseudonyms are keyed by: the admin token unless one is given.

    Whoever holds the admin token can export the raw IDs anyway, so keying by it gives no
    one a way in that they did not have; pseudonyms change if the token is changed.
    """
    if secret:
        return secret
    from natprog.settings import get_settings

    return get_settings().resolved_admin_token()


@dataclass(frozen=True)
class ExportInfo:
    """What was written, for the CLI's and the API's reports."""

    experiment_id: str
    pseudonymised: bool
    rows: dict[str, int]


def write_zip(
    db: Session,
    experiment_id: str,
    target: IO[bytes],
    pseudonymise: bool = False,
    secret: str | None = None,
    include_pilot: bool = False,
) -> ExportInfo:
    """Write the export of `experiment_id` as a zip to the binary file `target`; pilot
    sessions (and their participants, events, jobs and library entries) only if asked."""
    experiment = experiments.get(db, experiment_id)  # NotFound before anything is written
    key = pseudonym_key(experiment_id, _secret(secret)) if pseudonymise else None
    ids = _known_ids(db, experiment_id) if pseudonymise else set()
    scrub = Scrubber(_tokens(db, experiment_id), ids, key)
    counts: dict[str, int] = {}
    with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for model in MODELS:
            name = _table(model).name
            with zf.open(f"{name}.csv", "w") as raw, _text(raw) as out:
                rows = _stream(db, _rows_query(model, experiment_id, include_pilot))
                counts[name] = _write_csv(out, model, rows, scrub)
        with zf.open("events.jsonl", "w") as raw, _text(raw) as out:
            for row in _stream(db, _rows_query(Event, experiment_id, include_pilot)):
                out.write(_event_json(row, scrub) + "\n")
        config = scrub.json(experiment.config)
        zf.writestr("config.json", json.dumps(config, indent=2, ensure_ascii=False) + "\n")
        bonus = bonus_csv_for(db, experiment_id, pseudonymise, secret)
        zf.writestr("bonus.csv", bonus)
        info = ExportInfo(experiment_id, pseudonymise, counts)
        zf.writestr("README.md", readme(experiment, info))
    return info


def _text(raw: IO[bytes]) -> io.TextIOWrapper:
    # newline="" so that the csv module's line endings are written as they are.
    return io.TextIOWrapper(raw, encoding="utf-8", newline="")


def export_zip(
    db: Session,
    experiment_id: str,
    pseudonymise: bool = False,
    secret: str | None = None,
    include_pilot: bool = False,
) -> bytes:
    """The export as bytes, for the admin API's download."""
    buffer = io.BytesIO()
    write_zip(db, experiment_id, buffer, pseudonymise, secret, include_pilot)
    return buffer.getvalue()


def write_export(
    db: Session,
    experiment_id: str,
    path: Path,
    pseudonymise: bool = False,
    secret: str | None = None,
) -> ExportInfo:
    """Write the export to `path` through a temporary file, so that a failed export never
    leaves a truncated zip that looks like a finished one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as target:
            info = write_zip(db, experiment_id, target, pseudonymise, secret)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return info


# -- README -------------------------------------------------------------------------------------
def _type_name(column: Any) -> str:
    if isinstance(column.type, UTCDateTime):
        return "timestamp (ISO 8601, UTC)"
    if isinstance(column.type, JSON):
        return "JSON"
    try:
        python_type = column.type.python_type
    except NotImplementedError:
        return str(column.type).lower()
    return {int: "integer", float: "number", str: "text", bool: "true/false"}.get(
        python_type, python_type.__name__
    )


def _rows(n: int) -> str:
    return f"{n} row" if n == 1 else f"{n} rows"


def readme(experiment: Experiment, info: ExportInfo) -> str:
    """The zip's README: what each file is and what every exported column means."""
    variant = (
        "pseudonymised: every Prolific ID (PID, study ID, Prolific session ID) is replaced by a "
        "pseudonym `P-` + 12 hex digits, the same for the same ID in every export of this "
        "experiment and not reversible without the server's key. IDs are replaced in their "
        "columns, in payloads and in free text (IDs shorter than "
        f"{MIN_SCRUB_LEN} characters only where they are known to be IDs)."
        if info.pseudonymised
        else "with Prolific IDs: this export contains personal data; share the "
        "pseudonymised one (`--pseudonymise`) instead."
    )
    lines = [
        f"# Export of experiment {experiment.id}: {experiment.name}",
        "",
        f"Exported {utcnow().isoformat(timespec='seconds')}; status {experiment.status}; {variant}",
        "",
        "Session tokens are credentials and are never exported: the `token` column of "
        "`sessions` is left out.",
        "",
        "## Files",
        "",
        "- `<table>.csv`: one per table below, with this experiment's rows only, oldest first. "
        "Empty cell = NULL; JSON columns hold JSON text; times are ISO 8601 in UTC.",
        "- `events.jsonl`: the events again, one JSON object per line, payloads as objects.",
        "- `config.json`: the experiment's configuration (also `experiments.csv`, `config`).",
        "- `bonus.csv`: Prolific's bulk-bonus format, `PID,amount` without a header: "
        "bonus_per_goal × goals built, for each completed session with a bonus above zero.",
        "",
    ]
    for model in MODELS:
        table = _table(model)
        described = DESCRIPTIONS.get(table.name, {})
        lines += [
            f"## {table.name}.csv ({_rows(info.rows.get(table.name, 0))})",
            "",
            described.get("__table__", UNDESCRIBED),
            "",
            "| column | type | description |",
            "| --- | --- | --- |",
        ]
        for name in exported_columns(model):
            column = table.c[name]
            description = described.get(name, UNDESCRIBED)
            lines.append(f"| `{name}` | {_type_name(column)} | {description} |")
        lines.append("")
    return "\n".join(lines)
