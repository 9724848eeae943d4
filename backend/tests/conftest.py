"""The whole suite's conftest: the study server's fixtures, markers given by what a test
uses, and its place under xdist.

The fixtures (`database_url`, `server`, `client`, `experiment`, `participant`) are here so
that every package's tests (api, jobs, concurrency, ...) share one app per database and none
imports another package's conftest; their helpers are in tests/study_server.py.

Markers are applied here, from each test's fixtures and its module's imports, so that a new
test is marked without anyone remembering to (the markers are registered in pyproject.toml):

- `postgres`: runs on the Postgres at 127.0.0.1:5432: a fixture parametrized with
  "postgres" (`tests.dbs.backends()`), or the RQ tests' `pg_url`;
- `redis`: uses the Redis at 127.0.0.1:6379 or a redis-server of its own: its module
  imports redis, rq or the Redis helpers of `tests.jobs.rq_fixtures`, or it uses a
  `queue_url` fixture;
- `e2e`: drives a real `natprog serve` process (`tests.live_server`) or the deployment's
  own tools (caddy, docker-compose);
- `slow`: the modules and tests named in SLOW (tens of seconds each: the planner's
  differential check, the simulated study, the embedding model's accuracy, processes of
  their own), and every redis or e2e test.

`make test-fast` runs `-m "not postgres and not redis and not e2e and not slow"`.

Under pytest-xdist (`make test-backend` runs `-n 2 --dist loadgroup`) each worker has its
own SQLite files (tmp_path_factory is per worker) and its own Postgres databases (named at
random by `tests.dbs.fresh_database`). Redis database numbers are fixed per test module
(1-3 and 5, see `rq_fixtures.redis_db`), and the RQ tests count the workers registered on
them, so every redis test goes to one xdist group: they run one after another in a single
worker while the rest of the suite runs beside them. The tests that load the embedding model
in-process go to another group, so that only one worker pays for loading it, and the tests of
a module that share a module-scoped fixture (a server, a schema) go to a group of their own.
"""

from __future__ import annotations

import inspect
import types
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from natprog.api.main import create_app
from tests.dbs import backends, clear, fresh_database
from tests.study_server import Participant, launch_experiment, make_settings

# Modules (or single tests, `path::name`) that take tens of seconds each on an idle machine:
# the durations report of a full run (bench/RESULTS.md, "Test suite").
SLOW = frozenset(
    {
        "tests/planning/test_differential.py",
        "tests/simulation/test_study.py",
        "tests/embeddings/test_goal_hints.py",
        "tests/test_heap.py",
        "tests/test_cli.py::test_demo_adapts_to_a_new_book",
        "tests/test_cli.py::test_context_is_the_same_in_separate_processes",
        "tests/test_cli.py::test_the_installed_command_reports_errors_in_one_line",
        "tests/jobs/test_stop_report.py",
        "tests/rehearsal/test_agreement.py",
        "tests/api/test_no_model_in_write_lock.py",
        # The three costliest of test-fast per test (bench/RESULTS.md §18b: 14, 14 and 12 s of
        # CPU): a simulated table re-run, an app with the real model in its workers, and the
        # CLI and a server started as processes.
        "tests/simulation/test_docs_tables.py",
        "tests/api/test_upstream_errors.py::test_no_path_to_participants_or_the_export_carries_it",
        "tests/api/test_proposer_refusal.py::test_the_cli_and_the_server_refuse_it_with_one_line",
    }
)

REDIS_MODULES = ("redis", "rq")
# What of tests.jobs.rq_fixtures reaches Redis (its pg_url and launch do not).
REDIS_HELPERS = frozenset({"Workers", "redis_db", "flushed_redis", "rq_app"})
E2E_MODULES = ("tests.live_server",)
E2E_SOURCE = ('shutil.which("caddy")', "docker-compose")  # the deploy tools, run for real
REDIS_GROUP = "redis"
# The tests that load the embedding model in their own process (tests/embeddings' `model`
# fixture, and those named here: found by recording every model load of a run) share one
# xdist group, so that one worker loads it (8-16 s of CPU, most of it importing torch and
# transformers) instead of both (bench/RESULTS.md §18b).
MODEL_GROUP = "model"
MODEL_USERS = frozenset(
    {
        "tests/test_cli.py::test_distance_proposer_finds_old_entries_by_their_hint",
        "tests/test_cli.py::test_demo_adapts_to_a_new_book",
        "tests/api/test_upstream_errors.py::test_no_path_to_participants_or_the_export_carries_it",
        "tests/api/test_no_model_in_write_lock.py",
        "tests/simulation/test_control.py",
    }
)


def _from_any(module: types.ModuleType, prefixes: tuple[str, ...]) -> bool:
    """Whether `module` imported anything (a module, class or function) from `prefixes`."""
    for value in vars(module).values():
        name = value.__name__ if inspect.ismodule(value) else getattr(value, "__module__", None)
        if isinstance(name, str) and any(name == p or name.startswith(p + ".") for p in prefixes):
            return True
    return False


def _uses_postgres(item: pytest.Item) -> bool:
    callspec = getattr(item, "callspec", None)
    params: dict[str, Any] = callspec.params if callspec is not None else {}
    return "postgres" in params.values() or "pg_url" in getattr(item, "fixturenames", ())


