"""Ready-made NP libraries for tests, benchmarks and demos.

`taught_library` is what a perfect teacher would leave behind: one decomposition per item of
each goal's crafting tree, as the book dictates. `explosive_library` makes searches run for a
long time on purpose — what timeouts, cancels and worker crashes need to be exercised.
"""

from __future__ import annotations

from collections.abc import Iterable

from natprog.craftlite import CRAFT, RAW, RecipeBook, book, curriculum, hint_for, item_id
from natprog.systems.np import Decomposition, NPLibrary
from natprog.systems.steps import SubProblem

EXPLOSIVE_ITEMS = ("wood_plank", "string", "sand", "fire", "wood_stick", "cloth", "paper", "iron")


def _recipe_steps(bk: RecipeBook, item: str, hint: str | None = None) -> list[int | SubProblem]:
    """[solve each crafted input…, input a, input b, craft]."""
    a, b = bk.recipe(item)
    steps: list[int | SubProblem] = [
        SubProblem(x, hint or hint_for(bk, x)) for x in (a, b) if x not in RAW
    ]
    return [*steps, item_id(a), item_id(b), CRAFT]


def taught_library(bk: RecipeBook, goals: Iterable[str]) -> NPLibrary:
    """The decompositions of every item in the goals' crafting trees under `bk`."""
    library = NPLibrary()
    for goal in goals:
        for item in curriculum(bk, goal):
            library.add(Decomposition(item, hint_for(bk, item), tuple(_recipe_steps(bk, item))))
    return library


def explosive_library() -> NPLibrary:
    """An NP library (for the all-A book) whose decompositions produce ever new by-products.

    Each of a few simple items can be made "with a spare" of any other, so every sub-problem
    has many distinct end states and a search for bread (not reachable in five top-level
    steps) runs for minutes.
    """
    bk = book(0, 0.0)

    def base(item: str) -> list[int | SubProblem]:
        steps: list[int | SubProblem] = []
        for x in bk.recipe(item):
            if x not in RAW:
                steps.append(SubProblem(x, f"make {x}"))
            steps.append(item_id(x))
        return [*steps, CRAFT]

    library = NPLibrary()
    for item in EXPLOSIVE_ITEMS:
        library.add(Decomposition(item, f"make {item}", tuple(base(item))))
        for spare in EXPLOSIVE_ITEMS:
            if spare != item:
                steps = (SubProblem(spare, f"make {spare}"), *base(item))
                library.add(Decomposition(item, f"make {item} and a {spare}", steps))
    return library
