"""`natprog prolific …` against the fake Prolific and a migrated SQLite database."""

from __future__ import annotations

import json
import shlex

import pytest

from natprog.cli import main
from natprog.settings import get_settings
from tests.prolific.fake_prolific import TOKEN, State
from tests.study.study_db import migrated_sqlite


@pytest.fixture
def env(tmp_path, monkeypatch, fake):
    fake.state.__dict__.update(State().__dict__)
    monkeypatch.setenv("DATABASE_URL", migrated_sqlite(tmp_path))
    monkeypatch.setenv("NATPROG_PUBLIC_URL", "https://study.example.org")
    monkeypatch.setenv("NATPROG_ADMIN_TOKEN", "t")
    monkeypatch.setenv("NATPROG_PROLIFIC_TOKEN", TOKEN)
    monkeypatch.setenv("NATPROG_PROLIFIC_API_URL", fake.url)
    monkeypatch.setenv("NATPROG_PROLIFIC_BACKOFF", "0.01")
    monkeypatch.setenv("NATPROG_PROLIFIC_CURRENCY", "USD")
    get_settings.cache_clear()
    yield tmp_path
    get_settings.cache_clear()


def run(capsys, command: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main(shlex.split(command))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_publish_sync_and_pay_from_the_command_line(env, capsys, fake) -> None:
    config = env / "config.json"
    config.write_text(json.dumps({"name": "cli", "conditions": ["np"], "generations": 1}))
    code, out, _ = run(capsys, f"experiment create --config {config} --json")
    exp = json.loads(out)["id"]
    code, out, err = run(capsys, f"prolific publish {exp}")
    assert code == 2 and "launch it first" in err
    assert run(capsys, f"experiment launch {exp} --batches 2")[0] == 0
    code, out, err = run(capsys, f"prolific publish {exp} --draft")
    assert code == 0, err
    assert "UNPUBLISHED" in out and "places: 2" in out and "a draft" in out
    code, out, err = run(capsys, f"prolific publish {exp}")
    assert code == 0 and "ACTIVE" in out, err
    [study] = fake.state.studies.values()
    assert study["external_study_url"].startswith(f"https://study.example.org/study/{exp}?")
    code, out, _ = run(capsys, f"prolific sync {exp}")
    assert code == 0 and "places now 2" in out
    code, out, _ = run(capsys, f"prolific pay {exp} --dry-run")
    assert code == 0 and out.strip() == "nothing to pay"


def test_prolific_off_and_unreachable_are_one_line_errors(env, capsys, monkeypatch) -> None:
    monkeypatch.setenv("NATPROG_PROLIFIC_TOKEN", "")
    get_settings.cache_clear()
    code, _, err = run(capsys, "prolific sync nope")
    assert code == 2 and "NATPROG_PROLIFIC_TOKEN" in err and len(err.splitlines()) == 1
    monkeypatch.setenv("NATPROG_PROLIFIC_TOKEN", "wrong")
    get_settings.cache_clear()
    config = env / "c.json"
    config.write_text(json.dumps({"name": "cli", "conditions": ["np"], "generations": 1}))
    exp = json.loads(run(capsys, f"experiment create --config {config} --json")[1])["id"]
    run(capsys, f"experiment launch {exp} --batches 1")
    code, _, err = run(capsys, f"prolific publish {exp}")
    assert code == 2 and "Prolific refused POST /api/v1/studies/ (401)" in err
