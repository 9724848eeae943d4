"""Every amount a participant or experimenter sees is in the currency Prolific pays in
(NATPROG_PROLIFIC_CURRENCY), never a hard-coded `$`."""

from __future__ import annotations

import pytest

from natprog.db import make_engine, session_factory
from natprog.settings import get_settings
from natprog.study.config import DEFAULT_CONSENT_TEXT, ExperimentConfig
from natprog.study.experiments import assignment, lifecycle
from natprog.study.export.archive import export_zip
from natprog.study.money import money
from natprog.study.sessions import access, views
from tests.dbs import backends, fresh_database
from tests.study.export.test_export import unzip


@pytest.fixture
def currency(monkeypatch):
    """Sets NATPROG_PROLIFIC_CURRENCY for the test (the settings are cached per process)."""

    def set_to(value: str) -> None:
        monkeypatch.setenv("NATPROG_PROLIFIC_CURRENCY", value)
        get_settings.cache_clear()

    yield set_to
    get_settings.cache_clear()


def test_money_writes_the_currencys_symbol() -> None:
    assert money(0.4, "GBP") == "£0.40"
    assert money(2.4, "USD") == "$2.40"
    assert money(None, "GBP") == "?"


@pytest.mark.parametrize(("code", "symbol"), [("GBP", "£"), ("USD", "$")])
def test_the_consent_text_shows_the_bonus_in_the_setting_currency(currency, code, symbol):
    currency(code)
    config = ExperimentConfig(bonus_per_goal=0.4, goals_per_generation=6)
    text = views.fill(DEFAULT_CONSENT_TEXT + "\nPaid in {currency}.", config)
    assert f"a bonus of **{symbol}0.40**" in text
    assert f"(up to {symbol}2.40)" in text
    assert f"Paid in {code}." in text
    other = "$" if symbol == "£" else "£"
    assert other not in text


@pytest.fixture(params=backends())
def database(request, tmp_path):
    yield from fresh_database(request.param, tmp_path)


def test_the_session_view_and_export_readme_use_the_currency(database, currency) -> None:
    currency("GBP")
    engine = make_engine(database)
    with session_factory(engine)() as db:
        experiment = lifecycle.create(db, ExperimentConfig(conditions=["dp"], generations=1))
        lifecycle.launch(db, experiment, 1)
        entry = assignment.enter(db, experiment.id, "pid1", "study", "s-1")
        db.commit()
        view = views.view(db, access.by_token(db, entry.token))
        assert view.currency == "GBP"
        assert "£0.40" in view.consent_text and "$" not in view.consent_text
        readme = unzip(export_zip(db, experiment.id))["README.md"]
        assert "in GBP (NATPROG_PROLIFIC_CURRENCY" in readme and "£0.40" in readme
    engine.dispose()
