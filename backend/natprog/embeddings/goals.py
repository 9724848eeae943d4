"""What the rest of the system asks of embeddings: a goal for a hint, scores for a library."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from natprog.craftlite import CRAFTABLE
from natprog.embeddings.embedder import Embedder, default_embedder
from natprog.systems import check_hint


class _Entry(Protocol):
    @property
    def hint(self) -> str: ...


class _HintedLibrary(Protocol):
    @property
    def entries(self) -> Sequence[_Entry]: ...  # read only: a list of any hinted entries


def item_phrase(item: str) -> str:
    """How an item is written in a sentence: the model reads 'stone mill', not 'stone_mill'."""
    return item.replace("_", " ")


def suggest_goal(hint: str, embedder: Embedder | None = None) -> str:
    """The craftable item whose name is closest to the hint (a problem asked without a goal).

    Only craftable items are offered because a raw material can never be a goal.
    """
    hint = check_hint(hint)
    phrases = {item_phrase(item): item for item in CRAFTABLE}
    best, _score = (embedder or default_embedder()).most_similar(hint, list(phrases))
    return phrases[best]


def library_similarity(
    library: _HintedLibrary, hint: str, embedder: Embedder | None = None
) -> dict[str, float]:
    """Similarity of every library hint to `hint`: the `similarity` map `solve` takes."""
    return (embedder or default_embedder()).similarity_map(hint, (e.hint for e in library.entries))
