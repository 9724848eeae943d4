from collections.abc import Callable

import pytest

from natprog.craftlite import EMPTY, RecipeBook, curriculum, hint_for
from natprog.planning.search import solve
from natprog.systems import DSLibrary, NPLibrary, new_library


def teach(library: DSLibrary | NPLibrary, book: RecipeBook, items: list[str], **kw) -> None:
    """Ask for each item in turn with the book's hint, learning from every success."""
    for item in items:
        result = solve(library, book, EMPTY, item, hint_for(book, item), proposer="naive", **kw)
        assert result.solved, (item, result.status)
        library.learn(result.tree)


@pytest.fixture
def taught() -> Callable[[str, RecipeBook, list[str]], DSLibrary | NPLibrary]:
    def make(system: str, book: RecipeBook, leaves: list[str]) -> DSLibrary | NPLibrary:
        lib = new_library(system)
        for leaf in leaves:
            teach(lib, book, curriculum(book, leaf), max_expansions=2_000_000, timeout=None)
        return lib

    return make
