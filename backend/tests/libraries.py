"""Libraries that tests share."""

from __future__ import annotations

from natprog.craftlite import CRAFT, RAW, book, parse_action
from natprog.systems import Decomposition, NPLibrary, SubProblem

EXPLOSIVE_ITEMS = ["wood_plank", "string", "sand", "fire", "wood_stick", "cloth", "paper", "iron"]


def explosive_library() -> NPLibrary:
    """An NP library (for the all-A book) whose decompositions produce ever new by-products.

    Each of a few simple items can be made "with a spare" of any other, so every sub-problem
    has many distinct end states and a search for bread (not reachable in five top-level
    steps) runs far longer than any test: what timeouts, cancels and Ctrl-C need.
    """
    bk = book(0, 0.0)

    def base(item: str) -> list[int | SubProblem]:
        steps: list[int | SubProblem] = []
        for x in bk.recipe(item):
            if x not in RAW:
                steps.append(SubProblem(x, f"make {x}"))
            steps.append(parse_action(f"input {x}"))
        return [*steps, CRAFT]

    library = NPLibrary()
    for item in EXPLOSIVE_ITEMS:
        library.add(Decomposition(item, f"make {item}", tuple(base(item))))
        for spare in EXPLOSIVE_ITEMS:
            if spare != item:
                steps = (SubProblem(spare, f"make {spare}"), *base(item))
                library.add(Decomposition(item, f"make {item} and a {spare}", steps))
    return library
