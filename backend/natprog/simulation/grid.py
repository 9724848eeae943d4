"""The sensitivity grid: where does NP's advantage over DS hold?

For each cell (think time × solver limit × r) a design of seed-matched DS and NP chains is
simulated; the cell reports mean items built per session for each system, NP − DS, and a
95 % bootstrap CI of that difference over batches (the pairs of seed-matched chains: the
sessions of a chain are not independent).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from natprog.analysis.bootstrap import cluster_bootstrap_ci
from natprog.simulation.design import ChainSpec, SimilarityTable, run_chain
from natprog.simulation.user import SessionConfig, budget_for

GRID_COLUMNS = (
    "think_seconds", "solver_timeout", "budget_expansions", "r", "ds", "np", "diff",
    "ci_low", "ci_high", "sessions", "timeouts_np", "timeouts_ds",
)  # fmt: skip


@dataclass(frozen=True)
class Grid:
    thinks: Sequence[float]
    timeouts: Sequence[float]
    rs: Sequence[float]
    batches: int
    generations: int
    proposer: str = "distance"
    base_seed: int = 0

    @property
    def cells(self) -> list[tuple[float, float, float]]:
        return list(itertools.product(self.thinks, self.timeouts, self.rs))


def run_cell(
    grid: Grid, think: float, timeout: float, r: float, table: SimilarityTable | None
) -> tuple[dict, list[dict]]:
    config = SessionConfig(think_seconds=think, solver_timeout=timeout, proposer=grid.proposer)
    rows: list[dict] = []
    timeouts = {"ds": 0, "np": 0}
    for batch in range(1, grid.batches + 1):
        for system in ("ds", "np"):
            spec = ChainSpec(r, batch, system, grid.proposer, grid.generations, grid.base_seed,
                             config)  # fmt: skip
            chain = run_chain(spec, table)
            rows += chain
            timeouts[system] += sum(row["solver_timeouts"] for row in chain)
    data = pd.DataFrame(rows)
    wide = data.pivot_table(index=["batch", "generation"], columns="system", values="items_built")
    diffs = (wide["np"] - wide["ds"]).reset_index(name="diff")
    _, low, high = cluster_bootstrap_ci(diffs["diff"].to_numpy(), diffs["batch"].to_numpy())
    cell = {
        "think_seconds": think,
        "solver_timeout": timeout,
        "budget_expansions": budget_for(timeout),
        "r": r,
        "ds": float(wide["ds"].mean()),
        "np": float(wide["np"].mean()),
        "diff": float(diffs["diff"].mean()),
        "ci_low": low,
        "ci_high": high,
        "sessions": len(data),
        "timeouts_np": timeouts["np"],
        "timeouts_ds": timeouts["ds"],
    }
    return cell, rows


def run_grid(
    grid: Grid,
    table: SimilarityTable | None,
    on_cell: Callable[[dict], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per cell, every session)."""
    cells, sessions = [], []
    for think, timeout, r in grid.cells:
        cell, rows = run_cell(grid, think, timeout, r, table)
        cells.append(cell)
        sessions += [{**row, "think_seconds": think, "solver_timeout": timeout} for row in rows]
        if on_cell is not None:
            on_cell(cell)
    return pd.DataFrame(cells, columns=list(GRID_COLUMNS)), pd.DataFrame(sessions)


def grid_figure(cells: pd.DataFrame, path) -> None:
    """One heat map of NP − DS per r: think time (rows) × solver limit (columns), each cell
    labelled with the difference and its CI; hatched where the CI includes 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rs = sorted(cells["r"].unique())
    thinks = sorted(cells["think_seconds"].unique())
    timeouts = sorted(cells["solver_timeout"].unique())
    lim = max(0.5, float(np.abs(cells["diff"]).max()))
    fig, axes = plt.subplots(1, len(rs), figsize=(4.2 * len(rs), 3.8), squeeze=False)
    for ax, r in zip(axes[0], rs, strict=True):
        part = cells[cells["r"] == r]
        grid = np.full((len(thinks), len(timeouts)), np.nan)
        for _, c in part.iterrows():
            i, j = thinks.index(c["think_seconds"]), timeouts.index(c["solver_timeout"])
            grid[i, j] = c["diff"]
            sig = c["ci_low"] > 0 or c["ci_high"] < 0
            ax.text(j, i, f"{c['diff']:+.2f}\n[{c['ci_low']:+.2f}, {c['ci_high']:+.2f}]",
                    ha="center", va="center", fontsize=8,
                    fontweight="bold" if sig else "normal")  # fmt: skip
        im = ax.imshow(grid, cmap="RdBu", vmin=-lim, vmax=lim, aspect="auto")
        ax.set_xticks(range(len(timeouts)), [f"{t:g} s" for t in timeouts])
        ax.set_yticks(range(len(thinks)), [f"{t:g} s" for t in thinks])
        ax.set_xlabel("solver limit (paper's planner)")
        ax.set_ylabel("think time per request")
        ax.set_title(f"NP − DS items built, r = {r:g}")
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
