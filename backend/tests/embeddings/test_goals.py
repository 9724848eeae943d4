from __future__ import annotations

import pytest

from natprog.craftlite import CRAFTABLE, EMPTY, book, hint_for
from natprog.embeddings import Embedder, item_phrase, library_similarity, suggest_goal
from natprog.embeddings.model import Encoder
from natprog.planning.search import solve
from natprog.systems import DSLibrary, NPLibrary


@pytest.mark.parametrize(
    ("hint", "goal"),
    [
        ("make me a clock with gears", "clock"),
        ("bake some bread", "bread"),
        ("I want a light bulb", "light_bulb"),
        ("I need a stone mill", "stone_mill"),
        ("a bed to sleep in", "bed"),
        ("craft a pinwheel", "pinwheel"),
    ],
)
def test_suggest_goal_picks_the_item_the_hint_names(fresh: Embedder, hint: str, goal: str) -> None:
    assert suggest_goal(hint, fresh) == goal


def test_suggest_goal_only_offers_craftable_items(fresh: Embedder) -> None:
    # "wood" and "stone" are raw materials: never a goal, so something craftable is offered.
    for hint in ("wood", "some stone please"):
        assert suggest_goal(hint, fresh) in CRAFTABLE


def test_suggest_goal_needs_a_hint(fresh: Embedder) -> None:
    with pytest.raises(ValueError, match="hint is empty"):
        suggest_goal("   ", fresh)


def test_item_phrase() -> None:
    assert item_phrase("light_bulb") == "light bulb"
    assert item_phrase("clay") == "clay"


def _learnt(library: NPLibrary | DSLibrary) -> NPLibrary | DSLibrary:
    b = book(0, 0.0)
    for item in ("wood_plank", "sand", "string"):
        result = solve(library, b, EMPTY, item, hint_for(b, item), proposer="naive", timeout=10)
        assert result.solved
        library.learn(result.tree)  # type: ignore[arg-type]
    return library


@pytest.mark.parametrize("library_cls", [NPLibrary, DSLibrary])
def test_library_similarity_scores_every_hint(
    fresh: Embedder, library_cls: type[NPLibrary] | type[DSLibrary]
) -> None:
    library = _learnt(library_cls())
    scores = library_similarity(library, "I want some sand", fresh)
    assert set(scores) == {e.hint for e in library.entries}
    assert max(scores, key=scores.__getitem__) == "craft sand with stone and stone"


def test_library_similarity_of_an_empty_library_loads_nothing() -> None:
    def refuse() -> Encoder:
        raise AssertionError("no hints, no model")

    assert library_similarity(NPLibrary(), "anything", Embedder(loader=refuse)) == {}
