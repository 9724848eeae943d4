"""`naive`: library entries by recency alone (paper, appendix)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from natprog.planning.proposers.base import by_score, linear


class Naive:
    name = "naive"
    needs_similarity = False
    offline = True

    def rank(
        self, hints: Sequence[str], query_hint: str, similarity: Mapping[str, float] | None
    ) -> list[int]:
        return by_score(linear(len(hints)))

    def seed_plans(self, library: Any, goal: str, hint: str, seconds: float | None) -> list:
        return []
