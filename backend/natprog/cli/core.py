"""`natprog context`, `solve`, `run-dp` and `teach-dp`: the research core from the shell."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from natprog.cli.common import (
    DEFAULT_PROPOSER,
    DEFAULT_TIMEOUT,
    EXIT_CANCELLED,
    EXIT_NEGATIVE,
    JsonOpt,
    ProgramOpt,
    ProposerName,
    ROpt,
    SeedOpt,
    SystemName,
    app,
    ctrl_c_cancels,
    hint_similarity,
    plan_tree,
    plural,
    print_json,
    program_steps,
    save,
    spinner,
    state_lines,
    stderr,
    stdout,
)
from natprog.craftlite import CRAFTABLE, State, context, require_craftable
from natprog.planning.result import PlanResult
from natprog.planning.search import solve as plan_search
from natprog.systems import DPLibrary, DSLibrary, NPLibrary, check_hint, load_library, new_library


# -- natprog context ----------------------------------------------------------------------------
@app.command("context")
def context_command(seed: SeedOpt, r: ROpt, as_json: JsonOpt = False) -> None:
    """Show the goals and recipe book of the context of SEED."""
    ctx = context(seed, r)
    if as_json:
        print_json(ctx.to_json())
        return
    out = stdout()
    out.print(f"context seed={seed} r={r}")
    out.print("goals: " + ", ".join(ctx.goals))
    table = Table(title="recipe book", title_justify="left")
    table.add_column("item")
    table.add_column("made from")
    table.add_column("rule")
    for item, choice in zip(CRAFTABLE, ctx.book.choice, strict=True):
        name = f"{item} (goal)" if item in ctx.goals else item
        table.add_row(name, " + ".join(ctx.book.recipe(item)), choice)
    out.print(table)


def parse_state(text: str) -> State:
    """A state from JSON text or from a file holding it, with a message saying what is wrong."""
    path = Path(text)
    raw = path.read_text() if not text.lstrip().startswith("{") and path.is_file() else text
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as err:
        raise ValueError(f"--state is neither JSON nor a JSON file: {err}") from None
    if not isinstance(data, dict):
        raise ValueError('--state must be {"inventory": {item: n}, "slots": [items]}')
    return State.from_json(data)


# -- natprog solve ------------------------------------------------------------------------------
@app.command("solve")
def solve_command(
    system: Annotated[SystemName, typer.Option("--system", help="Which planner library.")],
    seed: SeedOpt,
    r: ROpt,
    goal: Annotated[str, typer.Option("--goal", help="The craftable item to make.")],
    hint: Annotated[str, typer.Option("--hint", help="How the goal could be made, in words.")],
    library_file: Annotated[
        Path | None, typer.Option("--library", help="An existing library of the same system.")
    ] = None,
    save_file: Annotated[
        Path | None, typer.Option("--save-library", help="Write the library after learning.")
    ] = None,
    proposer: Annotated[
        ProposerName, typer.Option("--proposer", help="How the outer beam ranks entries.")
    ] = DEFAULT_PROPOSER,
    timeout: Annotated[
        float | None,
        typer.Option(
            "--timeout",
            help=f"Wall-clock limit in seconds ({DEFAULT_TIMEOUT:g} unless --budget is given).",
        ),
    ] = None,
    budget: Annotated[
        int | None,
        typer.Option("--budget", min=1, help="Limit in node expansions (deterministic)."),
    ] = None,
    state_text: Annotated[
        str | None,
        typer.Option(
            "--state",
            help='Start state as JSON or a JSON file: {"inventory": {item: n}, "slots": [..]} '
            "(default: empty).",
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Search for a plan that makes GOAL from a start state (empty by default) under
    book(SEED, R)."""
    if timeout is not None and budget is not None:
        raise ValueError("--timeout and --budget are mutually exclusive: give one of them")
    if timeout is not None and not timeout > 0:
        raise ValueError(f"--timeout must be a positive number of seconds, not {timeout:g}")
    ctx = context(seed, r)
    goal = require_craftable(goal)
    hint = check_hint(hint)
    start = parse_state(state_text) if state_text is not None else ctx.start
    library = (
        load_library(library_file, system.value)
        if library_file is not None
        else new_library(system.value)
    )
    assert isinstance(library, DSLibrary | NPLibrary)
    err = stderr()
    size_before = len(library)
    with ctrl_c_cancels() as cancel:
        similarity = hint_similarity(library, hint, proposer, err)
        with spinner(err, f"solving {goal}…"):
            result = plan_search(
                library,
                ctx.book,
                start,
                goal,
                hint,
                proposer=proposer.value,
                similarity=similarity,
                timeout=DEFAULT_TIMEOUT if timeout is None and budget is None else timeout,
                max_expansions=budget,
                cancelled=cancel.is_set,
            )
    if result.solved and result.tree is not None:
        library.learn(result.tree, {"seed": seed, "r": r})
    if save_file is not None:
        save(library, save_file)
    if as_json:
        print_json(result.to_json())
    else:
        _print_solve_report(result, size_before, len(library), save_file)
    if result.status == "cancelled":
        raise typer.Exit(EXIT_CANCELLED)
    if not result.solved:
        raise typer.Exit(EXIT_NEGATIVE)


