"""`natprog migrate` and `natprog serve`: running the study server."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from natprog.cli.common import app, stdout

REPO = Path(__file__).resolve().parents[3]
DEMO_CONFIG = {
    "name": "Demo: DP vs DS vs NP",
    "conditions": ["dp", "ds", "np"],
    "generations": 12,
    "session_minutes": 10,
    "r": 0.5,
    "completion_code": "DEMODONE",
    "no_place_code": "DEMOFULL",
}


def alembic_ini() -> Path:
    """alembic.ini: $ALEMBIC_CONFIG, the working directory's, or the repository's."""
    for candidate in (os.environ.get("ALEMBIC_CONFIG"), "alembic.ini", REPO / "alembic.ini"):
        if candidate and Path(candidate).is_file():
            return Path(candidate).resolve()
    raise ValueError("alembic.ini not found: run from the repository root or set ALEMBIC_CONFIG")


def migrate(database_url: str) -> None:
    from alembic import command
    from alembic.config import Config

    config = Config(str(alembic_ini()))
    config.attributes["database_url"] = database_url
    command.upgrade(config, "head")


@app.command("migrate")
def migrate_command() -> None:
    """Bring the database named by DATABASE_URL up to the latest schema."""
    from natprog.settings import get_settings

    url = get_settings().database_url
    migrate(url)
    stdout().print(f"database migrated: {_redact(url)}")


def _redact(url: str) -> str:
    if "@" in url and "://" in url:
        scheme, rest = url.split("://", 1)
        return f"{scheme}://…@{rest.split('@', 1)[1]}"
    return url


def _demo_experiment(base_url: str) -> None:
    """On an empty database, a launched demo experiment so the app can be tried at once."""
    from sqlalchemy import select

    from natprog.db import make_engine, session_factory
    from natprog.db.models import Experiment
    from natprog.settings import get_settings
    from natprog.study import experiments
    from natprog.study.config import ExperimentConfig

    settings = get_settings()
    engine = make_engine(settings.database_url)
    with session_factory(engine)() as db:
        experiment = db.scalars(select(Experiment).order_by(Experiment.created_at)).first()
        if experiment is None:
            experiment = experiments.create(db, ExperimentConfig.model_validate(DEMO_CONFIG))
            experiments.launch(db, experiment, 1)
            stdout().print(f"created demo experiment {experiment.id} with 1 batch")
        token = settings.resolved_admin_token()
        base = base_url.rstrip("/")
        # Plain prints: URLs must stay on one line to be copied, whatever the terminal width.
        print(f"admin token:     {token}")
        print(f"admin console:   {base}/admin")
        print(
            f"participant URL: {base}/study/{experiment.id}"
            "?PROLIFIC_PID=demo1&STUDY_ID=demo&SESSION_ID=demo1"
        )
        print(f"API docs:        {base}/docs", flush=True)
    engine.dispose()


@app.command("serve")
def serve_command(
    host: Annotated[str, typer.Option("--host", help="Interface to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on.")] = 8000,
    run_migrations: Annotated[
        bool, typer.Option("--migrate", help="Migrate the database before starting.")
    ] = False,
    demo: Annotated[
        bool,
        typer.Option("--demo", help="Create a demo experiment when there is none; print URLs."),
    ] = False,
) -> None:
    """Start the study server (API and, when built, the web app)."""
    import uvicorn

    from natprog.api.main import create_app
    from natprog.settings import get_settings

    settings = get_settings()
    if run_migrations:
        migrate(settings.database_url)
    if demo:
        explicit = "NATPROG_PUBLIC_URL" in os.environ
        _demo_experiment(settings.public_base_url if explicit else f"http://{host}:{port}")
    uvicorn.run(create_app(settings), host=host, port=port, log_level="info")
