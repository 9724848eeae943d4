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
    from decimal import Decimal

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

    return views.status(db, get_settings(), experiment_id).model_dump()


def _show_status(data: dict[str, Any]) -> None:
    echo(f"Prolific study {data['study_id']}: {data['status']}")
    echo(f"places: {data['places']} (open slots now: {data['open_slots']})")
    echo(f"webhook: {'subscribed' if data['webhook'] else 'none (polling only)'}")
    subs = ", ".join(f"{n} {s}" for s, n in sorted(data["submissions"].items())) or "none yet"
    echo(f"submissions: {subs}")
    cur = data["currency"]
    rate = (
        f"reward: {_money(data['reward'], cur)} for {data['estimated_minutes']} min = "
        f"{_money(data['hourly'], cur)} an hour (Prolific's minimum "
        f"{_money(data['minimum_hourly'], cur)})"
    )
    if data["real_hourly"] is not None:
        rate += (
            f"; median real duration {data['median_minutes']} min = "
            f"{_money(data['real_hourly'], cur)} an hour"
        )
    echo(rate)
    if data["under_minimum"]:
        echo(
            "warning: on the median real duration the study pays under Prolific's minimum; "
            "Prolific will ask for adjustment payments: raise the reward or the estimate"
        )


@prolific_app.command("publish")
def publish_command(
    experiment_id: IdArg,
    draft: Annotated[bool, typer.Option("--draft", help="Create the draft only.")] = False,
    dry_run: Annotated[
        bool,
        typer.Option("--dry-run", help="Print the study and its cost; create nothing."),
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Create the Prolific study (draft) for a live experiment, then publish it. A reward
    under Prolific's minimum hourly rate is refused before Prolific is asked."""
    from natprog.prolific import publish
    from natprog.settings import get_settings

    if dry_run:
        with database(read_only=True) as db:
            plan = publish.dry_run(db, get_settings(), experiment_id)
        if as_json:
            print_json(plan)
            return
        _show_plan(plan)
        return
    with prolific() as (db, client):
        publish.publish(db, client, get_settings(), experiment_id, draft, _actor())
        data = _status(db, experiment_id)
    if as_json:
        print_json(data)
        return
    _show_status(data)
    if draft:
        echo(f"a draft: check it on Prolific, then run natprog prolific publish {experiment_id}")


def _show_plan(plan: dict[str, Any]) -> None:
    study, cost = plan["study"], plan["cost"]
    cur = cost["currency"]
    echo("would create on Prolific (nothing was sent):")
    for key in (
        "name",
        "internal_name",
        "external_study_url",
        "total_available_places",
        "estimated_completion_time",
        "maximum_allowed_time",
        "reward",
        "project",
    ):
        if key in study:
            echo(f"  {key}: {study[key]}")
    for code in study["completion_codes"]:
        echo(f"  completion code {code['code']} ({code['code_type']}): {code['actions']}")
    echo(
        f"reward {_money(cost['reward'], cur)} = {_money(cost['hourly'], cur)} an hour "
        f"(Prolific's minimum {_money(cost['minimum_hourly'], cur)})"
    )
    echo(
        f"cost for {cost['places']} places: rewards {_money(cost['rewards'], cur)} + fee "
        f"{_money(cost['fees'], cur)} + VAT {_money(cost['vat'], cur)} = "
        f"{_money(cost['total'], cur)} (an estimate: Prolific shows its own before publishing)"
    )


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
        data = views.sync_result(sync.sync(db, client, experiment_id)).model_dump()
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
        asked = sync.approve(db, client, experiment_id, _actor())
    echo(
        f"asked Prolific to approve {asked} submissions (Prolific approves them shortly: the "
        "next sync confirms each one, and asks again for any still awaiting review)"
    )


@prolific_app.command("exclude")
def exclude_command(
    experiment_id: IdArg,
    session_id: Annotated[int, typer.Argument(help="The session to exclude.")],
    reject: Annotated[
        str | None,
        typer.Option(
            "--reject",
            help="Reject it on Prolific with this message to the participant (100+ characters).",
        ),
    ] = None,
    category: Annotated[
        str, typer.Option("--category", help="Prolific's rejection category (with --reject).")
    ] = "OTHER",
    ask_return: Annotated[
        bool, typer.Option("--return", help="Ask the participant to return the study (default).")
    ] = False,
    reason: Annotated[str, typer.Option("--reason", help="The return reason.")] = "",
    undo: Annotated[bool, typer.Option("--undo", help="Allow its approval again.")] = False,
) -> None:
    """Exclude a session: never approved nor bonused; Prolific is asked to reject it (with
    --reject MESSAGE) or to ask for a return (--return), once it awaits review."""
    from natprog.db.unit_of_work import step
    from natprog.prolific import review

    if reject is not None and ask_return:
        raise ValueError("choose one of --reject MESSAGE and --return")
    action = "reject" if reject is not None else "return"
    with database() as db, step(db, "exclude the session"):
        review.exclude(
            db, experiment_id, session_id, not undo, action, reject or reason, category, _actor()
        )
    if undo:
        echo(f"session {session_id} may be approved again")
        return
    how = "rejected" if action == "reject" else "asked to return the study"
    echo(f"session {session_id} excluded: it will be {how} on Prolific at the next sync")


def _actor() -> str:
    """Who asked, for the event log: the CLI and the account it runs as."""
    import getpass

    try:
        return f"cli ({getpass.getuser()})"
    except (KeyError, OSError):
        return "cli"


def _money(value: Decimal | float | None, currency: str) -> str:
    from natprog.study.money import money

    return money(value, currency)


@prolific_app.command("pay")
def pay_command(
    experiment_id: IdArg,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Show what would be paid, pay nothing.")
    ] = False,
    yes: Annotated[bool, typer.Option("--yes", help="Pay without asking.")] = False,
    reconcile: Annotated[
        str | None,
        typer.Option(
            "--reconcile",
            metavar="BULK",
            help="Settle an uncertain bulk after checking on Prolific (with --paid/--not-paid).",
        ),
    ] = None,
    paid_flag: Annotated[
        bool | None,
        typer.Option("--paid/--not-paid", help="What Prolific shows for the bulk (--reconcile)."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Pay each completed session's bonus through Prolific's bulk bonus API, at most once.

    Shows the total with Prolific's fees and VAT first. Each bulk's pay request is sent once:
    if its answer is lost the bulk is uncertain, and nothing more is paid until you check on
    Prolific and run --reconcile BULK --paid or --not-paid (the refusal says what to check)."""
    from natprog.db.unit_of_work import step
    from natprog.prolific import payments, views
    from natprog.settings import get_settings

    currency = get_settings().prolific_currency
    if reconcile is not None:
        if paid_flag is None:
            raise ValueError("--reconcile needs --paid or --not-paid: what Prolific shows")
        with database() as db, step(db, "settle the bulk"):
            moved = payments.reconcile(db, experiment_id, reconcile, paid_flag, _actor())
        state = "paid" if paid_flag else "not paid (the next pay run pays it)"
        echo(f"bulk {reconcile}: {moved} payments recorded as {state}")
        return
    if paid_flag is not None:
        raise ValueError("--paid/--not-paid go with --reconcile BULK")
    with prolific() as (db, client):
        preview = views.pay_report(
            payments.preview(db, client, experiment_id, currency, _actor())
        ).model_dump()
        if not as_json or dry_run:
            _show_pay(preview, currency, as_json)
        if preview["unsettled"]:
            raise ValueError("nothing was paid: " + " ".join(preview["unsettled"]))
        if dry_run or not preview["lines"]:
            return
        if not yes and not as_json:
            typer.confirm(f"Pay {_money(preview['total'], currency)} now?", abort=True)
        paid = views.pay_report(
            payments.pay(db, client, experiment_id, currency, _actor())
        ).model_dump()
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
        f"bonuses {_money(data['amount'], currency)} + fees and VAT "
        f"{_money(data['fees'], currency)}"
        f" = {_money(data['total'], currency)}"
    )
