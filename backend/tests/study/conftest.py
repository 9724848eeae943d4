"""Fixtures shared by the export tests: the populated study (on every configured database)
and a database session on it. A module that needs another study (test_export.py: one SQLite
file) defines its own `study` fixture, which overrides this one."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from sqlalchemy.orm import Session

from natprog.db import make_engine, session_factory
from tests.dbs import backends, fresh_database
from tests.study.study_db import Study, populate


@pytest.fixture(scope="module", params=backends())
def study(request, tmp_path_factory) -> Iterator[Study]:
    for url in fresh_database(request.param, tmp_path_factory.mktemp(request.param)):
        yield populate(url)


@pytest.fixture
def db(study) -> Iterator[Session]:
    engine = make_engine(study.url)
    with session_factory(engine)() as session:
        yield session
    engine.dispose()
