"""Adaptation to new dynamics: a library learnt under one book, queried under 20 others.

Why: the paper's claim is that NP libraries transfer to new recipe books better than DS
programs, because an NP sub-problem is re-solved in the new context while a DS program
replays fixed actions. This measures the share of queries each system solves when the book
changes under a library, with the study simulation's 10 s solver timeout.

A library of each system is taught the curricula of all 8 leaf items under book(0, 0.5) (the
planner at max_len 5, naive proposer). The queries are the 6 goals of context(seed, 0.5) for
the 20 seeds 1…20, each asked from an empty inventory with the new book's hint_for; NP and
DS are asked each query one after the other. As a finer-grained view, every craftable item
(25) under the same 20 books is asked too. The main figures use the naive proposer (no
model); when natprog.embeddings can load its model, the goal queries are also asked with the
distance proposer (similarity map computed by the caller and passed in).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import asdict, dataclass

from common import (
    SYSTEMS,
    Report,
    bench_args,
    learn_curricula,
    load_embedder,
    ms,
    new_library,
    percentile,
    progress,
)
from natprog.craftlite import CRAFTABLE, EMPTY, LEAF_ITEMS, book, context, hint_for
from natprog.planning.search import solve

TRAIN_SEED = 0
R = 0.5
QUERY_SEEDS = tuple(range(1, 21))
TIMEOUT = 10.0


@dataclass(frozen=True)
class Answer:
    query_set: str  # "goals" | "all items"
    proposer: str
    system: str
    seed: int
    goal: str
    leaf: bool
    status: str
    seconds: float
    actions: int


def main() -> None:
    args = bench_args(__doc__, "4 query books only (smoke test)")
    t_start = time.perf_counter()
    seeds = QUERY_SEEDS[:4] if args.quick else QUERY_SEEDS

    report = Report("adaptation", "3. Adaptation to new books: NP vs DS", __doc__ or "")
    embedder, embedder_note = load_embedder(args.no_embeddings)
    proposers = ["naive"] + (["distance"] if embedder is not None else [])
    report.note(f"Proposers: {', '.join(proposers)}. Embeddings: {embedder_note}.")

    train = book(TRAIN_SEED, R)
    libraries = {}
    t0 = time.perf_counter()
    for system in SYSTEMS:
        lib = new_library(system)
        learnt = learn_curricula(lib, train, LEAF_ITEMS)
        libraries[system] = lib
        failed = sum(s.status != "solved" for s in learnt)
        report.note(
            f"{system.upper()} library: {len(lib)} entries from {len(learnt)} curriculum "
            f"searches ({failed} failed)."
        )
    learn_seconds = time.perf_counter() - t0

    work: list[tuple[str, str, int, str]] = []
    for proposer in proposers:
        for seed in seeds:
            work += [("goals", proposer, seed, g) for g in context(seed, R).goals]
    for seed in seeds:
        work += [("all items", "naive", seed, g) for g in CRAFTABLE]

    answers: list[Answer] = []
    with progress() as bar:
        task = bar.add_task("queries (NP and DS each)", total=len(work))
        for query_set, proposer, seed, goal in work:
            the_book = book(seed, R)
            hint = hint_for(the_book, goal)
            for system in SYSTEMS:
                lib = libraries[system]
                similarity: Mapping[str, float] | None = None
                if proposer == "distance":
                    from natprog.embeddings import library_similarity

                    similarity = library_similarity(lib, hint, embedder)
                res = solve(
                    lib,
                    the_book,
                    EMPTY,
                    goal,
                    hint,
                    proposer=proposer,
                    similarity=similarity,
                    timeout=TIMEOUT,
                )
                answers.append(
                    Answer(
                        query_set=query_set,
                        proposer=proposer,
                        system=system,
                        seed=seed,
                        goal=goal,
                        leaf=goal in LEAF_ITEMS,
                        status=res.status,
                        seconds=res.seconds,
                        actions=len(res.action_codes),
                    )
                )
            bar.advance(task)

    def group(query_set: str, proposer: str, system: str, leaf: bool | None = None) -> list[Answer]:
        return [
            a
            for a in answers
            if a.query_set == query_set
            and a.proposer == proposer
            and a.system == system
            and (leaf is None or a.leaf == leaf)
        ]

    rows = []
    sets: list[tuple[str, str, bool | None, str]] = [
        ("goals", p, None, f"goals of context(seed, {R}), {p}") for p in proposers
    ]
    sets += [
        ("all items", "naive", False, "intermediate items (17), naive"),
        ("all items", "naive", True, "leaf items (8), naive"),
    ]
    for query_set, proposer, leaf, label in sets:
        for system in SYSTEMS:
            g = group(query_set, proposer, system, leaf)
            statuses = Counter(a.status for a in g)
            solved = statuses["solved"]
            rows.append(
                (
                    label,
                    system.upper(),
                    len(g),
                    f"{solved} ({100 * solved / len(g):.1f}%)",
                    statuses["failed"],
                    statuses["timeout"],
                    ms(percentile([a.seconds for a in g], 50)),
                    f"{sum(a.seconds for a in g):.1f} s",
                )
            )
        if query_set == "goals":
            np_ = group(query_set, proposer, "np")
            ds_ = group(query_set, proposer, "ds")
            np_share = sum(a.status == "solved" for a in np_) / len(np_)
            ds_share = sum(a.status == "solved" for a in ds_) / len(ds_)
            report.target(
                f"share of goal queries solved, {proposer} (NP vs DS)",
                f"NP {100 * np_share:.1f}% vs DS {100 * ds_share:.1f}% ({len(np_)} queries each)",
                "none (the paper expects NP ≥ DS)",
                None,
            )
    report.table(
        f"Library of book({TRAIN_SEED}, {R}), queries under books {seeds[0]}…{seeds[-1]} "
        f"(r = {R}), timeout {TIMEOUT:.0f} s",
        ("queries", "system", "n", "solved", "failed", "timeout", "median time", "total time"),
        rows,
    )
    # Which queries only one of the systems solves.
    by_key: dict[tuple[str, str, int, str], dict[str, str]] = {}
    for a in answers:
        by_key.setdefault((a.query_set, a.proposer, a.seed, a.goal), {})[a.system] = a.status
    only = Counter()
    for (query_set, proposer, _seed, _goal), st in by_key.items():
        np_ok, ds_ok = st.get("np") == "solved", st.get("ds") == "solved"
        only[
            (
                query_set,
                proposer,
                "both"
                if np_ok and ds_ok
                else "NP only"
                if np_ok
                else "DS only"
                if ds_ok
                else "neither",
            )
        ] += 1
    report.table(
        "Who solves what",
        ("queries", "proposer", "both", "NP only", "DS only", "neither"),
        [
            (qs, p, *(only[(qs, p, k)] for k in ("both", "NP only", "DS only", "neither")))
            for qs, p in dict.fromkeys((k[0], k[1]) for k in by_key)
        ],
    )
    total = len(answers)
    report.note(
        f"{total} solve() calls ({len(work)} queries × 2 systems), "
        f"{sum(a.seconds for a in answers):.1f} s of search; teaching the two libraries took "
        f"{learn_seconds:.1f} s."
    )
    report.data = {"answers": [asdict(a) for a in answers], "embeddings": embedder_note}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
