"""The simulated study's design: batches of seed-matched chains, run generation by generation.

A chain is one condition (system, proposer) under one r; the chains of a batch share the seed
of each generation, hence its goals and recipe book, which is what makes conditions
comparable generation by generation.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

from natprog.craftlite import context, generation_seed
from natprog.simulation import hints
from natprog.simulation.user import SessionConfig, SimulatedSession
from natprog.systems import new_library

SYSTEMS = ("ds", "np")
SESSION_COLUMNS = (
    "r", "batch", "generation", "system", "proposer", "items_built", "submissions",
    "library_size", "solver_calls", "solver_seconds", "seed", "library_size_end",
    "library_entries", "solver_timeouts",
)  # fmt: skip

# hint -> {hint -> cosine similarity}: every hint a simulated user can say, precomputed once.
SimilarityTable = Mapping[str, Mapping[str, float]]


@dataclass(frozen=True)
class ChainSpec:
    r: float
    batch: int
    system: str
    proposer: str
    generations: int
    base_seed: int
    config: SessionConfig


def all_hints() -> list[str]:
    """Every hint a simulated user can say (`simulation.hints`)."""
    return hints.all_hints()


def table_similarity(table: SimilarityTable) -> Callable[[str, list[str]], dict[str, float]]:
    def similarity(query: str, hints: list[str]) -> dict[str, float]:
        row = table.get(query, {})
        return {h: row.get(h, 0.0) for h in set(hints)}

    return similarity


def run_chain(
    spec: ChainSpec,
    table: SimilarityTable | None = None,
    on_session: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Every session of one chain, in order; each generation inherits the library."""
    library = new_library(spec.system)
    similarity = table_similarity(table) if table is not None else None
    config = SessionConfig(**{**asdict(spec.config), "proposer": spec.proposer})
    rows = []
    for generation in range(1, spec.generations + 1):
        seed = generation_seed(spec.base_seed, spec.batch, generation)
        ctx = context(seed, spec.r)
        result = SimulatedSession(library, ctx, config, similarity).run()  # type: ignore[arg-type]
        row = {
            "r": spec.r,
            "batch": spec.batch,
            "generation": generation,
            "system": spec.system,
            "proposer": spec.proposer,
            "items_built": result.items_built,
            "submissions": result.submissions,
            "library_size": result.library_size,
            "solver_calls": result.solver_calls,
            "solver_seconds": round(result.solver_seconds, 6),
            "seed": seed,
            "library_size_end": result.library_size_end,
            "library_entries": result.library_entries,
            "solver_timeouts": result.solver_timeouts,
        }
        rows.append(row)
        if on_session is not None:
            on_session(row)
    return rows
