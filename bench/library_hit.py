"""Latency of NP queries whose decompositions are all in the library.

Why: this is the common case in the study — a participant asks again for something their
chain has already taught — and it has to feel instant. The issue's target is a median under
50 ms and a p95 under 200 ms for solve().

For several books (the all-A book and five r = 0.5 books), an NP library is taught the
curricula of the 8 leaf items one after the other (the planner at max_len 5, naive
proposer). Two sets of queries, all from an empty inventory with the book's hint:

- "after its curriculum": each leaf right after its own curriculum, asked 5 times (the
  library is not changed by these queries). The leaf is then the newest library goal.
- "full library": each of the 8 leaves after all 8 curricula. Every decomposition is still
  in the library, but the leaf may no longer be among the K = 12 entries the outer beam keeps.

Each set runs with the naive proposer and, when natprog.embeddings can load its model, with
the distance proposer: its similarity map (library_similarity) is computed by the caller and
timed separately, as the study server will; solve() is timed with the map passed in. The
model load itself (seconds, once per process) is not part of either figure.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass

from common import (
    Report,
    bench_args,
    learn_curricula,
    load_embedder,
    ms,
    percentile,
    progress,
    summary,
)
from natprog.craftlite import EMPTY, LEAF_ITEMS, RecipeBook, book, curriculum, hint_for
from natprog.planning.search import solve
from natprog.systems import NPLibrary

BOOKS: tuple[tuple[int, float], ...] = ((0, 0.0), (1, 0.5), (2, 0.5), (3, 0.5), (4, 0.5), (5, 0.5))
REPEATS = 5
TIMEOUT = 10.0
TARGET_MEDIAN = 0.050
TARGET_P95 = 0.200


@dataclass(frozen=True)
class Sample:
    query_set: str
    proposer: str
    seed: int
    r: float
    goal: str
    status: str
    solve_seconds: float  # wall time of solve(), similarity map passed in
    similarity_seconds: float  # wall time of library_similarity (0 for naive)
    first_ask: bool  # the first time this hint was asked of this library (embedding cache cold)
    expansions: int
    library_size: int


def ask(
    library: NPLibrary,
    the_book: RecipeBook,
    goal: str,
    proposer: str,
    embedder: object | None,
    query_set: str,
    first_ask: bool = True,
) -> Sample:
    """One query, timing the similarity map (distance proposer) and solve() separately."""
    hint = hint_for(the_book, goal)
    similarity: Mapping[str, float] | None = None
    sim_seconds = 0.0
    if proposer == "distance":
        from natprog.embeddings import library_similarity

        t0 = time.perf_counter()
        similarity = library_similarity(library, hint, embedder)  # type: ignore[arg-type]
        sim_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = solve(
        library,
        the_book,
        EMPTY,
        goal,
        hint,
        proposer=proposer,
        similarity=similarity,
        timeout=TIMEOUT,
    )
    return Sample(
        query_set=query_set,
        proposer=proposer,
        seed=the_book.seed or 0,
        r=the_book.r or 0.0,
        goal=goal,
        status=res.status,
        solve_seconds=time.perf_counter() - t0,
        similarity_seconds=sim_seconds,
        first_ask=first_ask,
        expansions=res.expansions,
        library_size=len(library),
    )


def main() -> None:
    args = bench_args(__doc__, "two books only (a smoke test)")
    t_start = time.perf_counter()
    books = BOOKS[:2] if args.quick else BOOKS

    report = Report("library_hit", "2. Library hits: solve() latency", __doc__ or "")
    embedder, embedder_note = load_embedder(args.no_embeddings)
    proposers = ["naive"] + (["distance"] if embedder is not None else [])
    report.note(f"Proposers: {', '.join(proposers)}. Embeddings: {embedder_note}.")

    samples: list[Sample] = []
    learn_seconds = 0.0
    steps_total = sum(len(curriculum(book(s, r), leaf)) for s, r in books for leaf in LEAF_ITEMS)
    with progress() as bar:
        task = bar.add_task("curricula and hit queries", total=steps_total)
        for seed, r in books:
            the_book = book(seed, r)
            library = NPLibrary()
            for leaf in LEAF_ITEMS:
                t0 = time.perf_counter()
                learn_curricula(library, the_book, [leaf], on_step=lambda _s: bar.advance(task))
                learn_seconds += time.perf_counter() - t0
                for proposer in proposers:
                    for i in range(REPEATS):
                        samples.append(
                            ask(
                                library,
                                the_book,
                                leaf,
                                proposer,
                                embedder,
                                "after its curriculum",
                                first_ask=i == 0,
                            )
                        )
            for proposer in proposers:
                for leaf in LEAF_ITEMS:
                    # The hint was asked after the curriculum already: its vector is cached.
                    samples.append(
                        ask(
                            library,
                            the_book,
                            leaf,
                            proposer,
                            embedder,
                            "full library",
                            first_ask=False,
                        )
                    )

    rows = []
    for query_set in ("after its curriculum", "full library"):
        for proposer in proposers:
            group = [s for s in samples if s.query_set == query_set and s.proposer == proposer]
            t = summary([s.solve_seconds for s in group])
            sim = summary([s.similarity_seconds for s in group])
            solved = sum(s.status == "solved" for s in group)
            rows.append(
                (
                    query_set,
                    proposer,
                    len(group),
                    f"{solved}/{len(group)}",
                    ms(t["p50"]),
                    ms(t["p95"]),
                    ms(t["max"]),
                    ms(sim["p50"]) if proposer == "distance" else "–",
                    ms(sim["p95"]) if proposer == "distance" else "–",
                    f"{percentile([s.library_size for s in group], 50):.0f}",
                )
            )
            ok = t["p50"] < TARGET_MEDIAN and t["p95"] < TARGET_P95
            report.target(
                f"solve() {query_set}, {proposer}: median / p95",
                f"{ms(t['p50'])} / {ms(t['p95'])}",
                "< 50 ms / < 200 ms",
                ok,
            )
            if proposer == "distance":
                cold = [s.similarity_seconds for s in group if s.first_ask]
                value = f"{ms(sim['p50'])} / {ms(sim['p95'])}"
                if cold:
                    c = summary(cold)
                    value += f" (first ask of a hint: {ms(c['p50'])} / {ms(c['p95'])})"
                report.target(
                    f"similarity map {query_set}: median / p95 (separate)", value, "—", None
                )
    report.table(
        "solve() latency on library hits (wall clock, from an empty inventory)",
        (
            "queries",
            "proposer",
            "n",
            "solved",
            "solve p50",
            "solve p95",
            "solve max",
            "similarity p50",
            "similarity p95",
            "median library size",
        ),
        rows,
    )
    slow = sorted(samples, key=lambda s: -s.solve_seconds)[:8]
    report.table(
        "Slowest queries",
        ("queries", "proposer", "book", "goal", "status", "solve", "expansions", "library"),
        [
            (
                s.query_set,
                s.proposer,
                f"({s.seed}, {s.r})",
                s.goal,
                s.status,
                ms(s.solve_seconds),
                s.expansions,
                s.library_size,
            )
            for s in slow
        ],
    )
    report.note(
        f"Teaching the curricula took {learn_seconds:.1f} s in all "
        f"({steps_total} searches, not part of the figures)."
    )
    report.data = {"samples": [asdict(s) for s in samples], "embeddings": embedder_note}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
