"""The packages' layers (docs/architecture.md): no import runs upward.

From the bottom: the core (craftlite → systems → planning), a pure-Python model of the
paper that imports no web, database or queue library; beside and above it `embeddings`,
`simulation` and `analysis`, and the server's lower half, `db` (tables, engines) and `jobs`
(planner searches in worker processes), with `natprog.states`, `settings` and `heap` under
them all. `study` (the study's rules) sits on those; `prolific` on `study` (DESIGN.md §10
puts it inside study: it is study-level code that talks to Prolific, so it may import
`study`, never the reverse); `api`, then `cli` and the other tools, on top.

Inside `study` the same holds between its parts (docs/architecture.md): the modules at its
top (config, errors, events, …) are shared by four packages, and `sessions` (a participant's
session) sits under `searches`, `experiments` and `export`, which do not import one another
except that `export` reads `experiments`.

Every import in every module is read from the source with `ast` (function-level ones too:
an import deferred to a call is still a dependency), so the check needs nothing imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

NATPROG = Path(__file__).resolve().parents[1] / "natprog"

UPPER = ("natprog.study", "natprog.prolific", "natprog.api", "natprog.cli")
CORE = ("craftlite", "systems", "planning")
LOWER = (*CORE, "embeddings", "simulation", "analysis", "db", "jobs")
# Single modules under every package.
BASE = ("states", "settings", "heap", "version", "logs", "upstream")
# Clients of the server on top of everything, like the CLI (the rehearsal's simulated
# participants talk to a server over HTTP).
TOOLS = ("cli", "rehearsal")

# Known upward imports, each with the reason it stands; the check fails when one is gone
# (then delete it here) as when a new one appears.
EXCEPTIONS: dict[tuple[str, str], str] = {
    ("natprog/prolific/entry.py", "natprog.api.ratelimit"): (
        "entries not vouched for by Prolific are rate limited with the API's token bucket "
        "(issue 18); the bucket has no FastAPI in it and belongs below api"
    ),
}

# What each package must not import: (forbidden prefixes, why).
RULES: dict[str, tuple[tuple[str, ...], str]] = {
    **{p: (UPPER, "a lower package must not import the study server") for p in LOWER},
    **{m: (UPPER, "a base module must not import the study server") for m in BASE},
    "study": (("natprog.prolific", "natprog.api", "natprog.cli"), "study sits below them"),
    "prolific": (("natprog.api", "natprog.cli"), "prolific sits below the API and CLI"),
    "api": (("natprog.cli",), "the CLI starts the API, not the other way round"),
}

STUDY_PARTS = ("sessions", "searches", "experiments", "export")


def _parts(*names: str) -> tuple[str, ...]:
    return tuple(f"natprog.study.{name}" for name in names)


# The parts of `study`, keyed by path: a rule for "study/export" holds for every module
# under study/export/, "study/config" for study/config.py alone.
STUDY_RULES: dict[str, tuple[tuple[str, ...], str]] = {
    "study/sessions": (
        _parts("searches", "experiments", "export"),
        "a session's rules sit below its searches, the experiment's set-up and the export",
    ),
    "study/searches": (
        _parts("experiments", "export"),
        "searches run inside a session; they know nothing of set-up or export",
    ),
    "study/experiments": (_parts("export"), "the export reads experiments, not the reverse"),
    "study/export": (
        _parts("sessions", "searches"),
        "the export reads what sessions and searches stored; it never runs them",
    ),
    **{
        f"study/{module}": (_parts(*STUDY_PARTS), "shared by the parts of study, so below them")
        for module in (
            "config",
            "errors",
            "events",
            "library_store",
            "lru",
            "money",
            "prolific_formats",
            "public_url",
            "view_model",
        )
    },
}

# The core is the paper's model: it runs in a search process that must start fast and in
# the simulation, with none of the server's stack.
WEB_AND_DATABASE = (
    "fastapi",
    "starlette",
    "uvicorn",
    "sqlalchemy",
    "alembic",
    "psycopg",
    "httpx",
    "redis",
    "rq",
    "pydantic",
    "pydantic_settings",
    "natprog.db",
    "natprog.jobs",
    "natprog.embeddings",
    "natprog.settings",
)


def imported(source: str, module: str) -> list[tuple[int, list[str]]]:
    """Each import statement of `source`: its line and the dotted names it may import (the
    module, then for `from x import y` also `x.y`, which may be a module: `from natprog
    import study`), relative imports resolved against `module`, the importer's name."""
    found: list[tuple[int, list[str]]] = []
    package = module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, [alias.name]) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            found.append((node.lineno, [name, *(f"{name}.{a.name}" for a in node.names)]))
    return found


