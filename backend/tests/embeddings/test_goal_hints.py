"""Goal suggestion on human-style hints (tests/embeddings/data): names recognised first.

Measured (all-MiniLM-L6-v2 alone → names first): 85/120 → 120/120 on the development set,
15/20 → 17/20 on the held-out set written after the method.
"""

from pathlib import Path

import pytest

from natprog.embeddings import Embedder
from natprog.embeddings.goals import goal_from_names, suggest_goal, suggest_goal_by_embedding

DATA = Path(__file__).parent / "data"


def _rows(name: str) -> list[tuple[str, str, str]]:
    lines = (DATA / name).read_text().splitlines()
    return [tuple(line.split("\t")) for line in lines if line and not line.startswith("#")]  # type: ignore[misc]


def _accuracy(rows, suggest) -> float:
    return sum(suggest(hint) == goal for hint, goal, _ in rows) / len(rows)


@pytest.mark.parametrize(
    ("hint", "goal"),
    [
        ("craft bed with wood_stick and wool", "bed"),  # an input first in the embedding
        ("with wood_stick and wool make a bed", "bed"),
        ("make sticks out of planks", "wood_stick"),
        ("ligth bulb", "light_bulb"),
        ("ovn with brik and fire", "oven"),
        ("craft a bed with wood plank and cloth", "bed"),
    ],
)
def test_the_goal_is_the_named_item_the_others_are_inputs_of(hint: str, goal: str) -> None:
    assert goal_from_names(hint) == goal


def test_common_words_are_not_misspelt_items() -> None:
    assert goal_from_names("put it here and we will see") is None


def test_accuracy_on_human_style_hints(fresh: Embedder) -> None:
    rows = _rows("human_hints.tsv")
    assert len(rows) >= 100
    before = _accuracy(rows, lambda h: suggest_goal_by_embedding(h, fresh))
    after = _accuracy(rows, lambda h: suggest_goal(h, fresh))
    assert before < 0.8 and after >= 0.95, (before, after)
    held = _rows("human_hints_heldout.tsv")
    held_before = _accuracy(held, lambda h: suggest_goal_by_embedding(h, fresh))
    held_after = _accuracy(held, lambda h: suggest_goal(h, fresh))
    assert held_after >= held_before, (held_before, held_after)
