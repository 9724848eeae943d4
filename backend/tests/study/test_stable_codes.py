"""Configs stored before the declined/timed-out/screened-out codes existed show the same codes
on every read, and the migration stores them once (a payable code must never change)."""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from sqlalchemy import text

from natprog.cli.server import alembic_ini
from natprog.db import make_engine
from natprog.study.config import CODE_FIELDS, ExperimentConfig, derived_code
from tests.dbs import PG_ADMIN_URL, backends

NEW_CODES = ("declined_code", "timed_out_code", "screened_out_code")


def old_config() -> dict:
    """A config as stored before today: every field of then, none of the new codes."""
    raw = ExperimentConfig(completion_code="DONE1234", no_place_code="FULL1234").model_dump(
        mode="json"
    )
    for field in NEW_CODES:
        del raw[field]
    return raw


def test_a_stored_config_reads_the_same_codes_every_time() -> None:
    raw = old_config()
    first, second = ExperimentConfig.model_validate(raw), ExperimentConfig.model_validate(raw)
    for field in NEW_CODES:
        assert getattr(first, field) == getattr(second, field) == derived_code("DONE1234", field)
    assert first.completion_code == "DONE1234" and first.no_place_code == "FULL1234"


def test_a_new_config_gets_random_distinct_codes() -> None:
    a, b = ExperimentConfig(), ExperimentConfig()
    assert all(getattr(a, f) != getattr(b, f) for f in CODE_FIELDS)
    assert len({getattr(a, f) for f in CODE_FIELDS}) == len(CODE_FIELDS)


@pytest.fixture(params=backends())
def empty_url(request: pytest.FixtureRequest, tmp_path: Path):
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'natprog.db'}"
        return
    name = f"natprog_test_{uuid.uuid4().hex[:10]}"
    admin = make_engine(PG_ADMIN_URL).execution_options(isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield PG_ADMIN_URL.rsplit("/", 1)[0] + f"/{name}"
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


def test_the_migration_stores_the_missing_codes_once(empty_url: str) -> None:
    cfg = Config(str(alembic_ini()))
    cfg.attributes["database_url"] = empty_url
    command.upgrade(cfg, "c4f1a7d2e8b3")  # the schema before the codes were stored
    no_codes = {k: v for k, v in old_config().items() if k not in CODE_FIELDS}
    engine = make_engine(empty_url)
    insert = text(
        "INSERT INTO experiments (id, name, config, status, created_at) "
        "VALUES (:id, 'old', :config, 'live', '2026-12-14 10:00:00')"
    )
    with engine.begin() as conn:
        conn.execute(insert, {"id": "old", "config": json.dumps(old_config())})
        conn.execute(insert, {"id": "nocodes", "config": json.dumps(no_codes)})
    command.upgrade(cfg, "head")
    with engine.connect() as conn:
        rows = dict(conn.execute(text("SELECT id, config FROM experiments")).all())
    engine.dispose()
    stored = {k: v if isinstance(v, dict) else json.loads(v) for k, v in rows.items()}
    for field in NEW_CODES:
        assert stored["old"][field] == derived_code("DONE1234", field)
    assert stored["old"]["completion_code"] == "DONE1234"
    # Without any code: random ones, stored, so every later read shows the same.
    assert all(isinstance(stored["nocodes"][f], str) for f in CODE_FIELDS)
    read = ExperimentConfig.model_validate(stored["nocodes"])
    assert [getattr(read, f) for f in CODE_FIELDS] == [stored["nocodes"][f] for f in CODE_FIELDS]
