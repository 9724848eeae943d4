"""The planner against the literal enumeration on thousands of random problems.

Why: `planning/search.py` must return the literal enumeration's first plan (status,
actions and tree) on every problem, including those where sub-problems have several
decompositions that leave items in the slots, start states hold items, similarity maps
reorder the beam, and beams and lengths are short. The unit test runs 300 cases of
`natprog.planning.differential`; this runs many more (seeds 0…N-1; the test's are the
first 300). A case whose baseline runs out of its 200,000 expansions is not compared.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from common import Report, progress
from natprog.planning.differential import compare, random_case

CASES = 3000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="300 cases (a smoke test)")
    parser.add_argument("--cases", type=int, default=CASES)
    args = parser.parse_args()
    n = 300 if args.quick else args.cases
    t0 = time.perf_counter()
    seen: Counter[str] = Counter()
    by_family: Counter[tuple[str, str]] = Counter()
    bad = []
    with progress() as bar:
        task = bar.add_task("random problems", total=n)
        for seed in range(n):
            case = random_case(seed)
            outcome = compare(case)
            bar.advance(task)
            if not outcome.compared:
                seen["baseline out of budget"] += 1
                continue
            status = outcome.baseline["status"]
            seen[status] += 1
            by_family[(case.system, status)] += 1
            if not outcome.agree:
                bad.append(outcome)
    compared = n - seen["baseline out of budget"]
    report = Report("planner_differential", "1b. Planner vs literal baseline, random problems",
                    __doc__ or "")  # fmt: skip
    report.target(
        "disagreements in status, actions or tree",
        f"{len(bad)} / {compared} compared ({seen['baseline out of budget']} not compared)",
        "0",
        not bad,
    )
    report.table(
        f"{n} random problems",
        ("system", "solved", "failed"),
        [(s, by_family[(s, "solved")], by_family[(s, "failed")]) for s in ("np", "ds")],
    )
    if bad:
        report.table(
            "Disagreements",
            ("seed", "planner", "baseline", "planner actions", "baseline actions"),
            [
                (
                    o.case.seed,
                    o.planner["status"],
                    o.baseline["status"],
                    len(o.planner["actions"]),
                    len(o.baseline["actions"]),
                )
                for o in bad
            ],
        )
    report.data = {"cases": n, "compared": compared, "disagreements": [o.case.seed for o in bad]}
    report.save(time.perf_counter() - t0)


if __name__ == "__main__":
    main()
