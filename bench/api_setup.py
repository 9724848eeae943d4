"""Setting up what a benchmark measures through the real API: an experiment launched with one
participant in its task phase, and committed library rows written straight to the database
(the API has no way to do that, by design: earlier generations build a chain's library)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from natprog.db.models import LibraryEntry, StudySession


class Poster(Protocol):
    """An httpx.Client with a base_url, or FastAPI's TestClient."""

    def post(self, url: str, **kwargs: Any) -> Any: ...


def participant_in_task(
    client: Poster, admin: dict[str, str], config: dict[str, Any], pid: str
) -> dict[str, Any]:
    """Create and launch (one batch) an experiment of `config`, enter it as Prolific `pid`
    and go through the instructions to the task; the entry answer (token, session_id…)."""
    exp = client.post("/api/admin/experiments", json=config, headers=admin).json()["id"]
    client.post(f"/api/admin/experiments/{exp}/launch", json={"batches": 1}, headers=admin)
    entry = client.post(
        f"/api/experiments/{exp}/enter",
        json={"PROLIFIC_PID": pid, "STUDY_ID": "s", "SESSION_ID": f"s-{pid}"},
    ).json()
    headers = {"Authorization": f"Bearer {entry['token']}"}
    phase = "/api/session/phase"
    client.post(phase, json={"phase": "instructions", "agree": True}, headers=headers)
    client.post(phase, json={"phase": "task"}, headers=headers)
    return entry


def committed_rows(
    session: StudySession, entries: Iterable[dict[str, Any]], *, system: str, generation: int
) -> list[LibraryEntry]:
    """Library rows of the session's chain, committed, as if `generation` had taught them."""
    from natprog.db.models import LibraryEntry, utcnow

    return [
        LibraryEntry(
            chain_id=session.chain_id,
            session_id=session.id,
            generation=generation,
            system=system,
            status="committed",
            entry=entry,
            created_at=utcnow(),
        )
        for entry in entries
    ]
