"""Reading and writing any system's library as JSON, with errors that say what is wrong."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from natprog.systems.dp import DPLibrary
from natprog.systems.ds import DSLibrary
from natprog.systems.np import NPLibrary

Library = DPLibrary | DSLibrary | NPLibrary
SYSTEMS: dict[str, type[DPLibrary] | type[DSLibrary] | type[NPLibrary]] = {
    "dp": DPLibrary,
    "ds": DSLibrary,
    "np": NPLibrary,
}


class LibraryError(ValueError):
    pass


def new_library(system: str) -> Library:
    if system not in SYSTEMS:
        raise LibraryError(f"unknown system {system!r} (systems are dp, ds, np)")
    return SYSTEMS[system]()


def library_from_json(data: Any, system: str | None = None) -> Library:
    if not isinstance(data, dict) or data.get("system") not in SYSTEMS:
        raise LibraryError("a library is a JSON object with 'system' set to dp, ds or np")
    if system is not None and data["system"] != system:
        raise LibraryError(f"this is a {data['system']} library, a {system} library is needed")
    try:
        return SYSTEMS[data["system"]].from_json(data)
    except (KeyError, TypeError, ValueError) as err:
        raise LibraryError(f"invalid {data['system']} library: {err}") from None


def entry_key(entry: dict[str, Any]) -> str:
    """What makes two library entries (in their JSON form) the same interaction: everything
    but their position and their metadata (who taught it, when)."""
    return json.dumps({k: v for k, v in entry.items() if k not in ("id", "meta")}, sort_keys=True)


def unique_size(library: Library | Iterable[dict[str, Any]]) -> int:
    """The paper's library size: unique successful interactions (Collective effort, §5).

    The library itself stays a multiset, since NP's inner proposer scores a decomposition by
    how often it was learnt; `len(library)` counts those repeats, this does not. Takes a
    library or its entries in JSON form (as the study's database keeps them).
    """
    if isinstance(library, Library):
        data = library.to_json()
        entries = data.get("entries", data.get("macros", []))
    else:
        entries = library
    return len({entry_key(e) for e in entries})


def load_library(path: Path, system: str, missing_ok: bool = False) -> Library:
    """The library in `path`; an empty one when it does not exist and `missing_ok`."""
    if not path.exists():
        if missing_ok:
            return new_library(system)
        raise LibraryError(f"library file {path} does not exist")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise LibraryError(f"library file {path} is not valid JSON: {err}") from None
    return library_from_json(data, system)


def save_library(library: Library, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(library.to_json(), indent=1))
    tmp.replace(path)
