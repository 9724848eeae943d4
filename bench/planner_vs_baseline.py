"""The optimised planner against the paper's literal enumeration, side by side.

Why: `planning/search.py` claims to find exactly the baseline's first plan while sharing
work (prefix sharing, memoised sub-problems, de-duplicated states). This checks both halves
of the claim on one fixed set of queries: the answers agree (same solvable set, same
actions) and the planner is faster — the issue's target is ≥ 20× at the median.

Libraries are learnt by curricula (the planner at the study's max_len 5, naive proposer);
queries are then asked of both searches with max_len 4, because the baseline enumerates
42^5 ≈ 130 million top-level sequences for a query that is unsolvable at max_len 5 and would
not finish in minutes. Queries are solvable and unsolvable ones: the curriculum items under
the library's book, items the library has not learnt, and the learnt items under another
book (r = 0.5) asked with that book's hint. The naive proposer makes both deterministic.
Planner and baseline run one after the other on each query, so machine load affects both;
times are wall-clock per solve() call, the median of repeated runs for queries that take
less than 20 ms (see `common.timed`), so that microsecond queries are not decided by one
scheduler tick.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, dataclass
from functools import partial

from common import (
    SYSTEMS,
    Report,
    learn_curricula,
    ms,
    new_library,
    percentile,
    progress,
    timed,
)
from natprog.craftlite import CRAFTABLE, EMPTY, LEAF_ITEMS, RAW, RecipeBook, book, hint_for
from natprog.planning.baseline import baseline_solve
from natprog.planning.search import solve

MAX_LEN_COMPARED = 4
BUDGET_SECONDS = 120.0  # per query and search: far above what the baseline needs here
TARGET_SPEEDUP = 20.0


@dataclass(frozen=True)
class Setup:
    """A library learnt on book(seed, r) from the curricula of `leaves`, and a second book."""

    seed: int
    r: float
    leaves: tuple[str, ...]
    other_seed: int  # book(other_seed, 0.5): the "different book" queries

    @property
    def name(self) -> str:
        return f"book({self.seed}, {self.r}) {'+'.join(self.leaves)}"


# r = 0 is the all-A book whatever the seed, so the r = 0 setups differ by their leaves.
SETUPS: tuple[Setup, ...] = (
    Setup(0, 0.0, ("hut", "bed"), 101),
    Setup(0, 0.0, ("pinwheel",), 102),
    Setup(1, 0.5, ("bread",), 103),
    Setup(2, 0.5, ("hut", "bed"), 104),
    Setup(3, 0.5, ("light_bulb",), 105),
)


@dataclass
class Query:
    system: str
    setup: str
    kind: str  # same-book learnt | same-book not learnt | other book
    book_seed: int
    book_r: float
    goal: str
    planner_status: str = ""
    planner_seconds: float = 0.0
    planner_expansions: int = 0
    baseline_status: str = ""
    baseline_seconds: float = 0.0
    baseline_expansions: int = 0
    same_actions: bool = False
    plan_actions: int = 0

    @property
    def finished(self) -> bool:
        return self.baseline_status in ("solved", "failed") and self.planner_status in (
            "solved",
            "failed",
        )

    @property
    def speedup(self) -> float:
        return self.baseline_seconds / max(self.planner_seconds, 1e-9)

    @property
    def expansion_ratio(self) -> float:
        return self.baseline_expansions / max(self.planner_expansions, 1)


def queries_for(setup: Setup, learnt: list[str]) -> list[tuple[str, RecipeBook, str]]:
    """The fixed queries of one library: (kind, book, goal).

    - reuse: each learnt leaf under the library's book (a known solution, length 1);
    - needs search: items not learnt under the same book — the first two in table order
      (raw inputs only: three primitives), the first whose recipe has one learnt crafted
      input and one raw input (four steps), and the first leaf not learnt (unsolvable);
    - other book: the learnt leaves and two learnt intermediate items under another book
      (r = 0.5), asked with that book's hint: solvable only where the recipes coincide.
    """
    same = book(setup.seed, setup.r)
    other = book(setup.other_seed, 0.5)
    out: list[tuple[str, RecipeBook, str]] = [("reuse", same, g) for g in setup.leaves]
    not_learnt = [g for g in CRAFTABLE if g not in learnt]
    out += [("needs search", same, g) for g in not_learnt[:2]]
    one_step = [
        g
        for g in not_learnt
        if sum(x in learnt for x in same.recipe(g)) == 1 and any(x in RAW for x in same.recipe(g))
    ]
    out += [("needs search", same, g) for g in one_step[:1]]
    out.append(("needs search", same, next(g for g in LEAF_ITEMS if g not in learnt)))
    intermediate = [g for g in learnt if g not in setup.leaves]
    out += [("other book", other, g) for g in (*setup.leaves, *intermediate[-2:])]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two setups only (a smoke test)")
    args = parser.parse_args()
    t_start = time.perf_counter()
    setups = SETUPS[:2] if args.quick else SETUPS

    report = Report("planner_vs_baseline", "1. Planner vs literal baseline", __doc__ or "")
    plans: list[tuple[str, Setup, object, list[str]]] = []
    with progress() as bar:
        task = bar.add_task("learning curricula", total=len(setups) * len(SYSTEMS))
        for system in SYSTEMS:
            for setup in setups:
                lib = new_library(system)
                the_book = book(setup.seed, setup.r)
                steps = learn_curricula(lib, the_book, setup.leaves)
                learnt = list(dict.fromkeys(s.item for s in steps if s.status == "solved"))
                plans.append((system, setup, lib, learnt))
                bar.advance(task)

        work = [
            (system, setup, lib, q)
            for system, setup, lib, learnt in plans
            for q in queries_for(setup, learnt)
        ]
        results: list[Query] = []
        task = bar.add_task("planner vs baseline", total=len(work))
        for system, setup, lib, (kind, the_book, goal) in work:
            hint = hint_for(the_book, goal)
            settings = {
                "proposer": "naive",
                "timeout": BUDGET_SECONDS,
                "max_len": MAX_LEN_COMPARED,
            }
            args = (lib, the_book, EMPTY, goal, hint)
            p, p_seconds = timed(partial(solve, *args, **settings))  # type: ignore[arg-type]
            b, b_seconds = timed(partial(baseline_solve, *args, **settings))  # type: ignore[arg-type]
            results.append(
                Query(
                    system=system,
                    setup=setup.name,
                    kind=kind,
                    book_seed=the_book.seed or 0,
                    book_r=the_book.r or 0.0,
                    goal=goal,
                    planner_status=p.status,
                    planner_seconds=p_seconds,
                    planner_expansions=p.expansions,
                    baseline_status=b.status,
                    baseline_seconds=b_seconds,
                    baseline_expansions=b.expansions,
                    same_actions=p.actions == b.actions,
                    plan_actions=len(p.action_codes),
                )
            )
            bar.advance(task)

    finished = [q for q in results if q.finished]
    agree_status = [q for q in finished if q.planner_status == q.baseline_status]
    agree_actions = [q for q in finished if q.same_actions]
    disagreements = [
        q for q in finished if q.planner_status != q.baseline_status or not q.same_actions
    ]

    def row(label: str, qs: list[Query]) -> list[object]:
        sp = [q.speedup for q in qs]
        ex = [q.expansion_ratio for q in qs]
        if not qs:
            return [label, 0, "–", "–", "–", "–", "–", "–", "–", "–"]
        return [
            label,
            len(qs),
            f"{percentile(sp, 50):.1f}×",
            f"{min(sp):.2f}×",
            f"{max(sp):.0f}×",
            f"{percentile(ex, 50):.1f}×",
            f"{min(ex):.2f}×",
            f"{max(ex):.0f}×",
            ms(percentile([q.planner_seconds for q in qs], 50)),
            ms(percentile([q.baseline_seconds for q in qs], 50)),
        ]

    headers = (
        "queries",
        "n",
        "median speed-up (s)",
        "min",
        "max",
        "median expansions ratio",
        "min",
        "max",
        "planner median",
        "baseline median",
    )
    solved = [q for q in finished if q.baseline_status == "solved"]
    failed = [q for q in finished if q.baseline_status == "failed"]
    searched = [q for q in finished if q.kind != "reuse"]
    rows = [
        row("all", finished),
        row("all but reuse", searched),
        row("solvable", solved),
        row("unsolvable", failed),
    ]
    rows += [row(f"system {s}", [q for q in finished if q.system == s]) for s in SYSTEMS]
    rows += [row(f"r = {r}", [q for q in finished if q.book_r == r]) for r in (0.0, 0.5)]
    kinds = list(dict.fromkeys(q.kind for q in finished))
    rows += [row(k, [q for q in finished if q.kind == k]) for k in kinds]
    report.table(
        f"Baseline / planner on {len(finished)} queries (max_len {MAX_LEN_COMPARED}, naive)",
        headers,
        rows,
    )
    report.table(
        "Agreement",
        ("check", "result"),
        [
            ("queries", len(results)),
            ("both finished within the budget", len(finished)),
            ("same status (solvable or not)", f"{len(agree_status)} / {len(finished)}"),
            ("same actions", f"{len(agree_actions)} / {len(finished)}"),
            ("solvable / unsolvable", f"{len(solved)} / {len(failed)}"),
            (
                "total seconds planner / baseline",
                f"{sum(q.planner_seconds for q in results):.2f} / "
                f"{sum(q.baseline_seconds for q in results):.1f}",
            ),
        ],
    )
    if disagreements:
        report.table(
            "Disagreements",
            ("system", "setup", "goal", "book", "planner", "baseline", "same actions"),
            [
                (
                    q.system,
                    q.setup,
                    q.goal,
                    f"({q.book_seed}, {q.book_r})",
                    q.planner_status,
                    q.baseline_status,
                    q.same_actions,
                )
                for q in disagreements
            ],
        )
    speedups = [q.speedup for q in finished]
    median = percentile(speedups, 50)
    report.target(
        "median speed-up, seconds (baseline / planner)",
        f"{median:.1f}× (min {min(speedups):.2f}×, max {max(speedups):.0f}×)",
        f"≥ {TARGET_SPEEDUP:.0f}×",
        median >= TARGET_SPEEDUP,
    )
    ex = [q.expansion_ratio for q in finished]
    report.target(
        "median expansions ratio (baseline / planner)",
        f"{percentile(ex, 50):.1f}× (min {min(ex):.2f}×, max {max(ex):.0f}×)",
        "—",
        None,
    )
    report.target(
        "same solvable set and same actions",
        f"{len(agree_status)} / {len(finished)} status, "
        f"{len(agree_actions)} / {len(finished)} actions",
        "all",
        not disagreements and len(finished) == len(results),
    )
    report.table(
        "Every query",
        (
            "system",
            "library",
            "query",
            "goal",
            "status",
            "plan",
            "planner",
            "baseline",
            "speed-up",
            "expansions ×",
        ),
        [
            (
                q.system,
                q.setup,
                f"{q.kind} ({q.book_seed}, {q.book_r})",
                q.goal,
                q.planner_status
                if q.planner_status == q.baseline_status
                else f"{q.planner_status}≠{q.baseline_status}",
                q.plan_actions or "–",
                ms(q.planner_seconds),
                ms(q.baseline_seconds),
                f"{q.speedup:.1f}×",
                f"{q.expansion_ratio:.1f}×",
            )
            for q in results
        ],
        echo=False,
    )
    report.data = {"queries": [asdict(q) for q in results], "median_speedup": median}
    report.save(time.perf_counter() - t_start)


if __name__ == "__main__":
    main()
