"""`natprog experiment …`, `natprog export` and `natprog bonus`: the experimenter's commands.

They work on the database named by DATABASE_URL, the server's own, and refuse one that has not
been migrated (a fresh SQLite path would otherwise become an empty file that every command
then fails on with a confusing "no such table"). The study layer's errors — unknown
experiment, a status change that is not allowed — become one-line errors with exit code 2.

SQLAlchemy and the study layer are imported inside the commands, so that `natprog context` and
the other research commands do not pay for them at start-up.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from natprog.cli.common import JsonOpt, app, plural, print_json
from natprog.cli.config_file import load_config

if TYPE_CHECKING:
    from sqlalchemy.engine import Engine
    from sqlalchemy.orm import Session

    from natprog.db.models import Experiment

experiment_app = typer.Typer(
    help="Create, launch, pause, resume and watch study experiments.", no_args_is_help=True
)
app.add_typer(experiment_app, name="experiment")

MIGRATE_HINT = "run natprog migrate first"
SLOT_MARKS = {"open": ".", "leased": "L", "completed": "#"}

IdArg = Annotated[str, typer.Argument(help="The experiment's ID.", show_default=False)]
PseudonymiseOpt = Annotated[
    bool,
    typer.Option(
        "--pseudonymise",
        "--pseudonymize",
        help="Replace Prolific IDs with stable pseudonyms (the personal-data-free variant).",
    ),
]


def echo(line: str = "") -> None:
    # Plain output, never wrapped: URLs must stay copy-pasteable whatever the terminal width.
    typer.echo(line)


# -- the database -------------------------------------------------------------------------------
def _shown(url: str) -> str:
    from sqlalchemy.engine import make_url

    return make_url(url).render_as_string(hide_password=True)


def _sqlite_file(url: str) -> Path | None:
    if not url.startswith("sqlite"):
        return None
    path = url.split("///", 1)[-1] if "///" in url else ""
    return None if path in ("", ":memory:") else Path(path)


def _require_migrated(engine: Engine, url: str) -> None:
    from sqlalchemy import inspect, text
    from sqlalchemy.exc import OperationalError

    try:
        with engine.connect() as conn:
            migrated = inspect(conn).has_table("alembic_version") and (
                conn.execute(text("SELECT version_num FROM alembic_version")).first() is not None
            )
    except OperationalError as err:
        reason = " ".join(str(err.orig).split()) if err.orig is not None else str(err)
        raise ValueError(f"cannot open the database {_shown(url)}: {reason}") from None
    if not migrated:
        raise ValueError(f"the database {_shown(url)} has not been migrated: {MIGRATE_HINT}")


@contextmanager
def database(read_only: bool = False) -> Iterator[Session]:
    """A session on DATABASE_URL's database, after checking it has been migrated.

    `read_only` (exports, status): on SQLite it reads a snapshot without taking the write
    lock, so exporting during a live study never holds participants up."""
    from natprog.db import make_engine, session_factory
    from natprog.settings import get_settings
    from natprog.study.errors import StudyError

    url = get_settings().database_url
    path = _sqlite_file(url)
    if path is not None and not path.is_file():  # checked first: the engine would create it
        raise ValueError(f"no database at {path}: {MIGRATE_HINT}")
    engine = make_engine(url, read_only=read_only)
    try:
        _require_migrated(engine, url)
        with session_factory(engine)() as db:
            try:
                yield db
            except StudyError as err:
                raise ValueError(err.message) from None
    finally:
        engine.dispose()


def _urls(experiment_id: str) -> dict[str, str]:
    from natprog.settings import get_settings
    from natprog.study.prolific_formats import participant_url
    from natprog.study.public_url import cli_base

    base, note, warning = cli_base(get_settings())
    if note:
        typer.echo(f"note: {note}", err=True)
    if warning:
        typer.echo(f"warning: {warning}", err=True)
    return {
        "participant_url": participant_url(base, experiment_id),
        "admin_url": f"{base}/admin/experiments/{experiment_id}",
    }


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ValueError(f"cannot write {path}: {err.strerror or err}") from None


# -- natprog experiment … -----------------------------------------------------------------------
@experiment_app.command("create")
def create_command(
    config: Annotated[
        Path,
        typer.Option("--config", help="Experiment settings, JSON or YAML.", show_default=False),
    ],
    as_json: JsonOpt = False,
) -> None:
    """Create an experiment (as a draft) from a config file; print its URLs."""
    from natprog.db.unit_of_work import step
    from natprog.study.experiments import lifecycle

    settings = load_config(config)
    with database() as db, step(db, "create the experiment"):
        experiment = lifecycle.create(db, settings)
    data = {"id": experiment.id, "name": experiment.name, "status": experiment.status}
    data.update(_urls(experiment.id))
    if as_json:
        print_json(data)
        return
    echo(f"created experiment {experiment.id} ({experiment.name}): {experiment.status}")
    echo(f"participant URL: {data['participant_url']}")
    echo(f"admin URL:       {data['admin_url']}")
    echo(f"next: natprog experiment launch {experiment.id} --batches N")


def require_runnable(experiment: Experiment) -> None:
    """A ValueError (one line, exit 2) when the server's settings cannot run the
    experiment's proposer: its searches would silently run another (`cannot_run`)."""
    from natprog.planning.proposers import cannot_run
    from natprog.settings import get_settings
    from natprog.study.experiments import lifecycle

    config = lifecycle.config_of(experiment)
    problem = cannot_run(
        config.proposer, embeddings=get_settings().embeddings, systems=config.conditions
    )
    if problem:
        raise ValueError(f"experiment {experiment.id} cannot run on this server: {problem}")