def _module_source(module: types.ModuleType) -> str:
    try:
        return inspect.getsource(module)
    except (OSError, TypeError):
        return ""


def _check_entries(
    config: pytest.Config, items: list[pytest.Item], entries: frozenset[str], name: str
) -> None:
    """Fail the run when an entry of SLOW (or MODEL_USERS) names a file that is gone, or a
    test its collected module no longer has: a moved or renamed slow test would otherwise
    silently join `make test-fast`."""
    modules = {item.nodeid.split("::", 1)[0]: getattr(item, "module", None) for item in items}
    stale = []
    for entry in sorted(entries):
        path, _, name = entry.partition("::")
        module = modules.get(path)
        missing_test = bool(name) and module is not None and not hasattr(module, name)
        if not (config.rootpath / path).is_file() or missing_test:
            stale.append(entry)
    if stale:
        raise pytest.UsageError(f"tests/conftest.py {name} names tests that do not exist: {stale}")


def _shares_a_module_fixture(item: pytest.Item) -> bool:
    """Whether the test uses a module-scoped fixture (a server, a schema, a populated
    database): its module's tests then go to one xdist group, so that the fixture is built
    once instead of once in each worker (test_fuzz's servers took 7 s each)."""
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    return any(d and d[-1].scope == "module" for d in defs)


def _named(path: str, item: pytest.Item, entries: frozenset[str]) -> bool:
    """Whether `entries` names the item's module or the test (any of its parametrizations)."""
    return path in entries or f"{path}::{getattr(item, 'originalname', item.name)}" in entries


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark each collected test by what it uses (see the module docstring)."""
    _check_entries(config, items, SLOW, "SLOW")
    _check_entries(config, items, MODEL_USERS, "MODEL_USERS")
    by_module: dict[str, tuple[bool, bool]] = {}
    for item in items:
        module = getattr(item, "module", None)
        if module is None:
            continue
        if module.__name__ not in by_module:
            source = _module_source(module)
            by_module[module.__name__] = (
                _from_any(module, REDIS_MODULES) or bool(REDIS_HELPERS & set(vars(module))),
                _from_any(module, E2E_MODULES) or any(s in source for s in E2E_SOURCE),
            )
        redis, e2e = by_module[module.__name__]
        redis = redis or "queue_url" in getattr(item, "fixturenames", ())
        path = item.nodeid.split("::", 1)[0]  # relative to backend/, the rootdir
        if _uses_postgres(item):
            item.add_marker(pytest.mark.postgres)
        if redis:
            item.add_marker(pytest.mark.redis)
            item.add_marker(pytest.mark.xdist_group(REDIS_GROUP))
        elif "model" in getattr(item, "fixturenames", ()) or _named(path, item, MODEL_USERS):
            item.add_marker(pytest.mark.xdist_group(MODEL_GROUP))
        elif _shares_a_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(f"module:{path}"))
        if e2e:
            item.add_marker(pytest.mark.e2e)
        if redis or e2e or _named(path, item, SLOW):
            item.add_marker(pytest.mark.slow)


@pytest.hookimpl(trylast=True, specname="pytest_collection_modifyitems")
def pytest_collection_modifyitems_longest_first(items: list[pytest.Item]) -> None:
    """The order in which xdist hands out the suite's work (`--no-loadscope-reorder`,
    Makefile): the longest first, so that no worker is left with a long group at the end
    while the other idles. The model's group (the simulated control alone is a minute of CPU)
    and the redis group each take two to three minutes on one worker; the slow tests next;
    then the rest. After pytest's own reordering (which keeps a parametrized session
    fixture's tests together): the sort is stable, so within each kind they stay so."""
    items.sort(key=_start_order)


FIRST_GROUPS = (MODEL_GROUP, REDIS_GROUP)
LONGEST_FIRST = ("tests/simulation/test_control.py",)


def _start_order(item: pytest.Item) -> tuple[int, int]:
    group = next((m.args[0] for m in item.iter_markers("xdist_group") if m.args), None)
    if group in FIRST_GROUPS:
        kind = FIRST_GROUPS.index(group)
    else:
        kind = len(FIRST_GROUPS) + (0 if item.get_closest_marker("slow") else 1)
    return kind, 0 if item.nodeid.startswith(LONGEST_FIRST) else 1


# -- the study server, once per database for the whole session ------------------------


@pytest.fixture(scope="session", params=backends())
def database_url(request, tmp_path_factory) -> Iterator[str]:
    yield from fresh_database(request.param, tmp_path_factory.mktemp(request.param))


@pytest.fixture(scope="session")
def server(database_url) -> Iterator[TestClient]:
    """One running app (with its worker pool) per database for the whole session."""
    with TestClient(create_app(make_settings(database_url))) as client:
        yield client


@pytest.fixture
def client(server, database_url) -> TestClient:
    clear(database_url)
    return server


@pytest.fixture
def experiment(client) -> Callable[..., str]:
    def make(batches: int = 1, **config: Any) -> str:
        body = {
            "name": "test",
            "conditions": ["np"],
            "generations": 3,
            "proposer": "naive",
            **config,
        }
        return launch_experiment(client, body, batches)

    return make


@pytest.fixture
def participant(client) -> Callable[[str, str], Participant]:
    return lambda experiment_id, pid: Participant(client, experiment_id, pid)
