"""The simulation's sensitivity grid: NP − DS items built per cell of think time × solver
limit × r, with a 95 % bootstrap CI over batches (seed-matched chain pairs).

Why: in the earlier simulation the solver limit never bound, so NP's advantage came from the
simulated user's think time alone. Here the budget binds as the paper's did (per-request
expansions calibrated to the paper's planner, `simulation.user.budget_for`), the session's
time is consumed by the searches, and hints are written in human styles. Writes
docs/figures/sensitivity_grid.png and bench/results/simulation_grid.csv.
"""

from __future__ import annotations

import argparse
import time

from common import BENCH_DIR, RESULTS_DIR, Report
from natprog.simulation.grid import Grid, grid_figure, run_grid
from natprog.simulation.runner import similarity_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 2×2×1 grid (a smoke test)")
    parser.add_argument("--batches", type=int, default=5)
    parser.add_argument("--generations", type=int, default=10)
    args = parser.parse_args()
    if args.quick:
        grid = Grid((2.0, 10.0), (10.0, 30.0), (0.5,), 2, 4)
    else:
        grid = Grid((2.0, 5.0, 10.0), (5.0, 10.0, 30.0), (0.25, 0.5, 0.75), args.batches,
                    args.generations)  # fmt: skip
    t0 = time.perf_counter()
    table = similarity_table()
    done = []

    def progress(cell: dict) -> None:
        done.append(cell)
        print(f"[{len(done)}/{len(grid.cells)}] think {cell['think_seconds']:g} s, "
              f"limit {cell['solver_timeout']:g} s, r {cell['r']:g}: NP − DS "
              f"{cell['diff']:+.2f} [{cell['ci_low']:+.2f}, {cell['ci_high']:+.2f}]",
              flush=True)  # fmt: skip

    cells, sessions = run_grid(grid, table, progress)
    RESULTS_DIR.mkdir(exist_ok=True)
    cells.to_csv(RESULTS_DIR / "simulation_grid.csv", index=False, float_format="%.4f")
    sessions.to_csv(RESULTS_DIR / "simulation_grid_sessions.csv", index=False)
    figure = BENCH_DIR.parent / "docs" / "figures" / "sensitivity_grid.png"
    figure.parent.mkdir(parents=True, exist_ok=True)
    grid_figure(cells, figure)
    report = Report("simulation_grid", "Simulation sensitivity grid", __doc__ or "")
    report.table(
        f"NP − DS items built per session ({grid.batches} batches × {grid.generations} "
        "generations per cell, distance proposer, human-style hints)",
        ("think", "limit", "budget (exp.)", "r", "DS", "NP", "NP − DS", "95 % CI",
         "timeouts NP / DS"),
        [
            (f"{c['think_seconds']:g} s", f"{c['solver_timeout']:g} s", c["budget_expansions"],
             c["r"], f"{c['ds']:.2f}", f"{c['np']:.2f}", f"{c['diff']:+.2f}",
             f"[{c['ci_low']:+.2f}, {c['ci_high']:+.2f}]",
             f"{c['timeouts_np']} / {c['timeouts_ds']}")
            for _, c in cells.iterrows()
        ],
    )  # fmt: skip
    report.save(time.perf_counter() - t0)


if __name__ == "__main__":
    main()