@experiment_app.command("launch")
def launch_command(
    experiment_id: IdArg,
    batches: Annotated[
        int, typer.Option("--batches", help="Batches to add (one chain per condition).")
    ],
    conditions: Annotated[
        str | None,
        typer.Option(
            "--conditions",
            help="These batches' own condition set, e.g. ds,np (default: all the experiment's).",
        ),
    ] = None,
    draft: Annotated[
        bool, typer.Option("--draft", help="Keep a draft a draft (to pilot it first).")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Add batches of seed-matched chains and make the experiment live."""
    from natprog.db.unit_of_work import step
    from natprog.study.experiments import lifecycle

    chosen = None if conditions is None else [c.strip().lower() for c in conditions.split(",")]
    with database() as db, step(db, "launch the batches"):
        experiment = lifecycle.get(db, experiment_id)
        require_runnable(experiment)
        added = lifecycle.launch(db, experiment, batches, chosen, live=not draft)
        config = lifecycle.config_of(experiment)
        status = experiment.status
    chains = len(added) * len(chosen or config.conditions)
    indices = [b.index for b in added]
    if as_json:
        print_json({"id": experiment_id, "status": status, "batches": indices, "chains": chains})
        return
    span = str(indices[0]) if len(indices) == 1 else f"{indices[0]}–{indices[-1]}"
    echo(
        f"experiment {experiment_id}: launched batch {span} "
        f"({plural(chains, 'chain')}, {plural(chains * config.generations, 'slot')}); {status}"
    )


def _set_status(experiment_id: str, status: str) -> None:
    from natprog.db.unit_of_work import step
    from natprog.study.experiments import lifecycle

    with database() as db, step(db, "set the status"):
        experiment = lifecycle.get(db, experiment_id)
        previous = experiment.status
        if status == "live":
            require_runnable(experiment)
        lifecycle.set_status(db, experiment, status)
    echo(f"experiment {experiment_id}: {previous} → {status}")


@experiment_app.command("pause")
def pause_command(experiment_id: IdArg) -> None:
    """Stop new participants from entering (those in a session carry on)."""
    _set_status(experiment_id, "paused")


@experiment_app.command("resume")
def resume_command(experiment_id: IdArg) -> None:
    """Take participants again after a pause."""
    _set_status(experiment_id, "live")


@experiment_app.command("finish")
def finish_command(experiment_id: IdArg) -> None:
    """Close the experiment for good: no new participants, no new batches."""
    _set_status(experiment_id, "finished")


@experiment_app.command("list")
def list_command(as_json: JsonOpt = False) -> None:
    """Every experiment, newest last, with its progress."""
    from sqlalchemy import func, select

    from natprog.db.models import Batch, Experiment, StudySession
    from natprog.states import SessionStatus

    with database(read_only=True) as db:
        rows: list[dict[str, Any]] = []
        for experiment in db.scalars(select(Experiment).order_by(Experiment.created_at)):
            batches = db.scalar(
                select(func.count(Batch.id)).where(Batch.experiment_id == experiment.id)
            )
            sessions = dict(
                db.execute(
                    select(StudySession.status, func.count())
                    .where(StudySession.experiment_id == experiment.id)
                    .group_by(StudySession.status)
                ).all()
            )
            rows.append(
                {
                    "id": experiment.id,
                    "name": experiment.name,
                    "status": experiment.status,
                    "created_at": experiment.created_at.isoformat(),
                    "batches": batches or 0,
                    "sessions": {
                        s.value: sessions.get(s, 0)
                        for s in (SessionStatus.ACTIVE, SessionStatus.COMPLETED)
                    },
                }
            )
    if as_json:
        print_json({"experiments": rows})
        return
    if not rows:
        echo("no experiments: create one with natprog experiment create --config FILE")
        return
    echo(f"{'id':<12} {'status':<9} {'batches':>7} {'active':>6} {'done':>6}  name")
    for r in rows:
        s = r["sessions"]
        echo(
            f"{r['id']:<12} {r['status']:<9} {r['batches']:>7} {s['active']:>6} "
            f"{s['completed']:>6}  {r['name']}"
        )


def grid_lines(grid: dict[str, Any]) -> list[str]:
    """status_grid as text: a row per chain, a column per generation, one mark per slot."""
    experiment, counts = grid["experiment"], grid["counts"]
    generations = max((len(c["slots"]) for c in grid["chains"]), default=0)
    lines = [
        f"experiment {experiment['id']} ({experiment['name']}): {experiment['status']}",
        f"slots: {counts['open']} open, {counts['leased']} leased, "
        f"{counts['completed']} completed   "
        + "  ".join(f"{mark} {state}" for state, mark in SLOT_MARKS.items()),
    ]
    if not grid["chains"]:
        return [*lines, f"no batches yet: natprog experiment launch {experiment['id']} --batches N"]
    lines.append("")
    label = f"{'batch':>5} {'cond':<4}  "
    if generations >= 10:
        lines.append(
            " " * len(label) + "".join(str(g // 10 or " ") for g in range(1, generations + 1))
        )
    lines.append(label + "".join(str(g % 10) for g in range(1, generations + 1)))
    for chain in grid["chains"]:
        marks = "".join(SLOT_MARKS.get(s["status"], "?") for s in chain["slots"])
        lines.append(f"{chain['batch']:>5} {chain['condition']:<4}  {marks}")
    if grid["active"]:
        lines += ["", "active sessions:"]
        for a in grid["active"]:
            left = "" if a["seconds_left"] is None else f", {a['seconds_left']:.0f} s left"
            lines.append(
                f"  session {a['session_id']} ({a['prolific_pid']}): chain {a['chain_id']} "
                f"generation {a['generation']} {a['condition']}, {a['phase']}, "
                f"{plural(a['built'], 'goal')} built{left}, "
                f"seen {a['last_seen_seconds']:.0f} s ago"
            )
    return lines


@experiment_app.command("status")
def status_command(experiment_id: IdArg, as_json: JsonOpt = False) -> None:
    """Chains × generations with each slot's state, and the sessions running now."""
    from natprog.study.experiments import lifecycle

    with database(read_only=True) as db:
        # As the API answers it (GET …/grid), so that --json prints the same.
        grid = lifecycle.status_grid(db, lifecycle.get(db, experiment_id)).model_dump(mode="json")
    if as_json:
        print_json(grid)
        return
    for line in grid_lines(grid):
        echo(line)


# -- natprog export / bonus ---------------------------------------------------------------------
OutOpt = Annotated[Path, typer.Option("--out", help="File to write.", show_default=False)]


@app.command("export")
def export_command(
    experiment_id: IdArg,
    out: OutOpt,
    pseudonymise: PseudonymiseOpt = False,
    include_pilot: Annotated[
        bool, typer.Option("--include-pilot", help="Add the experimenter's pilot sessions.")
    ] = False,
) -> None:
    """Write an experiment's data as a zip: a CSV per table, events.jsonl, config, README,
    bonus.csv (pilot sessions left out unless --include-pilot)."""
    from natprog.study.export.archive import write_export

    with database(read_only=True) as db:
        try:
            info = write_export(db, experiment_id, out, pseudonymise, include_pilot=include_pilot)
        except OSError as err:
            raise ValueError(f"cannot write {out}: {err.strerror or err}") from None
    rows = info.rows
    variant = "pseudonymised" if pseudonymise else "with Prolific IDs"
    echo(
        f"wrote {out} ({variant}): {plural(rows['participants'], 'participant')}, "
        f"{plural(rows['sessions'], 'session')}, {plural(rows['events'], 'event')}"
    )


@app.command("bonus")
def bonus_command(experiment_id: IdArg, out: OutOpt, pseudonymise: PseudonymiseOpt = False) -> None:
    """Write the bonuses in Prolific's bulk format (PID,amount): bonus per goal × goals built."""
    from natprog.study.export.archive import bonus_csv_for

    with database(read_only=True) as db:
        text = bonus_csv_for(db, experiment_id, pseudonymise)
    _write_text(out, text)
    amounts = [float(line.rsplit(",", 1)[1]) for line in text.splitlines()]
    echo(f"wrote {out}: {plural(len(amounts), 'participant')} to pay, {sum(amounts):.2f} in total")
