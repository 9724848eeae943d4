"""`natprog prolific …`: publish an experiment on Prolific, sync it, approve, pay bonuses.

They use the server's settings (DATABASE_URL, NATPROG_PROLIFIC_TOKEN, NATPROG_PUBLIC_URL,
NATPROG_PROLIFIC_CURRENCY). Prolific's refusals and outages are one-line errors (exit 2) that
name the request and Prolific's reason.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Annotated, Any

import typer

from natprog.cli.common import JsonOpt, app, print_json
from natprog.cli.study import IdArg, database, echo

if TYPE_CHECKING:
    from sqlalchemy.orm import Session

    from natprog.prolific.client import ProlificClient

prolific_app = typer.Typer(
    help="Run an experiment on Prolific: publish, sync submissions, approve, pay bonuses.",
    no_args_is_help=True,
)
app.add_typer(prolific_app, name="prolific")


@contextmanager
def prolific() -> Iterator[tuple[Session, ProlificClient]]:
    from natprog.prolific.client import ProlificError
    from natprog.prolific.service import make_client
    from natprog.settings import get_settings

    with database() as db:
        client = make_client(get_settings())
        try:
            yield db, client
        except ProlificError as err:
            raise ValueError(err.message) from None
        finally:
            client.close()


def _status(db: Session, experiment_id: str) -> dict[str, Any]:
    from natprog.prolific import views
    from natprog.settings import get_settings

    return views.status(db, get_settings(), experiment_id)


def _show_status(data: dict[str, Any]) -> None:
    echo(f"Prolific study {data['study_id']}: {data['status']}")
    echo(f"places: {data['places']} (open slots now: {data['open_slots']})")
    echo(f"webhook: {'subscribed' if data['webhook'] else 'none (polling only)'}")
    subs = ", ".join(f"{n} {s}" for s, n in sorted(data["submissions"].items())) or "none yet"
    echo(f"submissions: {subs}")


@prolific_app.command("publish")
def publish_command(
    experiment_id: IdArg,
    draft: Annotated[bool, typer.Option("--draft", help="Create the draft only.")] = False,
    as_json: JsonOpt = False,
) -> None:
    """Create the Prolific study (draft) for a live experiment, then publish it."""
    from natprog.prolific import publish
    from natprog.settings import get_settings

    with prolific() as (db, client):
        publish.publish(db, client, get_settings(), experiment_id, draft)
        data = _status(db, experiment_id)
    if as_json:
        print_json(data)
        return
    _show_status(data)
    if draft:
        echo(f"a draft: check it on Prolific, then run natprog prolific publish {experiment_id}")


@prolific_app.command("status")
def status_command(experiment_id: IdArg, as_json: JsonOpt = False) -> None:
    """The study on Prolific as last synced."""
    with database(read_only=True) as db:
        data = _status(db, experiment_id)
    if as_json:
        print_json(data)
    elif data["study_id"] is None:
        echo(f"experiment {experiment_id} is not on Prolific: natprog prolific publish first")
    else:
        _show_status(data)


@prolific_app.command("sync")
def sync_command(experiment_id: IdArg, as_json: JsonOpt = False) -> None:
    """Poll Prolific now: free returned/timed-out/rejected slots, approve, set the places."""
    from natprog.prolific import sync, views

    with prolific() as (db, client):
        data = views.sync_result(sync.sync(db, client, experiment_id))
    if as_json:
        print_json(data)
        return
    echo(
        f"{data['changed']} submissions changed, {len(data['freed_sessions'])} slots freed, "
        f"{data['approved']} approved; places now {data['places']}"
    )


@prolific_app.command("approve")
def approve_command(experiment_id: IdArg) -> None:
    """Approve every completed session awaiting review (not the excluded ones)."""
    from natprog.prolific import sync

    with prolific() as (db, client):
        echo(f"approved {sync.approve(db, client, experiment_id)} submissions")


@prolific_app.command("exclude")
def exclude_command(
    experiment_id: IdArg,
    session_id: Annotated[int, typer.Argument(help="The session to hold back.")],
    undo: Annotated[bool, typer.Option("--undo", help="Allow its approval again.")] = False,
) -> None:
    """Keep a session from being approved on Prolific."""
    from natprog.prolific import sync

    with database() as db:
        sync.exclude(db, experiment_id, session_id, not undo)
    echo(f"session {session_id} {'may be approved again' if undo else 'will not be approved'}")


def _money(value: float | None, currency: str) -> str:
    from natprog.study.money import money

    return money(value, currency)


@prolific_app.command("pay")
def pay_command(
    experiment_id: IdArg,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Show what would be paid, pay nothing.")
    ] = False,
    yes: Annotated[bool, typer.Option("--yes", help="Pay without asking.")] = False,
    as_json: JsonOpt = False,
) -> None:
    """Pay each completed session's bonus through Prolific's bulk bonus API, at most once.

    Shows the total with Prolific's fees first. Safe to run again, or after an interruption:
    what was paid is recorded and never paid again."""
    from natprog.prolific import payments, views
    from natprog.settings import get_settings

    currency = get_settings().prolific_currency
    with prolific() as (db, client):
        preview = views.pay_report(payments.preview(db, client, experiment_id, currency))
        if not as_json or dry_run:
            _show_pay(preview, currency, as_json)
        if dry_run or not preview["lines"]:
            return
        if not yes and not as_json:
            typer.confirm(f"Pay {_money(preview['total'], currency)} now?", abort=True)
        paid = views.pay_report(payments.pay(db, client, experiment_id, currency))
    if as_json:
        print_json(paid)
        return
    echo(f"paid {_money(paid['amount'], currency)} in bonuses ({len(paid['lines'])} sessions)")


def _show_pay(data: dict[str, Any], currency: str, as_json: bool) -> None:
    if as_json:
        print_json(data)
        return
    if data["paid_before"]:
        echo(f"already paid: {_money(data['paid_before'], currency)}")
    if not data["lines"]:
        echo("nothing to pay")
        return
    for line in data["lines"]:
        echo(
            f"  session {line['session_id']:>5}  {line['prolific_pid']:<26}"
            f"{_money(line['amount'], currency):>9}  {line['status']}"
        )
    echo(
        f"bonuses {_money(data['amount'], currency)} + fees {_money(data['fees'], currency)}"
        f" = {_money(data['total'], currency)}"
    )
