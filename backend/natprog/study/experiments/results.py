"""Live results for the experimenter: the paper's analyses on the sessions so far."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import pandas as pd
from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.analysis import effort_effects, generation_trends, summarise
from natprog.db.models import LibraryEntry, StudySession
from natprog.states import LibraryStatus, SessionStatus
from natprog.study.experiments.views import (
    EffortRow,
    GenerationRow,
    Results,
    ResultSession,
    SummaryRow,
    TrendRow,
)
from natprog.systems import entry_key

# Below these a regression is not shown: with fewer completed sessions (or generations)
# in a condition a slope or an effect and its p-value say nothing.
MIN_SESSIONS = 4
MIN_GENERATIONS = 2


def unique_library_sizes(db: Session, sessions: Sequence[StudySession]) -> dict[int, int]:
    """session id -> the paper's library size when it began: unique successful interactions
    committed to its chain by earlier generations (`library_entries` counts repeats)."""
    chains = {s.chain_id for s in sessions}
    keys: dict[int, list[tuple[int, str]]] = {c: [] for c in chains}
    if chains:
        for chain_id, generation, entry in db.execute(
            select(LibraryEntry.chain_id, LibraryEntry.generation, LibraryEntry.entry).where(
                LibraryEntry.chain_id.in_(chains),
                LibraryEntry.status == LibraryStatus.COMMITTED,
            )
        ):
            keys[chain_id].append((generation, entry_key(entry)))
    return {s.id: len({k for g, k in keys[s.chain_id] if g < s.generation}) for s in sessions}


def sessions_table(db: Session, experiment_id: str, include_pilot: bool = False) -> pd.DataFrame:
    """One row per completed session, in the analysis package's tidy form (pilot sessions
    only if asked for)."""
    query = select(StudySession).where(
        StudySession.experiment_id == experiment_id, StudySession.status == SessionStatus.COMPLETED
    )
    if not include_pilot:
        query = query.where(StudySession.pilot.is_(False))
    rows = db.scalars(query.order_by(StudySession.id)).all()
    unique = unique_library_sizes(db, rows)
    return pd.DataFrame(
        [
            {
                "session_id": s.id,
                "condition": s.condition,
                "chain": str(s.chain_id),
                "generation": s.generation,
                "items_built": len(s.built),
                "submissions": s.submissions,
                "library_size": unique[s.id],
                "library_entries": s.library_size_start,
                "seed": s.seed,
            }
            for s in rows
        ],
        columns=[
            "session_id",
            "condition",
            "chain",
            "generation",
            "items_built",
            "submissions",
            "library_size",
            "library_entries",
            "seed",
        ],
    )


def _records(df: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    for row in df.to_dict(orient="records"):
        out.append(
            {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        )
    return out


def shortfall(data: pd.DataFrame) -> str | None:
    """Why the regressions are not shown yet, or None when every condition has enough."""
    if data.empty:
        return "no completed sessions yet"
    short = []
    for condition, group in data.groupby("condition", sort=True):
        n, generations = len(group), group["generation"].nunique()
        if n < MIN_SESSIONS or generations < MIN_GENERATIONS:
            short.append(f"{condition}: {n} session(s) over {generations} generation(s)")
    if not short:
        return None
    return (
        f"not enough data yet: each condition needs at least {MIN_SESSIONS} completed "
        f"sessions over {MIN_GENERATIONS} generations ({'; '.join(short)})"
    )


def _with_n(rows: list[dict[str, Any]], data: pd.DataFrame, key: str) -> list[dict[str, Any]]:
    """Every estimate with the sessions (and chains) it rests on: a condition's slope on that
    condition's sessions; a difference or an effort model on all of them."""
    for row in rows:
        own = key == "trends" and row.get("term") == "slope"
        part = data[data["condition"] == row["condition"]] if own else data
        row["n"], row["n_chains"] = len(part), int(part["chain"].nunique())
    return rows


# The export's sessions.csv columns (natprog.study.export.columns) that make the tidy form.
EXPORT_COLUMNS = {
    "id": "session_id",
    "condition": "condition",
    "chain_id": "chain",
    "generation": "generation",
    "goals_built": "items_built",
    "submissions": "submissions",
    "library_unique_start": "library_size",
    "library_size_start": "library_entries",
    "seed": "seed",
}


def tidy_export(data: pd.DataFrame) -> pd.DataFrame:
    """An export's sessions.csv in the tidy form `sessions_table` gives (completed sessions
    only), so `natprog analyze` runs on an export as on a simulation's sessions."""
    missing = [c for c in [*EXPORT_COLUMNS, "status"] if c not in data]
    if missing:
        raise ValueError(f"not an export's sessions table: no column(s) {', '.join(missing)}")
    done = data[data["status"] == SessionStatus.COMPLETED]
    tidy = done[list(EXPORT_COLUMNS)].rename(columns=EXPORT_COLUMNS).reset_index(drop=True)
    tidy["chain"] = tidy["chain"].astype(str)
    return tidy


def results(db: Session, experiment_id: str, include_pilot: bool = False) -> Results:
    """The paper's analyses on the completed sessions. The rows come from the analysis
    package's data frames, whose columns are not typed: each is validated into its row model
    (columns the answer does not show are left out)."""
    data = sessions_table(db, experiment_id, include_pilot)
    sessions = [ResultSession.model_validate(r) for r in _records(data)]
    why = shortfall(data)
    if data.empty:
        return Results(
            n_sessions=0,
            sessions=sessions,
            by_condition=[],
            by_generation=[],
            trends=[],
            effort=[],
            trends_error=why,
            effort_error=why,
        )
    trends, trends_error = _fitted(data, generation_trends, "trends", why)
    effort, effort_error = _fitted(data, effort_effects, "effort", why)
    return Results(
        n_sessions=len(data),
        sessions=sessions,
        by_condition=[
            SummaryRow.model_validate(r) for r in _records(summarise(data, ["condition"]))
        ],
        by_generation=[
            GenerationRow.model_validate(r)
            for r in _records(summarise(data, ["condition", "generation"]))
        ],
        trends=[TrendRow.model_validate(r) for r in trends],
        effort=[EffortRow.model_validate(r) for r in effort],
        trends_error=trends_error,
        effort_error=effort_error,
    )


def _fitted(
    data: pd.DataFrame, fit: Callable[[pd.DataFrame], pd.DataFrame], key: str, why: str | None
) -> tuple[list[dict[str, Any]], str | None]:
    """A regression's rows with their n, or none and why: too little data (`why`), or the
    model could not be fitted."""
    if why is not None:
        return [], why
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # degenerate fits warn
            return _with_n(_records(fit(data)), data, key), None
    except Exception as err:
        return [], f"the model could not be fitted ({type(err).__name__})"
