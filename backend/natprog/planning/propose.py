"""The proposers of the paper's appendix.

Outer propose (top level only) ranks library entries with a registered proposer
(`natprog.planning.proposers`: recency for `naive`, hint similarity plus recency for
`distance`, the same plus LLM-proposed decompositions for `distance+llm`) and keeps the best
K as the beam, followed by the
primitives; the search enumerates sequences over that beam. Inner propose (NP sub-problems)
ranks the known decompositions of a goal by 0.8·recency + 0.2·frequency.

Similarities are computed by the caller (see `natprog.embeddings`) and passed in as a map from
hint text to score, so this package never imports a model.
"""

from __future__ import annotations

from collections.abc import Mapping

from natprog.craftlite import PLANNER_ACTIONS
from natprog.planning.proposers import get, linear, names
from natprog.systems import Call, DSLibrary, NPLibrary, SubProblem
from natprog.systems.np import Candidate

# Every registered outer proposer (`natprog.planning.proposers`).
PROPOSERS: tuple[str, ...] = names()
BEAM_SIZE = 12
RECENCY_WEIGHT = 0.8
FREQUENCY_WEIGHT = 0.2

BeamElement = int | Call | SubProblem


_linear = linear


def rank_entries(
    hints: list[str],
    proposer: str,
    query_hint: str,
    similarity: Mapping[str, float] | None = None,
) -> list[int]:
    """Indices of library entries (given by their hints, oldest first), best first."""
    return get(proposer).rank(hints, query_hint, similarity)


def outer_beam(
    library: DSLibrary | NPLibrary,
    proposer: str,
    query_hint: str,
    similarity: Mapping[str, float] | None = None,
    beam_size: int = BEAM_SIZE,
) -> list[BeamElement]:
    """The K best entries followed by the 30 planner primitives.

    Entries that would behave identically are kept once, so the K places go to distinct
    choices: NP sub-problems are solved by goal whatever their hint, and DS programs with
    the same flattened actions do the same thing.
    """
    order = rank_entries([e.hint for e in library.entries], proposer, query_hint, similarity)
    beam: list[BeamElement] = []
    seen: set[object] = set()
    for i in order:
        if len(beam) == beam_size:
            break
        if isinstance(library, NPLibrary):
            entry = library.entries[i]
            if entry.goal not in seen:
                seen.add(entry.goal)
                beam.append(SubProblem(entry.goal, entry.hint))
        else:
            flat = library.flattened(i)
            if flat not in seen:
                seen.add(flat)
                beam.append(Call(i))
    return [*beam, *PLANNER_ACTIONS]


def inner_propose(library: NPLibrary, goal: str, stack: frozenset[str]) -> list[Candidate]:
    """Known decompositions of `goal`, best first, skipping any that recurse into `stack`.

    `stack` holds the goals being solved above this one, `goal` included.
    """
    usable = [
        c
        for c in library.candidates(goal)
        if not any(isinstance(s, SubProblem) and s.goal in stack for s in c.steps)
    ]
    if not usable:
        return []
    recency = _linear(len(usable))  # candidates come oldest first
    counts = [c.count for c in usable]
    lo, hi = min(counts), max(counts)
    freq = [1.0 if hi == lo else (n - lo) / (hi - lo) for n in counts]
    scores = [RECENCY_WEIGHT * r + FREQUENCY_WEIGHT * f for r, f in zip(recency, freq, strict=True)]
    order = sorted(range(len(usable)), key=lambda i: (-scores[i], -i))
    return [usable[i] for i in order]
