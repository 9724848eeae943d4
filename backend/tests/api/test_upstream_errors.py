"""An upstream's error text never reaches participants or the export (issue 22, point 2):
an LLM server answering 401 with its URL, a key fragment and an internal address in the
body; the participant's job, planner_jobs.csv, events.csv and events.jsonl say only that
the language model server failed, and the server log has the whole answer."""

from __future__ import annotations

import io
import threading
import zipfile
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from multiprocessing import get_context

import pytest
from fastapi.testclient import TestClient

from natprog.api.main import create_app
from natprog.craftlite import ALL_A
from natprog.jobs.runner import PlanRequest
from natprog.jobs.worker import CancelFlag, execute
from natprog.planning.search import release
from tests.api.conftest import ADMIN, Participant, launch_experiment, make_settings
from tests.api.test_participant import seed_library
from tests.libraries import taught_library

SECRETS = ("llm.corp.internal", "sk-live-4f9a", "10.20.30.40", "/v1/chat/completions")


class Refusing(BaseHTTPRequestHandler):
    """An OpenAI-compatible server refusing the key, as a real one's 401 reads."""

    def do_POST(self) -> None:
        self.rfile.read(int(self.headers.get("Content-Length", 0)))
        body = (
            b'{"error": {"message": "Incorrect API key provided: sk-live-4f9a****. See '
            b'https://llm.corp.internal/v1/chat/completions (upstream 10.20.30.40:8443)"}}'
        )
        self.send_response(401)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def refusing_llm(monkeypatch) -> Iterator[str]:
    server = ThreadingHTTPServer(("127.0.0.1", 0), Refusing)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    monkeypatch.setenv("NATPROG_LLM_URL", url)  # before any worker is spawned
    try:
        yield url
    finally:
        server.shutdown()


def _leaks(text: str, url: str) -> list[str]:
    return [s for s in (*SECRETS, url) if s in text]


def test_the_planner_records_a_safe_message_and_logs_the_answer(refusing_llm, caplog) -> None:
    request = PlanRequest(
        job_id="j1",
        system="np",
        library=taught_library(ALL_A, ["wood_plank"]).to_json(),
        book_choice=list(ALL_A.choice),
        state={"inventory": {}, "slots": []},
        goal="paper",
        hint="paper",
        proposer="distance+llm",
        similarity={"wood_plank": 0.5},
        timeout=10.0,
        max_len=5,
    )
    out = execute(request, CancelFlag(get_context("spawn")))
    release()
    assert out.status == "error" and out.error is not None
    assert out.error.startswith("the language model server answered HTTP 401 (ref ")
    assert not _leaks(out.error, refusing_llm), out.error
    assert "sk-live-4f9a" in caplog.text and refusing_llm in caplog.text  # for the experimenter


# On SQLite only: what is at stake is which text the planner's error becomes on its way to
# the participant, the export and the log, and both databases store and read it back the same
# way (the job and event rows on Postgres are the rest of the suite's). Each run starts an app
# whose workers load the real model (40-60 s on the slower machine, bench/RESULTS.md §18b).
@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
def test_no_path_to_participants_or_the_export_carries_it(
    refusing_llm, database_url, capfd
) -> None:
    from tests.dbs import clear

    clear(database_url)
    settings = make_settings(database_url).model_copy(update={"embeddings": True})
    with TestClient(create_app(settings)) as client:
        body = {
            "name": "llm",
            "conditions": ["np"],
            "generations": 2,
            "r": 0.0,  # the book is ALL_A
            "proposer": "distance+llm",
        }
        experiment_id = launch_experiment(client, body, batches=1)
        p = Participant(client, experiment_id, "up1")
        # One entry: the hint's similarities are computed, so distance+llm (not naive) runs.
        seed_library(database_url, p.entry["session_id"], taught_library(ALL_A, ["wood_plank"]))
        p.start_task()
        r = p.post("/api/session/jobs", {"goal": "paper", "hint": "make paper"})
        assert r.status_code == 202, r.text
        job = p.wait_job(r.json()["id"], timeout=120)
        assert job["status"] == "error", job
        assert job["error"].startswith("the language model server answered HTTP 401")
        assert not _leaks(str(job), refusing_llm), job
        export = client.get(f"/api/admin/experiments/{experiment_id}/export", headers=ADMIN)
        assert export.status_code == 200
        files = zipfile.ZipFile(io.BytesIO(export.content))
        for name in ("planner_jobs.csv", "events.csv", "events.jsonl"):
            text = files.read(name).decode()
            assert "the language model server answered HTTP 401" in text, name
            assert not _leaks(text, refusing_llm), (name, text)
    # The whole answer is in the server's own output (the search process's log line).
    assert "sk-live-4f9a" in capfd.readouterr().err
