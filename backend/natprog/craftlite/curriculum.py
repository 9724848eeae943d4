"""What a knowledgeable teacher would ask for: hints implied by a book, bottom-up curricula.

Used by the simulated users, the benchmarks and the demo. The hint wording follows the paper's
examples ("craft brick with clay and clay").
"""

from __future__ import annotations

from natprog.craftlite.books import RecipeBook
from natprog.craftlite.items import RAW


def hint_for(book: RecipeBook, item: str) -> str:
    a, b = book.recipe(item)
    return f"craft {item} with {a} and {b}"


def craftable_inputs(book: RecipeBook, item: str) -> list[str]:
    """The distinct crafted inputs of `item` in this book, in recipe order."""
    out: list[str] = []
    for x in book.recipe(item):
        if x not in RAW and x not in out:
            out.append(x)
    return out


def curriculum(book: RecipeBook, item: str) -> list[str]:
    """Every crafted item in the crafting tree of `item`, each once, inputs before outputs."""
    order: list[str] = []

    def visit(x: str) -> None:
        for y in craftable_inputs(book, x):
            visit(y)
        if x not in order:
            order.append(x)

    visit(item)
    return order
