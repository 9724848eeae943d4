"""Where participants reach the server: NATPROG_PUBLIC_URL when it is set, else the address
the server is actually serving on (the request's), with a warning when that address cannot
be reached from outside this machine (Prolific participants would get a dead link)."""

from __future__ import annotations

from urllib.parse import urlsplit

from starlette.requests import Request

from natprog.settings import Settings

LOCAL_HOSTS = frozenset({"127.0.0.1", "localhost", "::1", "0.0.0.0", "testserver"})


def local_warning(base: str) -> str | None:
    host = (urlsplit(base).hostname or "").lower()
    if host in LOCAL_HOSTS or host.startswith("127.") or host.endswith(".localhost"):
        return (
            f"the participant link points at {host}, which participants on Prolific cannot "
            "reach: set NATPROG_PUBLIC_URL to the server's public address (https://…)"
        )
    return None


def public_base(settings: Settings, request: Request | None = None) -> tuple[str, str, str | None]:
    """(base URL, where it came from, warning or None)."""
    if "public_base_url" in settings.model_fields_set or request is None:
        base, source = settings.public_base_url.rstrip("/"), "NATPROG_PUBLIC_URL"
    else:
        base, source = str(request.base_url).rstrip("/"), "served address"
    return base, source, local_warning(base)


def cli_base(settings: Settings) -> tuple[str, str | None, str | None]:
    """(base URL, note, warning) for the CLI, which talks to the database, not to a server,
    so it cannot know the address one serves on: NATPROG_PUBLIC_URL when it is set (as the
    console), else `natprog run`'s default address, with a note saying so."""
    base, _, warning = public_base(settings)
    if "public_base_url" in settings.model_fields_set:
        return base, None, warning
    note = (
        "NATPROG_PUBLIC_URL is not set and the CLI cannot know the address a server serves on "
        f"(it talks to the database only): these links use `natprog run`'s default, {base}. "
        "The console shows the links for the address it is served on; set NATPROG_PUBLIC_URL "
        "so that both give the same link."
    )
    return base, note, warning
