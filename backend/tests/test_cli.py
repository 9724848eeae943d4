"""The `natprog` CLI, run for real.

Most tests call `natprog.cli.main(argv)` in-process — the function the console script runs, so
argument parsing, error handling and exit codes are all exercised — which lets them share one
loaded embedding model. Where a separate process matters (determinism across processes,
Ctrl-C, the installed entry point) they run `.venv/bin/natprog`.

Commands are written as shell command lines (split with shlex) to read like what a user types.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from natprog.cli import main
from natprog.craftlite import (
    CRAFT,
    CRAFTABLE,
    EMPTY,
    LEAF_ITEMS,
    book,
    context,
    hint_for,
    parse_action,
    run,
)
from natprog.systems import (
    Decomposition,
    DPLibrary,
    NPLibrary,
    load_library,
    new_library,
    save_library,
)
from tests.libraries import explosive_library

NATPROG = Path(sys.executable).with_name("natprog")


@dataclass
class Result:
    code: int
    out: str
    err: str

    def json(self) -> Any:
        return json.loads(self.out)


Cli = Callable[..., Result]


def _argv(command: str, extra: tuple[str | Path, ...]) -> list[str]:
    return [*shlex.split(command), *map(str, extra)]


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Cli:
    """`cli("solve --system np …", *extra)`: extra arguments are passed as they are."""

    def invoke(command: str, *extra: str | Path) -> Result:
        capsys.readouterr()
        code = main(_argv(command, extra))
        out, err = capsys.readouterr()
        return Result(code, out, err)

    return invoke


def _subprocess(command: str, *extra: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(NATPROG), *_argv(command, extra)], capture_output=True, text=True, timeout=60
    )


def _makes(goal: str, seed: int, r: float, actions: list[str]) -> int:
    """How many copies of `goal` the actions make from the empty start state."""
    end = run(book(seed, r), EMPTY, [parse_action(a) for a in actions])
    return end.count(goal) - EMPTY.count(goal)


def _explosive_library(path: Path) -> Path:
    """The shared explosive NP library (tests/libraries.py), as a file: a search for bread with
    it runs far longer than any test, which is what timeouts and Ctrl-C need."""
    save_library(explosive_library(), path)
    return path


TEACH_PLANK = "teach-dp --name plank --program 'input wood; input wood; craft'"
BREAD = "solve --system np --seed 0 --r 0 --goal bread --hint 'craft bread' --proposer naive"


# -- context ------------------------------------------------------------------------------------
def test_context_json_is_the_context(cli: Cli) -> None:
    result = cli("context --seed 11 --r 0.5 --json")
    assert result.code == 0 and result.err == ""
    data = result.json()
    assert set(data) == {"seed", "r", "book", "goals"}
    assert (data["seed"], data["r"]) == (11, 0.5)
    assert list(data["book"]) == list(CRAFTABLE)
    assert data["book"] == book(11, 0.5).recipes()
    assert len(data["goals"]) == 6 == len(set(data["goals"]))
    assert set(data["goals"]) <= set(LEAF_ITEMS)


def test_context_is_the_same_in_separate_processes() -> None:
    first = _subprocess("context --seed 7 --r 0.5 --json")
    second = _subprocess("context --seed 7 --r 0.5 --json")
    other = _subprocess("context --seed 8 --r 0.5 --json")
    assert first.returncode == second.returncode == other.returncode == 0
    assert first.stdout == second.stdout
    assert json.loads(first.stdout) == context(7, 0.5).to_json()
    assert other.stdout != first.stdout  # the seed matters, so the equality is not vacuous


def test_context_table_shows_goals_and_every_recipe(cli: Cli) -> None:
    result = cli("context --seed 3 --r 0.25")
    assert result.code == 0
    ctx = context(3, 0.25)
    assert "goals: " + ", ".join(ctx.goals) in result.out
    for item in CRAFTABLE:
        assert item in result.out
        assert " + ".join(ctx.book.recipe(item)) in result.out


# -- solve --------------------------------------------------------------------------------------
@pytest.mark.parametrize("system", ["np", "ds"])
def test_solve_learn_save_and_reuse(cli: Cli, tmp_path: Path, system: str) -> None:
    lib = tmp_path / "chain" / "gen1" / f"{system}.json"  # parent folders do not exist yet
    solve = f"solve --system {system} --seed 1 --r 0.5 --proposer naive --json"

    plank = cli(
        f"{solve} --goal wood_plank --hint 'make planks' --budget 20000 --save-library", lib
    )
    assert plank.code == 0, plank.err
    data = plank.json()
    assert data["status"] == "solved"
    assert _makes("wood_plank", 1, 0.5, data["actions"]) == 1
    assert data["stats"]["expansions"] <= 20000
    assert data["tree"]["goal"] == "wood_plank"
    assert len(load_library(lib, system)) == 1

    # A wood stick takes 9 actions: beyond five primitive steps, so only the saved library
    # (planks as sub-problems or program calls) makes it reachable.
    stick = f"{solve} --goal wood_stick --hint 'make a stick from planks' --budget 200000"
    alone = cli(stick)
    assert alone.code == 1 and alone.json()["status"] == "failed"

    reused = cli(stick, "--library", lib, "--save-library", lib)
    assert reused.code == 0, reused.err
    data = reused.json()
    assert data["status"] == "solved"
    assert _makes("wood_stick", 1, 0.5, data["actions"]) == 1
    assert data["stats"]["library_size"] == 1
    assert len(load_library(lib, system)) > 1  # what was learnt was saved


def test_solve_without_json_prints_status_and_plan(cli: Cli) -> None:
    result = cli(
        "solve --system np --seed 0 --r 0 --goal string --hint 'spin wool' --proposer naive "
        "--budget 5000"
    )
    assert result.code == 0
    assert result.out.startswith("solved")
    assert "input wool · input wool · craft" in result.out
    assert "library: 0 → 1 entries" in result.out


def test_distance_proposer_finds_old_entries_by_their_hint(cli: Cli, tmp_path: Path) -> None:
    """Glass needs the two oldest entries (sand, fire), behind twelve newer distractors.

    The naive beam keeps the 12 most recent goals, so it cannot see sand and fire; the
    distance beam ranks entries whose hints resemble the request high enough to keep them.
    """
    bk = book(0, 0.0)
    library = NPLibrary()
    for goal in ("sand", "fire"):
        steps = (*(parse_action(f"input {x}") for x in bk.recipe(goal)), CRAFT)
        library.add(Decomposition(goal, hint_for(bk, goal), steps))
    distractors = [g for g in CRAFTABLE if g not in ("sand", "fire", "glass")][:12]
    for goal in distractors:  # newer, worded unlike the request, and of no use for glass
        library.add(Decomposition(goal, f"I would like a {goal.replace('_', ' ')}", (CRAFT,)))
    lib = tmp_path / "np.json"
    save_library(library, lib)
    request = "solve --system np --seed 0 --r 0 --goal glass --budget 200000 --json"
    hint = hint_for(bk, "glass")

    naive = cli(f"{request} --proposer naive --hint", hint, "--library", lib)
    assert naive.code == 1 and naive.json()["status"] == "failed"

    distance = cli(f"{request} --hint", hint, "--library", lib)  # distance is the default
    assert distance.code == 0, distance.err
    data = distance.json()
    assert (data["status"], data["stats"]["proposer"]) == ("solved", "distance")
    assert _makes("glass", 0, 0.0, data["actions"]) == 1
    assert {s["goal"] for s in data["tree"]["steps"] if isinstance(s, dict)} == {"sand", "fire"}


def test_solve_reports_a_timeout(cli: Cli, tmp_path: Path) -> None:
    lib = _explosive_library(tmp_path / "np.json")
    t0 = time.monotonic()
    result = cli(f"{BREAD} --timeout 0.5 --json --library", lib)
    # The explosive library searches for far longer without its deadline; a process start-up
    # on a loaded machine takes seconds, so the bound only says "stopped", not how fast.
    assert time.monotonic() - t0 < 60
    assert result.code == 1
    data = result.json()
    assert (data["status"], data["actions"], data["tree"]) == ("timeout", [], None)


def test_solve_budget_counts_expansions_exactly(cli: Cli, tmp_path: Path) -> None:
    lib = _explosive_library(tmp_path / "np.json")
    result = cli(f"{BREAD} --budget 5000 --json --library", lib)
    assert result.code == 1
    data = result.json()
    assert data["status"] == "timeout"
    assert data["stats"]["expansions"] == 5000


def test_ctrl_c_cancels_the_search_cleanly(tmp_path: Path) -> None:
    lib = _explosive_library(tmp_path / "np.json")
    argv = [str(NATPROG), *_argv(f"{BREAD} --json --library", (lib,))]
    # TTY_COMPATIBLE makes rich draw its "solving bread…" spinner on the piped stderr: the
    # sign that the search has begun (it would take minutes), so Ctrl-C lands in it.
    env = os.environ | {"TTY_COMPATIBLE": "1"}
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    err_chunks: list[str] = []
    searching = threading.Event()

    def read_stderr() -> None:
        assert proc.stderr is not None
        while chunk := proc.stderr.read(1):
            err_chunks.append(chunk)
            if "solving" in "".join(err_chunks[-40:]):
                searching.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    assert searching.wait(60), "".join(err_chunks)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    out = proc.communicate(timeout=60)[0]  # uncancelled, it would search for minutes
    reader.join(10)
    err = "".join(err_chunks)
    assert proc.returncode == 130
    assert "Traceback" not in err
    data = json.loads(out)
    assert data["status"] == "cancelled"
    assert data["stats"]["expansions"] > 0


# -- run-dp / teach-dp --------------------------------------------------------------------------
def test_teach_then_run_dp(cli: Cli, tmp_path: Path) -> None:
    lib = tmp_path / "dp" / "macros.json"
    taught = cli(f"{TEACH_PLANK} --library", lib)
    assert taught.code == 0, taught.err
    assert "taught 'plank': 3 steps, 3 actions" in taught.out
    program = "plank\nplank\ninput wood_plank; input wood_plank; craft"  # newlines separate too
    taught = cli("teach-dp --name stick --library", lib, "--program", program)
    assert taught.code == 0, taught.err
    library = load_library(lib, "dp")
    assert isinstance(library, DPLibrary)
    assert [(m.name, len(m.steps)) for m in library.entries] == [("plank", 3), ("stick", 5)]

    ran = cli("run-dp --seed 0 --r 0 --program 'stick; plank' --json --library", lib)
    assert ran.code == 0, ran.err
    data = ran.json()
    assert data["ok"] is True and data["failure"] is None
    assert data["state"] == {"inventory": {"wood_plank": 1, "wood_stick": 1}, "slots": []}
    assert len(data["actions"]) == 12

    readable = cli("run-dp --seed 0 --r 0 --program stick --library", lib)
    assert readable.code == 0
    assert "inventory: wood_stick ×1" in readable.out


def test_run_dp_reports_the_failing_step(cli: Cli, tmp_path: Path) -> None:
    lib = tmp_path / "dp.json"
    cli(f"{TEACH_PLANK} --library", lib)
    run_dp = "run-dp --seed 0 --r 0 --program 'plank; input wood_plank; craft'"

    result = cli(f"{run_dp} --library", lib)
    assert result.code == 1
    assert result.err.splitlines() == [
        "natprog: run failed: step 3 'craft' failed: craft needs two items in the slots, "
        "they hold 1 (nothing was changed)"
    ]
    as_json = cli(f"{run_dp} --json --library", lib)
    assert as_json.code == 1
    data = as_json.json()
    assert data["ok"] is False
    assert data["state"] == {"inventory": {}, "slots": []}  # atomic: nothing changed
    assert (data["failure"]["step"], data["failure"]["action"]) == (3, 5)


def test_run_dp_under_a_book_where_the_macro_breaks(cli: Cli, tmp_path: Path) -> None:
    lib = tmp_path / "dp.json"
    cli(f"{TEACH_PLANK} --library", lib)
    assert book(1, 0.5).recipe("wood_plank") == ("wood", "grass")  # wood + wood is no recipe
    result = cli("run-dp --seed 1 --r 0.5 --program plank --library", lib)
    assert result.code == 1
    assert "step 1 'plank' (craft) failed: no recipe for wood + wood in this book" in result.err


def test_run_dp_without_a_library_file(cli: Cli, tmp_path: Path) -> None:
    lib = tmp_path / "none.json"
    result = cli("run-dp --seed 0 --r 0 --program 'input wool; input wool; craft' --library", lib)
    assert result.code == 0
    assert "inventory: string ×1" in result.out
    assert not lib.exists()  # running never writes the library


# -- bad input ----------------------------------------------------------------------------------
@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "broken.json").write_text("{not json")
    save_library(new_library("np"), tmp_path / "np.json")
    dp = DPLibrary()
    dp.define("plank", ["input wood", "input wood", "craft"])
    save_library(dp, tmp_path / "dp.json")
    names = ("broken", "dp", "np", "missing")
    return {name: tmp_path / f"{name}.json" for name in names}


SOLVE = "solve --system np --seed 1 --r 0 --proposer naive"
CLAY = f"{SOLVE} --goal clay --hint 'make clay'"
RUN_DP = "run-dp --seed 0 --r 0"
BAD_INPUT = [
    ("context --seed 1 --r 1.5", "r must be within [0, 1], got 1.5"),
    ("context --seed one --r 0.5", "Invalid value for '--seed'"),
    ("context --r 0.5", "Missing option '--seed'"),
    (f"{SOLVE} --goal unobtainium --hint h", "unknown item 'unobtainium'"),
    (f"{SOLVE} --goal wood --hint h", "'wood' is a raw material"),
    (f"{SOLVE} --goal clay --hint '   '", "the hint is empty"),
    ("solve --system np --seed 1 --r -0.1 --goal clay --hint h", "r must be within [0, 1]"),
    (f"{CLAY} --library {{broken}}", "is not valid JSON"),
    (f"{CLAY} --library {{dp}}", "this is a dp library, a np library is needed"),
    (f"{CLAY} --library {{missing}}", "does not exist"),
    (
        "solve --system ds --seed 1 --r 0 --goal clay --hint h --library {np}",
        "this is a np library, a ds library is needed",
    ),
    ("solve --system dp --seed 1 --r 0 --goal clay --hint h", "'dp' is not one of 'np', 'ds'"),
    (f"{CLAY.replace('naive', 'smart')}", "'smart' is not one of 'naive', 'distance'"),
    (f"{CLAY} --timeout 5 --budget 100", "--timeout and --budget are mutually exclusive"),
    (f"{CLAY} --timeout 0", "--timeout must be a positive number of seconds"),
    (f"{CLAY} --budget 0", "Invalid value for '--budget'"),
    (f"{RUN_DP} --library {{dp}} --program 'plank; dance'", "unknown step 'dance'"),
    (f"{RUN_DP} --library {{dp}} --program ' ; '", "the program is empty"),
    (f"{RUN_DP} --library {{np}} --program craft", "this is a np library, a dp library is needed"),
    (f"{RUN_DP} --library {{broken}} --program craft", "is not valid JSON"),
    ("teach-dp --library {dp} --name plank --program craft", "a program named 'plank' already"),
    ("teach-dp --library {dp} --name craft --program craft", "'craft' is a primitive action"),
    ("teach-dp --library {dp} --name loop --program loop", "calls itself"),
    ("teach-dp --library {np} --name x --program craft", "this is a np library"),
    ("frobnicate", "No such command 'frobnicate'"),
]


@pytest.mark.parametrize(("command", "message"), BAD_INPUT)
def test_bad_input_is_one_line_on_stderr(
    cli: Cli, files: dict[str, Path], command: str, message: str
) -> None:
    before = {name: path.read_bytes() for name, path in files.items() if path.exists()}
    result = cli(command.format(**{name: shlex.quote(str(p)) for name, p in files.items()}))
    assert result.code == 2
    assert result.out == ""
    lines = result.err.splitlines()
    assert len(lines) == 1, result.err
    assert lines[0].startswith("natprog: error: ")
    assert message in lines[0]
    after = {name: path.read_bytes() for name, path in files.items() if path.exists()}
    assert after == before  # a refused command writes no file


def test_the_installed_command_reports_errors_in_one_line() -> None:
    for command, message in [
        (f"{SOLVE} --goal gold --hint h", "unknown item 'gold'"),
        (f"{SOLVE} --goal clay", "Missing option '--hint'"),
    ]:
        done = _subprocess(command)
        assert done.returncode == 2
        assert done.stdout == ""
        lines = done.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("natprog: error: ")
        assert message in lines[0]


def test_save_library_into_an_impossible_place(cli: Cli, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = cli(f"{SOLVE} --goal wood_plank --hint planks --save-library", blocker / "lib.json")
    assert result.code == 2
    assert result.err.startswith(f"natprog: error: cannot write library file {blocker}")
    assert len(result.err.splitlines()) == 1


# -- demo ---------------------------------------------------------------------------------------
def test_demo_adapts_to_a_new_book(cli: Cli) -> None:
    t0 = time.monotonic()
    result = cli("demo")
    assert result.code == 0, result.err
    # Seconds on an idle machine; the bound catches a demo stuck in a search, with room for a
    # machine loaded many times over (its run time is not what this test checks).
    assert time.monotonic() - t0 < 240
    out = result.out
    assert "teaching NP under book A" in out
    assert "ask bread" in out and "failed" in out  # the direct request under book B fails…
    assert "asks for its crafted inputs first" in out  # …so the teacher breaks it down…
    assert "retry bread" in out  # …and asks again
    assert "it makes 1 bread" in out


def test_solve_from_a_given_state(cli: Cli, tmp_path: Path) -> None:
    """--state: planks held, so a stick is one craft away (from empty it takes three)."""
    state = '{"inventory": {"wood_plank": 2}, "slots": []}'
    argv = "solve --system np --seed 0 --r 0 --goal wood_stick --hint sticks --proposer naive"
    done = cli(f"{argv} --json --state", state)
    assert done.code == 0, done.err
    assert json.loads(done.out)["actions"] == ["input wood_plank", "input wood_plank", "craft"]
    file = tmp_path / "state.json"
    file.write_text(state)
    assert json.loads(cli(f"{argv} --json --state", file).out)["actions"][0] == "input wood_plank"
    bad = cli(f"{argv} --state", '{"inventory": {"dragon": 1}}')
    assert bad.code == 2 and "dragon" in bad.err
