"""How long NP's plans are compared with the shortest possible.

Why: NP solves each sub-problem anew and the top-level search takes the first plan it finds,
not the shortest, so a plan may craft things it does not need. Wasted actions cost a
participant time and make the plans learnt into the library worse for everyone after them.
The figure is the ratio of a plan's length to RecipeBook.min_actions(item) — the fewest
actions that make the item from an empty inventory under that book.

For the all-A book (r = 0; every seed gives the same book) and six r = 0.5 books, an NP
library is taught the curricula of all 8 leaf items in turn (the planner at max_len 5, naive
proposer, empty inventory), and every solved curriculum query is scored; then each leaf is
asked again with the full library (naive, and distance when natprog.embeddings can load its
model), and every craftable item is asked under another book, book(seed + 100, 0.5), where
the library's decompositions fit only in part. DS runs the same curricula for comparison.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass

from common import (
    Learnt,
    Report,
    bench_args,
    curriculum_steps,
    fmt,
    learn_curricula,
    load_embedder,
    new_library,
    percentile,
    progress,
)
from natprog.craftlite import CRAFTABLE, EMPTY, LEAF_ITEMS, book, hint_for
from natprog.planning.search import solve

BOOKS: tuple[tuple[int, float], ...] = (
    (0, 0.0),
    (1, 0.5),
    (2, 0.5),
    (3, 0.5),
    (4, 0.5),
    (5, 0.5),
    (6, 0.5),
)
OTHER_OFFSET = 100  # the full library is also asked every item under book(seed + 100, 0.5)


@dataclass(frozen=True)
class Scored:
    source: str  # "curriculum" | "leaf, full library (<proposer>)"
    system: str
    seed: int
    r: float
    item: str
    status: str
    actions: int
    min_actions: int

    @property
    def ratio(self) -> float:
        return self.actions / self.min_actions


def main() -> None:
    args = bench_args(__doc__, "two books only (a smoke test)")
    t_start = time.perf_counter()
    books = BOOKS[:2] if args.quick else BOOKS
    report = Report("plan_quality", "5. Plan quality: plan length / minimum", __doc__ or "")
    embedder, embedder_note = load_embedder(args.no_embeddings)
    proposers = ["naive"] + (["distance"] if embedder is not None else [])
    report.note(
        f"Proposers for the full-library queries: {', '.join(proposers)}. "
        f"Embeddings: {embedder_note}."
    )

    scored: list[Scored] = []
    total = sum(len(curriculum_steps(book(s, r), LEAF_ITEMS)) for s, r in books) * 2
    with progress() as bar:
        task = bar.add_task("curricula (NP and DS)", total=total)

        def keep(step: Learnt) -> None:
            bar.advance(task)
            scored.append(
                Scored(
                    "curriculum",
                    step.system,
                    step.seed or 0,
                    step.r or 0.0,
                    step.item,
                    step.status,
                    step.actions,
                    step.min_actions,
                )
            )

        for system in ("np", "ds"):
            for seed, r in books:
                the_book = book(seed, r)
                library = new_library(system)
                learn_curricula(library, the_book, LEAF_ITEMS, on_step=keep)
                if system != "np":
                    continue
                other = book(seed + OTHER_OFFSET, 0.5)
                asks = [(p, the_book, leaf) for p in proposers for leaf in LEAF_ITEMS]
                asks += [("naive", other, item) for item in CRAFTABLE]
                for proposer, qbook, item in asks:
                    hint = hint_for(qbook, item)
                    similarity: Mapping[str, float] | None = None
                    if proposer == "distance":
                        from natprog.embeddings import library_similarity

                        similarity = library_similarity(library, hint, embedder)
                    res = solve(
                        library,
                        qbook,
                        EMPTY,
                        item,
                        hint,
                        proposer=proposer,
                        similarity=similarity,
                        timeout=10.0,
                    )
                    scored.append(
                        Scored(
                            f"item, full library ({proposer})"
                            if qbook is the_book
                            else "all items, other book (naive)",
                            "np",
                            qbook.seed or 0,
                            qbook.r or 0.0,
                            item,
                            res.status,
                            len(res.action_codes),
                            qbook.min_actions(item),
                        )
                    )

    rows = []
    groups: list[tuple[str, str, float | None]] = [
        ("curriculum", "np", None),
        ("curriculum", "np", 0.0),
        ("curriculum", "np", 0.5),
        ("curriculum", "ds", None),
    ] + [(f"leaf, full library ({p})", "np", None) for p in proposers]
    groups.append(("all items, other book (naive)", "np", None))
    for source, system, r in groups:
        g = [
            s
            for s in scored
            if s.source == source and s.system == system and (r is None or s.r == r)
        ]
        solved = [s for s in g if s.status == "solved"]
        ratios = [s.ratio for s in solved]
        label = f"{source}, {system.upper()}" + ("" if r is None else f", r = {r}")
        rows.append(
            (
                label,
                f"{len(solved)}/{len(g)}",
                fmt(percentile(ratios, 50), 3),
                fmt(sum(ratios) / len(ratios), 3) if ratios else "–",
                fmt(max(ratios), 3) if ratios else "–",
                f"{sum(x > 1 for x in ratios)}",
                f"{sum(x < 1 for x in ratios)}",
            )
        )
        if (source, system, r) == ("curriculum", "np", None):
            report.target(
                "NP plan length / min_actions, curriculum queries: median / mean / max",
                f"{fmt(percentile(ratios, 50), 3)} / {fmt(sum(ratios) / len(ratios), 3)} / "
                f"{fmt(max(ratios), 3)} over {len(ratios)} solved",
                "— (1.0 is optimal)",
                None,
            )
    report.table(
        "Plan length / RecipeBook.min_actions(item), solved queries from an empty inventory",
        ("queries", "solved", "median", "mean", "max", "longer than min", "shorter than min"),
        rows,
    )
    worst = sorted((s for s in scored if s.status == "solved"), key=lambda s: -s.ratio)[:10]
    report.table(
        "Longest plans relative to the minimum",
        ("queries", "system", "book", "item", "actions", "min", "ratio"),
        [
            (
                s.source,
                s.system,
                f"({s.seed}, {s.r})",
                s.item,
                s.actions,
                s.min_actions,
                fmt(s.ratio, 3),
            )
            for s in worst
        ],
    )
    report.data = {"scored": [asdict(s) | {"ratio": s.ratio} for s in scored]}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
