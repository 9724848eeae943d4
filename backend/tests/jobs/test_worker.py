"""The worker side: turning requests into outcomes, and staying light enough to start fast."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import multiprocessing
import subprocess
import sys
import time

import psutil
import pytest

from natprog.jobs.worker import CancelFlag, execute
from tests.jobs.conftest import EXPLOSIVE, LONG_BOOK, long, quick, started_runner

HEAVY = (
    "torch",
    "sentence_transformers",
    "transformers",
    "numpy",
    "fastapi",
    "starlette",
    "uvicorn",
    "sqlalchemy",
    "alembic",
    "pandas",
)


def _flag() -> CancelFlag:
    return CancelFlag(multiprocessing.get_context("spawn"))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"goal": "unobtanium"}, "unknown item 'unobtanium'"),
        ({"goal": "wood"}, "raw"),
        ({"library": {"system": "np", "entries": [{"x": 1}]}}, "invalid np library"),
        ({"library": ["not", "a", "library"]}, "a library is a JSON object"),
        ({"system": "ds"}, "this is a np library, a ds library is needed"),
        ({"system": "dp", "library": {"system": "dp"}}, "unknown system 'dp'"),
        ({"book_choice": ("A", "B")}, "a recipe book chooses 'A' or 'B'"),
        ({"state": {"inventory": {"gold": 1}}}, "unknown item 'gold'"),
        ({"state": "empty"}, "a state is"),
        ({"hint": "  "}, "the hint is empty"),
        ({"timeout": 0.0}, "the timeout must be a positive number"),
        ({"timeout": None}, "the timeout must be a positive number"),
        ({"timeout": float("inf")}, "the timeout must be a positive number"),
        ({"max_len": "5"}, "max_len must be a whole number"),
        ({"similarity": [0.5]}, "similarity must map"),
        ({"proposer": "oracle"}, "unknown proposer 'oracle'"),
    ],
)
def test_a_bad_request_is_an_error_with_its_reason(changes: dict, message: str) -> None:
    out = execute(quick("bad", **changes), _flag())
    assert out.status == "error" and out.result is None
    assert out.error is not None and out.error.startswith("invalid request: ")
    assert message in out.error


def test_a_set_flag_cancels_the_search() -> None:
    flag = _flag()
    flag.set()
    t0 = time.monotonic()
    out = execute(long("flagged"), flag)
    assert time.monotonic() - t0 < 20.0  # long() searches for 60 s unless stopped
    assert out.status == "cancelled" and out.result is not None
    flag.clear()
    assert execute(quick("unflagged"), flag).status == "solved"


def test_the_long_request_really_is_long() -> None:
    """The cancel and timeout tests rely on it: without a stop it is still searching at 1 s.

    Counted in expansions, not seconds, so the check does not depend on how fast (or how
    loaded) the machine is: 100,000 expansions are seconds of search on any machine of this
    kind, and the request is still unsolved after them."""
    out = execute(dataclasses.replace(long("long"), max_expansions=100_000), _flag())
    assert out.status == "timeout" and out.result is not None
    assert out.result["stats"]["expansions"] >= 100_000
    out = execute(long("long", timeout=1.0), _flag())
    assert out.status == "timeout"
    assert EXPLOSIVE["system"] == "np" and LONG_BOOK.choice == long("x").book_choice


def test_the_worker_modules_import_nothing_heavy() -> None:
    code = (
        "import json, sys, natprog.jobs, natprog.jobs.worker; "
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(json.loads(done.stdout))
    assert "natprog" in loaded and "psutil" in loaded  # the probe sees what is imported
    assert loaded.isdisjoint(HEAVY), loaded & set(HEAVY)


def _maps_torch(pid: int) -> bool:
    return any("torch" in m.path for m in psutil.Process(pid).memory_maps())


def test_a_live_worker_has_not_loaded_torch() -> None:
    runner, got = started_runner(1)
    with runner:
        runner.submit(quick("light"))
        assert got.wait("light").status == "solved"
        pid = got.started["light"]
        maps = [m.path for m in psutil.Process(pid).memory_maps()]
        assert any("_ctypes" in p for p in maps)  # extension modules it did load are seen
        assert not _maps_torch(pid)


def test_the_torch_probe_detects_torch() -> None:
    """The control for the test above: a process that imports torch is caught."""
    if importlib.util.find_spec("torch") is None:  # found without importing it here
        pytest.skip("torch is not installed")
    code = "import torch, sys; print('ready', flush=True); sys.stdin.read()"
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
        assert _maps_torch(proc.pid)
    finally:
        proc.kill()
        proc.wait()
