"""The context of a generation, `(goals, start state, book)`, all derived from one seed.

Goals are drawn from a stream separate from the book's so that the same seed gives the same
goals whatever r is: chains of one batch share seeds across conditions, and so do batches
that differ only in r.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from functools import lru_cache

from natprog.craftlite.books import RecipeBook, book
from natprog.craftlite.items import LEAF_ITEMS
from natprog.craftlite.state import EMPTY, State

GOALS_PER_CONTEXT = 6


@dataclass(frozen=True)
class Context:
    seed: int
    r: float
    goals: tuple[str, ...]
    start: State
    book: RecipeBook

    def to_json(self) -> dict[str, object]:
        return {
            "seed": self.seed,
            "r": self.r,
            "book": self.book.recipes(),
            "goals": list(self.goals),
        }


def generation_seed(base_seed: int, batch: int, generation: int) -> int:
    """The seed of generation g of batch b: shared by every chain (condition) of the batch,
    simulated or real, so generation g of each has the same goals and book."""
    return base_seed * 1_000_000 + batch * 1_000 + generation


# A pure function of its arguments with an immutable result (a frozen dataclass of tuples, a
# State and a frozen RecipeBook), so one object per (seed, r, n_goals) can serve every caller:
# each participant request needs its session's context, and drawing it took ~0.1 ms.
@lru_cache(maxsize=1024)
def context(seed: int, r: float, n_goals: int = GOALS_PER_CONTEXT) -> Context:
    """The context of `seed`: an empty inventory, `book(seed, r)` and `n_goals` leaf goals."""
    if not 1 <= n_goals <= len(LEAF_ITEMS):
        raise ValueError(f"a context has 1 to {len(LEAF_ITEMS)} goals, not {n_goals}")
    goals = tuple(random.Random(f"craftlite/goals/{seed}").sample(LEAF_ITEMS, n_goals))
    return Context(seed=seed, r=r, goals=goals, start=EMPTY, book=book(seed, r))
