"""Figures in the style of the paper: means with 95 % bootstrap CIs, sessions as faint dots."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display on servers and CI

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import to_hex

from natprog.analysis.bootstrap import summarise

COLOURS = {"dp": "#7f7f7f", "ds": "#1f77b4", "np": "#d62728"}


def _colour(condition: str, i: int) -> str:
    if condition in COLOURS:
        return COLOURS[condition]
    return to_hex(plt.get_cmap("tab10")(i % 10))


def _generation_panel(ax, sessions: pd.DataFrame, jitter_seed: int = 0) -> None:
    rng = np.random.default_rng(jitter_seed)
    for i, (condition, group) in enumerate(sessions.groupby("condition", sort=True)):
        colour = _colour(str(condition), i)
        s = summarise(group, ["generation"])
        ax.plot(s["generation"], s["mean"], "-o", ms=3, color=colour, label=str(condition).upper())
        ax.fill_between(s["generation"], s["ci_low"], s["ci_high"], color=colour, alpha=0.2)
        x = group["generation"] + rng.uniform(-0.15, 0.15, len(group))
        ax.scatter(x, group["items_built"], s=6, color=colour, alpha=0.15, linewidths=0)
    ax.set_xlabel("generation")
    ax.set_ylabel("items built")
    ax.grid(alpha=0.3)


def generation_figure(sessions: pd.DataFrame, path: Path, panel: str | None = "r") -> Path:
    """Items built vs generation, one line per condition, one panel per value of `panel`."""
    panels = sorted(sessions[panel].unique()) if panel and panel in sessions else [None]
    fig, axes = plt.subplots(
        1, len(panels), figsize=(4.2 * len(panels), 3.4), sharey=True, squeeze=False
    )
    for ax, value in zip(axes[0], panels, strict=True):
        data = sessions if value is None else sessions[sessions[panel] == value]
        _generation_panel(ax, data)
        if value is not None:
            ax.set_title(f"{panel} = {value:g}")
    axes[0][0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def results_figure(sessions: pd.DataFrame, path: Path) -> Path:
    """The paper's results figure: (A) items per condition, (B) per generation, (C) vs
    individual effort (log submissions), (D) vs collective effort (library size)."""
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    rng = np.random.default_rng(0)
    overall = summarise(sessions, ["condition"])
    for i, row in overall.iterrows():
        colour = _colour(str(row["condition"]), i)
        axes[0].bar(i, row["mean"], color=colour, alpha=0.7)
        axes[0].errorbar(
            i,
            row["mean"],
            yerr=[[row["mean"] - row["ci_low"]], [row["ci_high"] - row["mean"]]],
            color="k",
            capsize=4,
        )
        pts = sessions[sessions["condition"] == row["condition"]]["items_built"]
        axes[0].scatter(i + rng.uniform(-0.2, 0.2, len(pts)), pts, s=6, color="k", alpha=0.15)
    axes[0].set_xticks(range(len(overall)), [str(c).upper() for c in overall["condition"]])
    axes[0].set_ylabel("items built")
    axes[0].set_title("A  items built")
    _generation_panel(axes[1], sessions)
    axes[1].set_title("B  across generations")
    for ax, x, label, title in (
        (
            axes[2],
            np.log(sessions["submissions"].clip(lower=1)),
            "log submissions",
            "C  individual effort",
        ),
        (axes[3], sessions["library_size"], "library size", "D  collective effort"),
    ):
        for i, (condition, group) in enumerate(sessions.groupby("condition", sort=True)):
            colour = _colour(str(condition), i)
            gx = x[group.index]
            ax.scatter(gx, group["items_built"], s=8, color=colour, alpha=0.3, linewidths=0)
            if gx.nunique() > 1:
                slope, intercept = np.polyfit(gx, group["items_built"], 1)
                xs = np.linspace(gx.min(), gx.max(), 20)
                ax.plot(xs, intercept + slope * xs, color=colour, label=str(condition).upper())
        ax.set_xlabel(label)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[1].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
