"""`distance`: hint similarity (all-MiniLM-L6-v2, computed by the caller) plus recency."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from natprog.planning.proposers.base import by_score, linear


class Distance:
    name = "distance"
    needs_similarity = True
    offline = True

    def rank(
        self, hints: Sequence[str], query_hint: str, similarity: Mapping[str, float] | None
    ) -> list[int]:
        sim = similarity or {}
        recency = linear(len(hints))
        return by_score([sim.get(h, 0.0) + rec for h, rec in zip(hints, recency, strict=True)])

    def seed_plans(self, library: Any, goal: str, hint: str, seconds: float | None) -> list:
        return []
