"""Replay a study's search requests against another planner configuration.

Why: to test a new proposer (or budget) on what real participants asked, every DS/NP
request of an exported study is re-run, in order, with the library, recipe book and state
the participant had, and the recorded outcome is set beside the replayed one.

The library a request saw is rebuilt from `library_entries.csv`: the entries committed to
the chain by earlier generations, then the session's own entries added before the request
(in id order, so DS calls keep their positions). The start state is the one recorded in the
request's `job_submitted` event; exports made before that was recorded give no state, and
such requests are replayed from the empty state (column `state_recorded` says which).
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from natprog.craftlite import EMPTY, State, context
from natprog.planning.search import solve
from natprog.systems import library_from_json

REPLAY_COLUMNS = (
    "job_id", "session_id", "generation", "goal", "hint", "state_recorded",
    "recorded_status", "recorded_plan_length", "recorded_seconds",
    "replayed_status", "replayed_plan_length", "replayed_seconds", "replayed_expansions",
)  # fmt: skip


@dataclass
class Request:
    job_id: str
    session_id: int
    generation: int
    system: str
    goal: str
    hint: str
    seed: int
    r: float
    state: State
    state_recorded: bool
    library: dict[str, Any]
    recorded_status: str
    recorded_plan_length: int | None
    recorded_seconds: float | None


def _csv(zf: zipfile.ZipFile, name: str) -> list[dict[str, str]]:
    try:
        raw = zf.read(name)
    except KeyError:
        raise ValueError(f"the export has no {name}: is it a natprog export zip?") from None
    return list(csv.DictReader(io.StringIO(raw.decode())))


def _plan_length(result: str) -> int | None:
    if not result:
        return None
    try:
        return len(json.loads(result).get("actions") or [])
    except (json.JSONDecodeError, AttributeError):
        return None


def requests(path: Path, system: str) -> list[Request]:
    """Every request of `system`'s sessions in the export, in submission order."""
    try:
        zf = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as err:
        raise ValueError(f"cannot read {path} as a zip: {err}") from None
    with zf:
        config = json.loads(zf.read("config.json")) if "config.json" in zf.namelist() else {}
        r = float(config.get("r", 0.5))
        sessions = {int(s["id"]): s for s in _csv(zf, "sessions.csv")}
        jobs = _csv(zf, "planner_jobs.csv")
        entries = sorted(_csv(zf, "library_entries.csv"), key=lambda e: int(e["id"]))
        states: dict[str, dict] = {}
        if "events.jsonl" in zf.namelist():
            for line in zf.read("events.jsonl").decode().splitlines():
                event = json.loads(line)
                payload = event.get("payload") or {}
                if event.get("kind") == "job_submitted" and "state" in payload:
                    states[str(payload.get("job_id"))] = payload["state"]
    out = []
    for job in sorted(jobs, key=lambda j: (j["created_at"], j["id"])):
        if job["system"] != system:
            continue
        session = sessions.get(int(job["session_id"]))
        if session is None:
            continue
        generation = int(session["generation"])
        chain = session["chain_id"]
        seen = [
            json.loads(e["entry"])
            for e in entries
            if e["chain_id"] == chain
            and (
                (e["status"] == "committed" and int(e["generation"]) < generation)
                or (e["session_id"] == session["id"] and e["created_at"] < job["created_at"])
            )
        ]
        state = states.get(job["id"])
        out.append(
            Request(
                job_id=job["id"],
                session_id=int(session["id"]),
                generation=generation,
                system=system,
                goal=job["goal"],
                hint=job["hint"],
                seed=int(session["seed"]),
                r=r,
                state=State.from_json(state) if state is not None else EMPTY,
                state_recorded=state is not None,
                library={"system": system, "entries": seen},
                recorded_status=job["status"],
                recorded_plan_length=_plan_length(job.get("result", "")),
                recorded_seconds=float(job["seconds"]) if job.get("seconds") else None,
            )
        )
    return out


def replay(
    items: list[Request],
    proposer: str,
    similarity: Callable[[Any, str], dict[str, float] | None],
    timeout: float | None = None,
    max_expansions: int | None = None,
) -> Iterator[dict[str, Any]]:
    """One row of REPLAY_COLUMNS per request, as each is replayed."""
    for q in items:
        library = library_from_json(q.library, q.system)
        book = context(q.seed, q.r).book
        result = solve(
            library, book, q.state, q.goal, q.hint,  # type: ignore[arg-type]
            proposer=proposer, similarity=similarity(library, q.hint),
            timeout=timeout, max_expansions=max_expansions,
        )  # fmt: skip
        row = {k: v for k, v in asdict(q).items() if k in REPLAY_COLUMNS}
        yield {
            **row,
            "replayed_status": result.status,
            "replayed_plan_length": len(result.action_codes) if result.solved else None,
            "replayed_seconds": round(result.seconds, 6),
            "replayed_expansions": result.expansions,
        }


def write_table(rows: list[dict[str, Any]], out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=REPLAY_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