def matches(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violations(rules: dict[str, tuple[tuple[str, ...], str]], root: Path = NATPROG) -> list[str]:
    """Each import in `root` that a rule forbids, as "file:line imports name (why)", except
    the EXCEPTIONS."""
    found = []
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root)
        parts = relative.with_suffix("").parts
        # A rule's key is a path under natprog/ ("db", "study/export"): it holds below it.
        keys = ["/".join(parts[:n]) for n in range(1, len(parts) + 1)]
        applying = [rules[key] for key in keys if key in rules]
        if not applying:
            continue
        module = "natprog." + ".".join(parts)
        for line, names in imported(path.read_text(), module):
            for forbidden, why in applying:
                bad = next((name for name in names if matches(name, forbidden)), None)
                if bad is not None and (f"natprog/{relative}", bad) not in EXCEPTIONS:
                    found.append(f"natprog/{relative}:{line} imports {bad} ({why})")
    return found


def test_no_import_runs_upward() -> None:
    assert violations(RULES) == []


def test_the_parts_of_study_import_only_downward() -> None:
    assert violations(STUDY_RULES) == []


def test_every_module_at_the_top_of_study_has_a_rule() -> None:
    """A new shared module of study is placed before it is checked at all."""
    top = {p.stem for p in (NATPROG / "study").glob("*.py")} - {"__init__"}
    packages = {p.name for p in (NATPROG / "study").iterdir() if (p / "__init__.py").exists()}
    assert {f"study/{name}" for name in top | packages} - STUDY_RULES.keys() == set()


def test_every_exception_is_still_needed() -> None:
    for (file, name), _why in EXCEPTIONS.items():
        path = NATPROG.parent / file
        if not path.exists():
            continue
        module = file.removesuffix(".py").replace("/", ".")
        names = {n for _, found in imported(path.read_text(), module) for n in found}
        assert name in names, f"{file} no longer imports {name}: drop its exception"


def test_the_core_imports_no_web_database_or_queue_module() -> None:
    core_rules = {p: (WEB_AND_DATABASE, "the core is pure Python") for p in CORE}
    assert violations(core_rules) == []


def test_every_package_has_a_place_in_the_layers() -> None:
    """A new package or top-level module is placed here before it is checked at all."""
    placed = {*LOWER, *BASE, *TOOLS, "study", "prolific", "api", "__init__"}
    present = {p.name.removesuffix(".py") for p in NATPROG.iterdir() if p.name != "__pycache__"}
    present = {p for p in present if (NATPROG / p).is_dir() or (NATPROG / f"{p}.py").exists()}
    assert present - placed == set()


@pytest.mark.parametrize(
    ("package", "source", "caught"),
    [
        ("db", "from natprog.study.states import JobStatus\n", "natprog.study.states"),
        ("jobs", "from natprog.study import states\n", "natprog.study"),
        ("db", "from natprog import study\n", "natprog.study"),
        ("jobs", "def f():\n    import natprog.api.main\n", "natprog.api.main"),
        ("planning", "from ..api import deps\n", "natprog.api"),
        ("study", "from natprog.cli import main\n", "natprog.cli"),
    ],
)
def test_the_check_catches_an_upward_import(
    tmp_path: Path, package: str, source: str, caught: str
) -> None:
    """The check itself, on a tree of one module: absolute, `from package import module`,
    deferred and relative imports are all seen."""
    (tmp_path / package).mkdir()
    (tmp_path / package / "mod.py").write_text(source)
    found = violations(RULES, tmp_path)
    assert len(found) == 1 and f"imports {caught}" in found[0], found


@pytest.mark.parametrize(
    ("path", "source", "caught"),
    [
        (
            "study/export/mod.py",
            "from natprog.study.sessions import view\n",
            "natprog.study.sessions",
        ),
        (
            "study/sessions/mod.py",
            "from natprog.study.searches import search_jobs\n",
            "natprog.study.searches",
        ),
        (
            "study/events.py",
            "from natprog.study.experiments import lifecycle\n",
            "natprog.study.experiments",
        ),
    ],
)
def test_the_check_catches_an_import_between_parts_of_study(
    tmp_path: Path, path: str, source: str, caught: str
) -> None:
    (tmp_path / path).parent.mkdir(parents=True)
    (tmp_path / path).write_text(source)
    found = violations(STUDY_RULES, tmp_path)
    assert len(found) == 1 and f"imports {caught}" in found[0], found


def test_the_core_check_catches_a_database_import(tmp_path: Path) -> None:
    (tmp_path / "systems").mkdir()
    (tmp_path / "systems" / "mod.py").write_text("from sqlalchemy.orm import Session\n")
    found = violations({"systems": (WEB_AND_DATABASE, "pure")}, tmp_path)
    assert found == ["natprog/systems/mod.py:1 imports sqlalchemy.orm (pure)"]
