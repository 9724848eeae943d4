"""Every route answers a typed view (issue 21 item 3): no route function of a router in
natprog/api/routes (or in natprog/rehearsal/api.py, should it grow one) is annotated to return
a dict, a list of dicts or Any, so mypy checks what each response model promises against the
value the route builds. The routes are read from the routers themselves (every APIRouter in
those modules), their return annotations resolved with typing.get_type_hints."""

from __future__ import annotations

import importlib
import pkgutil
import types
from collections.abc import Iterator, Mapping, MutableMapping
from typing import Any, Union, get_args, get_origin, get_type_hints

import pytest
from fastapi import APIRouter
from fastapi.routing import APIRoute
from starlette.responses import Response

import natprog.api.routes

ROUTER_MODULES = (
    *(f"natprog.api.routes.{m.name}" for m in pkgutil.iter_modules(natprog.api.routes.__path__)),
    "natprog.api.metrics",  # GET /metrics, mounted with the others
    "natprog.rehearsal.api",
)

# Routes still answering dicts, each being converted: none left (issue 21 item 3).
STILL_UNTYPED: set[str] = set()


def untyped(annotation: Any) -> bool:
    """Whether a return annotation leaves the answer unchecked: Any, a bare or parametrised
    dict (or Mapping), or a list, tuple, union or Optional with one of those inside."""
    if annotation is Any or annotation in (dict, Mapping, MutableMapping):
        return True
    origin = get_origin(annotation)
    if origin in (dict, Mapping, MutableMapping):
        return True
    if origin in (list, tuple, set, frozenset, Union, types.UnionType):
        return any(untyped(arg) for arg in get_args(annotation))
    return False


def routes() -> Iterator[tuple[str, APIRoute]]:
    """Each route of every APIRouter defined in the router modules, by its endpoint's name."""
    for name in ROUTER_MODULES:
        module = importlib.import_module(name)
        for value in vars(module).values():
            if isinstance(value, APIRouter):
                for route in value.routes:
                    if isinstance(route, APIRoute):
                        yield f"{route.endpoint.__module__}.{route.endpoint.__name__}", route


@pytest.mark.parametrize(
    ("annotation", "expected"),
    [
        (dict[str, Any], True),
        (dict, True),
        (Any, True),
        (list[dict[str, Any]], True),
        (dict[str, Any] | None, True),
        (Mapping[str, int], True),
        (tuple[int, dict[str, Any]], True),
        (Response, False),
        (list[int], False),
        (None, False),
    ],
)
def test_the_check_knows_an_untyped_answer(annotation: Any, expected: bool) -> None:
    assert untyped(annotation) is expected


def test_no_route_returns_a_dict_or_any() -> None:
    found = dict(routes())
    # The scan sees the routers (not an empty set that passes by itself).
    assert {
        "natprog.api.routes.admin.grid",
        "natprog.api.routes.prolific.prolific_status",
        "natprog.api.routes.rehearsal.clean",
        "natprog.api.routes.health.health",
        "natprog.api.routes.onboarding.comprehension",
        "natprog.api.routes.participant.get_session",
        "natprog.api.routes.event_batch.ui_event_batch",
    } <= found.keys()
    bad = sorted(
        f"{name} -> {get_type_hints(route.endpoint).get('return')}"
        for name, route in found.items()
        if name not in STILL_UNTYPED and untyped(get_type_hints(route.endpoint).get("return"))
    )
    assert bad == [], "routes whose answer mypy cannot check:\n" + "\n".join(bad)


def test_the_list_of_routes_still_untyped_is_current() -> None:
    """A route converted (or renamed) leaves the list: it must not hide a new untyped one."""
    found = dict(routes())
    stale = sorted(
        name
        for name in STILL_UNTYPED
        if name not in found or not untyped(get_type_hints(found[name].endpoint).get("return"))
    )
    assert stale == [], f"no longer untyped (delete from STILL_UNTYPED): {stale}"
