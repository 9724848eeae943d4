"""The distance+llm proposer against a fake OpenAI-compatible server on 127.0.0.1."""

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from natprog.craftlite import ALL_A, EMPTY
from natprog.planning.proposers import ProposerUnavailable, get
from natprog.planning.proposers.llm import parse_plan
from natprog.planning.search import solve
from natprog.systems import Decomposition, NPLibrary, SubProblem
from tests.planning.conftest import teach


class FakeLLM(BaseHTTPRequestHandler):
    """Answers /v1/chat/completions with `server.reply` (or a fault named by it)."""

    def do_POST(self) -> None:
        server = self.server
        length = int(self.headers["Content-Length"])
        server.requests.append(
            {"path": self.path, "auth": self.headers.get("Authorization"),
             "body": json.loads(self.rfile.read(length))}
        )  # fmt: skip
        if server.fault == "slow":
            time.sleep(5.0)  # far past the test's 0.2 s cut-off, so the bound below has room
        if server.fault == "500":
            self.send_response(500)
            self.end_headers()
            self.wfile.write(b"model not loaded")
            return
        body = (
            b"not json"
            if server.fault == "garbage"
            else json.dumps(
                {"choices": [{"message": {"role": "assistant", "content": server.reply}}]}
            ).encode()
        )
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args) -> None:
        pass


@pytest.fixture
def llm(monkeypatch):
    server = ThreadingHTTPServer(("127.0.0.1", 0), FakeLLM)
    server.requests, server.fault = [], None
    server.reply = "1. make wood_plank\n2. input wood_plank\n3. input grass\n4. craft\n"
    threading.Thread(target=server.serve_forever, daemon=True).start()
    monkeypatch.setenv("NATPROG_LLM_URL", f"http://127.0.0.1:{server.server_port}/v1")
    monkeypatch.setenv("NATPROG_LLM_MODEL", "fake-model")
    monkeypatch.setenv("NATPROG_LLM_KEY", "secret")
    get("distance+llm")._cache.clear()
    yield server
    server.shutdown()
    server.server_close()


def _library() -> NPLibrary:
    lib = NPLibrary()
    teach(lib, ALL_A, ["wood_plank"])
    return lib


def test_parse_plan_reads_steps_and_skips_chatter() -> None:
    text = "Sure! Here is the plan:\n- make wood_stick\n- Input WOOD\n* craft\nthat's all"
    assert parse_plan(text) == [SubProblem("wood_stick", "make wood_stick"), 0, 29]


def test_the_llms_decomposition_is_tried_first_and_solves(llm) -> None:
    lib = _library()
    result = solve(lib, ALL_A, EMPTY, "paper", "paper", proposer="distance+llm", timeout=10)
    assert result.solved and result.stats["seed_plan_used"] == 0
    assert result.stats["llm"] == "answered"
    assert result.actions == ["input wood", "input wood", "craft", "input wood_plank",
                              "input grass", "craft"]  # fmt: skip
    [request] = llm.requests
    assert request["path"] == "/v1/chat/completions"
    assert request["auth"] == "Bearer secret" and request["body"]["model"] == "fake-model"
    assert "wood_plank" in request["body"]["messages"][1]["content"]  # the library is shown
    # Same request again: answered from the cache, the server is not asked.
    again = solve(lib, ALL_A, EMPTY, "paper", "paper", proposer="distance+llm", timeout=10)
    assert again.solved and again.stats["llm"] == "cached" and len(llm.requests) == 1


def test_a_useless_answer_falls_back_to_the_enumeration(llm) -> None:
    llm.reply = "I cannot help with that."
    result = solve(_library(), ALL_A, EMPTY, "paper", "paper", proposer="distance+llm")
    assert result.solved and result.stats["seed_plans"] == 0


def test_a_slow_model_is_cut_off_inside_the_search_budget(llm, monkeypatch) -> None:
    llm.fault = "slow"
    monkeypatch.setenv("NATPROG_LLM_TIMEOUT", "0.2")
    t0 = time.monotonic()
    result = solve(_library(), ALL_A, EMPTY, "paper", "paper", proposer="distance+llm")
    # Cut off at 0.2 s: well before the model's 5 s answer even on a loaded machine (the
    # latency itself is a benchmark's, not a test's).
    assert time.monotonic() - t0 < 2.5
    assert result.solved and result.stats["llm"] == "timeout"


@pytest.mark.parametrize(("fault", "message"), [("500", "HTTP 500"), ("garbage", "JSON")])
def test_server_faults_are_clear_errors(llm, fault, message) -> None:
    llm.fault = fault
    with pytest.raises(ProposerUnavailable, match=message):
        solve(_library(), ALL_A, EMPTY, "paper", "paper", proposer="distance+llm")


def test_unreachable_or_unset_server_is_a_clear_error(monkeypatch) -> None:
    import socket

    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("NATPROG_LLM_URL", f"http://127.0.0.1:{port}/v1")
    with pytest.raises(ProposerUnavailable, match="unreachable"):
        solve(_library(), ALL_A, EMPTY, "paper", "x", proposer="distance+llm")
    monkeypatch.delenv("NATPROG_LLM_URL")
    with pytest.raises(ProposerUnavailable, match="NATPROG_LLM_URL"):
        solve(_library(), ALL_A, EMPTY, "paper", "x", proposer="distance+llm")


def test_registry_lists_every_proposer_once() -> None:
    from natprog.planning.proposers import available, names

    assert names() == ("naive", "distance", "distance+llm")
    assert available() == ("naive", "distance")
    with pytest.raises(ValueError, match="proposers are naive, distance, distance\\+llm"):
        get("gpt")


def test_an_unknown_decomposition_goal_in_the_library_prompt_is_harmless(llm) -> None:
    lib = _library()
    lib.add(Decomposition("paper", "p", (SubProblem("wood_plank", "w"), 4, 3, 29)))
    result = solve(lib, ALL_A, EMPTY, "paper", "paper", proposer="distance+llm")
    assert result.solved