def _print_solve_report(
    result: PlanResult, size_before: int, size_after: int, saved: Path | None
) -> None:
    out = stdout()
    out.print(
        f"{result.status} in {result.seconds:.2f} s "
        f"({result.expansions:,} expansions, {result.proposer} proposer)"
    )
    if result.tree is not None:
        out.print(f"plan: {len(result.actions)} actions")
        out.print(plan_tree(result.tree))
    where = f", saved to {saved}" if saved is not None else " (not saved: see --save-library)"
    out.print(f"library: {size_before} → {size_after} entries{where}")


# -- natprog run-dp / teach-dp ------------------------------------------------------------------
@app.command("run-dp")
def run_dp_command(
    seed: SeedOpt,
    r: ROpt,
    library_file: Annotated[
        Path, typer.Option("--library", help="DP library (missing file: no macros).")
    ],
    program: ProgramOpt,
    as_json: JsonOpt = False,
) -> None:
    """Run a DP program atomically from the empty inventory under book(SEED, R)."""
    ctx = context(seed, r)
    library = load_library(library_file, "dp", missing_ok=True)
    assert isinstance(library, DPLibrary)
    steps = program_steps(program)
    result = library.run(ctx.book, ctx.start, steps)
    failure = result.failure
    if as_json:
        print_json(
            {
                "ok": result.ok,
                "actions": result.actions,
                "state": result.state.to_json(),
                "failure": None
                if failure is None
                else {
                    "step": failure.step + 1,
                    "step_text": failure.step_text,
                    "action": failure.action + 1,
                    "action_text": failure.action_text,
                    "reason": failure.reason,
                    "message": failure.message(),
                },
            }
        )
    elif failure is None:
        out = stdout()
        out.print(f"ok: {len(result.actions)} actions")
        for line in state_lines(result.state):
            out.print(line)
    else:
        sys.stderr.write(f"natprog: run failed: {failure.message()} (nothing was changed)\n")
    if failure is not None:
        raise typer.Exit(EXIT_NEGATIVE)


@app.command("teach-dp")
def teach_dp_command(
    library_file: Annotated[
        Path, typer.Option("--library", help="DP library file (created when missing).")
    ],
    name: Annotated[str, typer.Option("--name", help="A new, unique macro name.")],
    program: ProgramOpt,
) -> None:
    """Define macro NAME in the DP library and save it."""
    library = load_library(library_file, "dp", missing_ok=True)
    assert isinstance(library, DPLibrary)
    macro = library.define(name, program_steps(program))
    save(library, library_file)
    n_actions = len(library.expand(list(macro.steps)))
    stdout().print(
        f"taught {macro.name!r}: {plural(len(macro.steps), 'step')}, "
        f"{plural(n_actions, 'action')}; {library_file} holds {plural(len(library), 'macro')}"
    )


# -- natprog replay -----------------------------------------------------------------------------
@app.command("replay")
def replay_command(
    export: Annotated[Path, typer.Argument(help="A study export zip (natprog export).")],
    system: Annotated[
        SystemName, typer.Option("--system", help="Replay this condition's requests.")
    ],
    proposer: Annotated[
        ProposerName, typer.Option("--proposer", help="The outer proposer to replay with.")
    ] = DEFAULT_PROPOSER,
    budget: Annotated[
        int | None, typer.Option("--budget", min=1, help="Limit in node expansions per request.")
    ] = None,
    timeout: Annotated[
        float, typer.Option("--timeout", help="Wall-clock limit per request, in seconds.")
    ] = DEFAULT_TIMEOUT,
    out: Annotated[Path, typer.Option("--out", help="Where to write the table (CSV).")] = Path(
        "replay.csv"
    ),
) -> None:
    """Re-run every search request of an exported study, in order, and compare outcomes."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    from natprog.analysis.replay import replay, requests, write_table

    items = requests(export, system.value)
    err = stderr()
    if not items:
        raise ValueError(f"the export has no {system.value} search requests")

    def similarity(library, hint):
        return hint_similarity(library, hint, proposer, err)

    rows = []
    columns = ("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn())
    with Progress(*columns, TimeElapsedColumn(), console=err) as bar:
        task = bar.add_task("replaying", total=len(items))
        for row in replay(items, proposer.value, similarity, None if budget else timeout, budget):
            rows.append(row)
            bar.advance(task)
    write_table(rows, out)
    table = Table(title=f"{len(rows)} {system.value} requests replayed ({proposer.value})")
    for c in ("", "solved", "median plan length", "total seconds"):
        table.add_column(c)
    for who in ("recorded", "replayed"):
        solved = [r for r in rows if r[f"{who}_status"] == "solved"]
        lengths = sorted(r[f"{who}_plan_length"] for r in solved if r[f"{who}_plan_length"])
        secs = sum(float(r[f"{who}_seconds"] or 0) for r in rows)
        median = str(lengths[len(lengths) // 2]) if lengths else "–"
        table.add_row(who, f"{len(solved)} / {len(rows)}", median, f"{secs:.1f}")
    stdout().print(table)
    stdout().print(f"wrote {out}")
