"""The `natprog` command line: contexts, DS/NP searches, DP runs and a guided demo.

Every command validates its input with the core's own checks before doing anything slow, and
`main()` turns the core's ValueErrors (UnknownItem, LibraryError, DPError, …) and Click's usage
errors into one line on stderr: a researcher scripting hundreds of runs needs to see what was
wrong, not a traceback. Exit codes: 0 success, 1 an honest negative result (search failed or
timed out, DP run failed, demo could not adapt), 2 bad input, 130 cancelled by Ctrl-C.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from enum import StrEnum
from pathlib import Path
from types import FrameType
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from rich.tree import Tree

from natprog.craftlite import (
    CRAFTABLE,
    EMPTY,
    RecipeBook,
    State,
    action_name,
    book,
    context,
    craftable_inputs,
    curriculum,
    hint_for,
    require_craftable,
    run,
)
from natprog.planning.result import PlanResult
from natprog.planning.search import solve as plan_search
from natprog.systems import (
    DPLibrary,
    DSLibrary,
    NPLibrary,
    PlanNode,
    check_hint,
    load_library,
    new_library,
    save_library,
)

DEFAULT_TIMEOUT = 30.0  # seconds, the study's solver limit (DESIGN.md §4)
EXIT_NEGATIVE = 1
EXIT_BAD_INPUT = 2
EXIT_CANCELLED = 130  # the shell's convention for "stopped by SIGINT"


class SystemName(StrEnum):
    np = "np"
    ds = "ds"


class ProposerName(StrEnum):
    naive = "naive"
    distance = "distance"


app = typer.Typer(
    name="natprog",
    help="Natural Programming Studio: CraftLite contexts, DS/NP planning, DP macros.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the context (book and goals).")]
ROpt = Annotated[float, typer.Option("--r", help="Probability of rule B per item, in [0, 1].")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")]
ProgramOpt = Annotated[
    str, typer.Option("--program", help="Steps separated by ';' or newlines.", show_default=False)
]


# -- shared helpers -----------------------------------------------------------------------------
def _stdout() -> Console:
    # Built per call rather than at import so that captured or redirected streams are honoured.
    return Console(highlight=False)


def _stderr() -> Console:
    return Console(stderr=True, highlight=False)


def _print_json(data: Mapping[str, Any]) -> None:
    sys.stdout.write(json.dumps(data) + "\n")


def _save(library: DPLibrary | DSLibrary | NPLibrary, path: Path) -> None:
    """save_library, with an OSError turned into a message that names the file."""
    try:
        save_library(library, path)
    except OSError as err:
        raise ValueError(f"cannot write library file {path}: {err.strerror or err}") from None


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _spinner(console: Console, message: str) -> AbstractContextManager[object]:
    """A spinner only on a terminal: piped output and logs should not fill with frames."""
    return console.status(message) if console.is_terminal else nullcontext()


def _program_steps(program: str) -> list[str]:
    steps = [s.strip() for line in program.splitlines() for s in line.split(";")]
    steps = [s for s in steps if s]
    if not steps:
        raise ValueError("the program is empty: give steps separated by ';'")
    return steps


@contextmanager
def _ctrl_c_cancels() -> Iterator[threading.Event]:
    """Turn the first Ctrl-C into a cancel flag that the planner polls.

    The search then unwinds by itself and reports status 'cancelled' (within 100 ms, see
    planning.budget) instead of dying with a KeyboardInterrupt traceback. A second Ctrl-C
    interrupts outright, for when the wait is in code that does not poll the flag (model load).
    """
    cancel = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield cancel  # signal handlers can only be installed from the main thread
        return

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        if cancel.is_set():
            raise KeyboardInterrupt
        cancel.set()

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield cancel
    finally:
        signal.signal(signal.SIGINT, previous)


def _similarity(
    library: DSLibrary | NPLibrary, hint: str, proposer: ProposerName, console: Console
) -> dict[str, float] | None:
    """Hint similarities for the distance proposer, loading the model only if it is needed."""
    if proposer is not ProposerName.distance or not library.entries:
        return None
    # Imported here: `natprog context` or a naive search must not pay for numpy and the model.
    from natprog.embeddings import default_embedder, library_similarity

    embedder = default_embedder()
    if not embedder.loaded:
        with _spinner(console, "loading the sentence-embedding model…"):
            embedder.model  # noqa: B018 -- the property loads it
    return library_similarity(library, hint, embedder)


def _plan_tree(node: PlanNode) -> Tree:
    """Sub-problems as branches, each run of primitive actions as one line."""
    tree = Tree(_node_label(node))
    _add_steps(tree, node.steps)
    return tree


def _node_label(node: PlanNode) -> Text:
    return Text.assemble((node.goal, "bold"), (f"  “{node.hint}”", "dim"))


def _add_steps(tree: Tree, steps: Sequence[int | PlanNode]) -> None:
    actions: list[str] = []
    for step in steps:
        if isinstance(step, PlanNode):
            if actions:
                tree.add(Text(" · ".join(actions)))
                actions = []
            _add_steps(tree.add(_node_label(step)), step.steps)
        else:
            actions.append(action_name(step))
    if actions:
        tree.add(Text(" · ".join(actions)))


def _state_lines(state: State) -> list[str]:
    inventory = state.inventory()
    held = ", ".join(f"{item} ×{n}" for item, n in inventory.items()) or "nothing crafted"
    slots = ", ".join(state.slot_names()) or "empty"
    return [f"inventory: {held}", f"slots: {slots}"]


# -- natprog context ----------------------------------------------------------------------------
@app.command("context")
def context_command(seed: SeedOpt, r: ROpt, as_json: JsonOpt = False) -> None:
    """Show the goals and recipe book of the context of SEED."""
    ctx = context(seed, r)
    if as_json:
        _print_json(ctx.to_json())
        return
    out = _stdout()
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
    ] = ProposerName.distance,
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
    as_json: JsonOpt = False,
) -> None:
    """Search for a plan that makes GOAL from an empty inventory under book(SEED, R)."""
    if timeout is not None and budget is not None:
        raise ValueError("--timeout and --budget are mutually exclusive: give one of them")
    if timeout is not None and not timeout > 0:
        raise ValueError(f"--timeout must be a positive number of seconds, not {timeout:g}")
    ctx = context(seed, r)
    goal = require_craftable(goal)
    hint = check_hint(hint)
    library = (
        load_library(library_file, system.value)
        if library_file is not None
        else new_library(system.value)
    )
    assert isinstance(library, DSLibrary | NPLibrary)
    err = _stderr()
    size_before = len(library)
    with _ctrl_c_cancels() as cancel:
        similarity = _similarity(library, hint, proposer, err)
        with _spinner(err, f"solving {goal}…"):
            result = plan_search(
                library,
                ctx.book,
                ctx.start,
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
        _save(library, save_file)
    if as_json:
        _print_json(result.to_json())
    else:
        _print_solve_report(result, size_before, len(library), save_file)
    if result.status == "cancelled":
        raise typer.Exit(EXIT_CANCELLED)
    if not result.solved:
        raise typer.Exit(EXIT_NEGATIVE)


def _print_solve_report(
    result: PlanResult, size_before: int, size_after: int, saved: Path | None
) -> None:
    out = _stdout()
    out.print(
        f"{result.status} in {result.seconds:.2f} s "
        f"({result.expansions:,} expansions, {result.proposer} proposer)"
    )
    if result.tree is not None:
        out.print(f"plan: {len(result.actions)} actions")
        out.print(_plan_tree(result.tree))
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
    steps = _program_steps(program)
    result = library.run(ctx.book, ctx.start, steps)
    failure = result.failure
    if as_json:
        _print_json(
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
        out = _stdout()
        out.print(f"ok: {len(result.actions)} actions")
        for line in _state_lines(result.state):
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
    macro = library.define(name, _program_steps(program))
    _save(library, library_file)
    n_actions = len(library.expand(list(macro.steps)))
    _stdout().print(
        f"taught {macro.name!r}: {_plural(len(macro.steps), 'step')}, "
        f"{_plural(n_actions, 'action')}; {library_file} holds {_plural(len(library), 'macro')}"
    )


# -- natprog demo -------------------------------------------------------------------------------
TEACH_SEED, TEACH_R = 1, 0.0
USE_SEED, USE_R = 3, 0.5
DEMO_GOAL = "bread"
DEMO_TIMEOUT = 10.0
_DEMO_HEADER = f"{'status':>9} {'time':>8} {'plan':>4} {'library':^11} request"


class _Demo:
    """NP learns a curriculum under one book, then adapts to another as a teacher would."""

    def __init__(
        self, proposer: ProposerName, console: Console, cancelled: Callable[[], bool]
    ) -> None:
        self.proposer = proposer
        self.out = console
        self.cancelled = cancelled
        self.library = NPLibrary()
        self.requests = 0

    def attempt(self, bk: RecipeBook, item: str, depth: int, verb: str) -> PlanResult:
        hint = hint_for(bk, item)
        similarity = _similarity(self.library, hint, self.proposer, self.out)
        before = len(self.library)
        with _spinner(self.out, f"solving {item}…"):
            result = plan_search(
                self.library,
                bk,
                EMPTY,
                item,
                hint,
                proposer=self.proposer.value,
                similarity=similarity,
                timeout=DEMO_TIMEOUT,
                cancelled=self.cancelled,
            )
        if result.solved and result.tree is not None:
            self.library.learn(result.tree)
        self.requests += 1
        plan = f"{len(result.actions):4d}" if result.solved else "   -"
        self.out.print(
            Text.assemble(
                (f"{result.status:>9}", "green" if result.solved else "red"),
                f" {result.seconds:6.2f} s {plan} {before:4d} → {len(self.library):<4d} ",
                "  " * depth,
                (f"{verb} {item}", "bold"),
                (f" “{hint}”", "dim"),
            ),
            soft_wrap=True,  # one line per request, however narrow the terminal or pipe
        )
        return result

    def adapt(self, bk: RecipeBook, item: str, depth: int = 0) -> PlanResult:
        """Ask for `item`; on failure ask for its crafted inputs first, then ask again."""
        result = self.attempt(bk, item, depth, "ask")
        if result.solved or result.status == "cancelled":
            return result
        inputs = craftable_inputs(bk, item)
        if not inputs:
            return result
        self.out.print(
            Text(
                f"{'':38}{'  ' * depth}↳ {item} {result.status} under this book: the teacher "
                f"asks for its crafted inputs first ({', '.join(inputs)}), then for {item} again",
                style="yellow",
            ),
            soft_wrap=True,
        )
        for x in inputs:
            sub = self.adapt(bk, x, depth + 1)
            if sub.status == "cancelled":
                return sub
        return self.attempt(bk, item, depth, "retry")


def _book_changes(old: RecipeBook, new: RecipeBook, goal: str) -> list[str]:
    return [
        f"{item} = {' + '.join(new.recipe(item))} (was {' + '.join(old.recipe(item))})"
        for item in curriculum(new, goal)
        if sorted(new.recipe(item)) != sorted(old.recipe(item))
    ]


def _stale_hints(tree: PlanNode, bk: RecipeBook) -> list[str]:
    """Goals in the plan whose recorded hint names a recipe this book does not use."""
    return sorted({n.goal for n in tree.nodes() if n.hint != hint_for(bk, n.goal)})


def _load_model_visibly(console: Console) -> None:
    from natprog.embeddings import MODEL_NAME, default_embedder

    t0 = time.perf_counter()
    with _spinner(console, f"loading {MODEL_NAME}…"):
        default_embedder().model  # noqa: B018 -- the property loads it
    console.print(
        f"Loaded {MODEL_NAME} in {time.perf_counter() - t0:.1f} s: the distance proposer "
        "ranks library entries by how similar their hint is to the request."
    )


@app.command("demo")
def demo_command(
    proposer: Annotated[
        ProposerName, typer.Option("--proposer", help="Outer proposer used by NP.")
    ] = ProposerName.distance,
) -> None:
    """Teach NP a curriculum under one book, then watch it adapt to a different book."""
    out = _stdout()
    teach_book, use_book = book(TEACH_SEED, TEACH_R), book(USE_SEED, USE_R)
    t0 = time.perf_counter()
    with _ctrl_c_cancels() as cancel:
        demo = _Demo(proposer, out, cancel.is_set)
        lessons = curriculum(teach_book, DEMO_GOAL)
        out.rule(f"1. teaching NP under book A = book(seed={TEACH_SEED}, r={TEACH_R})")
        out.print(
            f"A teacher asks for each item {DEMO_GOAL} needs, simplest first "
            f"({len(lessons)} requests, {proposer.value} proposer, {DEMO_TIMEOUT:g} s limit each)."
        )
        if proposer is ProposerName.distance:
            _load_model_visibly(out)
        out.print(_DEMO_HEADER, style="dim", soft_wrap=True)
        for item in lessons:
            if demo.attempt(teach_book, item, 0, "ask").status == "cancelled":
                break
        changes = _book_changes(teach_book, use_book, DEMO_GOAL)
        out.rule(f"2. a new generation: book B = book(seed={USE_SEED}, r={USE_R})")
        out.print(f"{len(changes)} of the rules {DEMO_GOAL} needs differ from book A:")
        for change in changes:
            out.print(f"  {change}")
        out.print(f"NP keeps its library of {len(demo.library)} decompositions and is asked:")
        out.print(_DEMO_HEADER, style="dim", soft_wrap=True)
        final = demo.adapt(use_book, DEMO_GOAL) if not cancel.is_set() else None
    elapsed = time.perf_counter() - t0
    out.rule("3. result")
    if final is None or final.status == "cancelled":
        out.print("cancelled")
        raise typer.Exit(EXIT_CANCELLED)
    if not final.solved or final.tree is None:
        out.print(f"NP did not find a plan for {DEMO_GOAL} under book B, even after teaching.")
        raise typer.Exit(EXIT_NEGATIVE)
    made = run(use_book, EMPTY, final.action_codes).count(DEMO_GOAL)
    out.print(
        f"plan for {DEMO_GOAL} under book B: {len(final.actions)} actions "
        f"(the fewest possible is {use_book.min_actions(DEMO_GOAL)}); executed from an empty "
        f"inventory it makes {made} {DEMO_GOAL}."
    )
    out.print(_plan_tree(final.tree))
    stale = _stale_hints(final.tree, use_book)
    if stale:
        out.print(
            f"Some sub-problems keep the hint they were learnt with ({', '.join(stale)}): NP "
            "solves every sub-problem anew by its goal, so a hint written for book A does not "
            "stop it from working under book B — unlike a DS program, which replays its actions."
        )
    out.print(
        f"{demo.requests} requests in {elapsed:.1f} s; the library grew to "
        f"{len(demo.library)} decompositions."
    )


# -- entry point --------------------------------------------------------------------------------
def _one_line(message: str) -> str:
    # Typer reports a rejected choice through pydantic, which prefixes "Value error, ".
    message = message.replace("Value error, ", "")
    return " ".join(part.strip() for part in message.splitlines() if part.strip())


def _user_error(err: Exception) -> bool:
    """Bad input or a broken environment, as opposed to a bug.

    The core reports bad input as ValueError subclasses; OSError covers unreadable or
    unwritable files. ModelUnavailable is looked up lazily so that commands which never touch
    embeddings do not import them (and numpy) just to name an exception they cannot raise.
    """
    if isinstance(err, ValueError | OSError):
        return True
    model = sys.modules.get("natprog.embeddings.model")
    return model is not None and isinstance(err, model.ModelUnavailable)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit code (the console script passes it to sys.exit).

    Click (vendored by Typer) runs in non-standalone mode so that its usage errors reach us as
    exceptions and are shown in the same one-line form as the core's errors, instead of a
    multi-line usage panel.
    """
    command = typer.main.get_command(app)
    try:
        code = command.main(
            args=list(argv) if argv is not None else None,
            prog_name="natprog",
            standalone_mode=False,
        )
    except typer.TyperException as err:  # Typer's own usage errors (vendored Click)
        message = _one_line(err.format_message())
        if message:  # empty for `natprog` alone, which has just printed the help
            sys.stderr.write(f"natprog: error: {message}\n")
        return err.exit_code
    except typer.Abort:
        sys.stderr.write("natprog: interrupted\n")
        return EXIT_CANCELLED
    except Exception as err:
        if not _user_error(err):
            raise  # a bug: its traceback is what a developer needs
        sys.stderr.write(f"natprog: error: {_one_line(str(err)) or type(err).__name__}\n")
        return EXIT_BAD_INPUT
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
