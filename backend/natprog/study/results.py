"""Live results for the experimenter: the paper's analyses on the sessions so far."""

from __future__ import annotations

import math
import warnings
from typing import Any

import pandas as pd
from sqlalchemy import select
from sqlalchemy.orm import Session

from natprog.analysis import effort_effects, generation_trends, summarise
from natprog.db.models import StudySession


def sessions_table(db: Session, experiment_id: str) -> pd.DataFrame:
    """One row per completed session, in the analysis package's tidy form."""
    rows = db.scalars(
        select(StudySession)
        .where(StudySession.experiment_id == experiment_id, StudySession.status == "completed")
        .order_by(StudySession.id)
    ).all()
    return pd.DataFrame(
        [
            {
                "session_id": s.id,
                "condition": s.condition,
                "chain": str(s.chain_id),
                "generation": s.generation,
                "items_built": len(s.built),
                "submissions": s.submissions,
                "library_size": s.library_size_start,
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
        ],
    )


def _records(df: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    for row in df.to_dict(orient="records"):
        out.append(
            {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        )
    return out


def results(db: Session, experiment_id: str) -> dict[str, Any]:
    data = sessions_table(db, experiment_id)
    out: dict[str, Any] = {"n_sessions": len(data), "sessions": _records(data)}
    if data.empty:
        return {**out, "by_condition": [], "by_generation": [], "trends": [], "effort": []}
    out["by_condition"] = _records(summarise(data, ["condition"]))
    out["by_generation"] = _records(summarise(data, ["condition", "generation"]))
    # Regressions need variation; with a handful of sessions they are reported as missing.
    for key, fn in (("trends", generation_trends), ("effort", effort_effects)):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # degenerate fits on few sessions warn
                out[key] = _records(fn(data))
        except Exception as err:
            out[key] = []
            out[f"{key}_error"] = f"not enough data yet ({type(err).__name__})"
    return out
