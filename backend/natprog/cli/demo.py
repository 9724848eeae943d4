"""`natprog demo`: NP learns a curriculum under one book, then adapts to another."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Annotated

import typer
from rich.console import Console
from rich.text import Text

from natprog.cli.common import (
    DEFAULT_PROPOSER,
    EXIT_CANCELLED,
    EXIT_NEGATIVE,
    ProposerName,
    app,
    ctrl_c_cancels,
    hint_similarity,
    plan_tree,
    spinner,
    stdout,
)
from natprog.craftlite import EMPTY, RecipeBook, book, craftable_inputs, curriculum, hint_for, run
from natprog.planning.result import PlanResult
from natprog.planning.search import solve as plan_search
from natprog.systems import NPLibrary, PlanNode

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
        similarity = hint_similarity(self.library, hint, self.proposer, self.out)
        before = len(self.library)
        with spinner(self.out, f"solving {item}…"):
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
    with spinner(console, f"loading {MODEL_NAME}…"):
        default_embedder().model  # noqa: B018 -- the property loads it
    console.print(
        f"Loaded {MODEL_NAME} in {time.perf_counter() - t0:.1f} s: the distance proposer "
        "ranks library entries by how similar their hint is to the request."
    )


@app.command("demo")
def demo_command(
    proposer: Annotated[
        ProposerName, typer.Option("--proposer", help="Outer proposer used by NP.")
    ] = DEFAULT_PROPOSER,
) -> None:
    """Teach NP a curriculum under one book, then watch it adapt to a different book."""
    out = stdout()
    teach_book, use_book = book(TEACH_SEED, TEACH_R), book(USE_SEED, USE_R)
    t0 = time.perf_counter()
    with ctrl_c_cancels() as cancel:
        demo = _Demo(proposer, out, cancel.is_set)
        lessons = curriculum(teach_book, DEMO_GOAL)
        out.rule(f"1. teaching NP under book A = book(seed={TEACH_SEED}, r={TEACH_R})")
        out.print(
            f"A teacher asks for each item {DEMO_GOAL} needs, simplest first "
            f"({len(lessons)} requests, {proposer.value} proposer, {DEMO_TIMEOUT:g} s limit each)."
        )
        if proposer == "distance":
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
    out.print(plan_tree(final.tree))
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
