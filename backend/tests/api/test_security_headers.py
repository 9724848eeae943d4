"""Every answer carries the security headers; the app's CSP allows only what it uses
(issue 8, defect 13). The e2e suite checks in Chromium that the app runs under it."""

from __future__ import annotations

from natprog.api.headers import APP_CSP


def directives(csp: str) -> dict[str, list[str]]:
    out = {}
    for part in csp.split(";"):
        name, *values = part.split()
        out[name] = values
    return out


def test_pages_api_answers_and_errors_carry_the_headers(client) -> None:
    for path in ("/", "/study/abc", "/api/health", "/api/session", "/api/nope"):
        r = client.get(path)
        assert r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["x-frame-options"] == "DENY", path
        assert r.headers["referrer-policy"] == "no-referrer", path
        csp = directives(r.headers["content-security-policy"])
        assert csp["frame-ancestors"] == ["'none'"], path
        assert csp["script-src"] == ["'self'"], path  # no inline or eval'd script
        assert csp["object-src"] == ["'none'"], path
    assert client.get("/api/health").headers["cache-control"] == "no-store"
    # Refusals made before a route runs carry them too.
    r = client.post("/api/session/events", content=b"a=b", headers={"Content-Type": "text/plain"})
    assert r.status_code == 415 and r.headers["x-frame-options"] == "DENY"


def test_the_docs_page_may_load_its_cdn_script_but_the_app_may_not() -> None:
    assert (
        "cdn.jsdelivr.net" not in APP_CSP and "'unsafe-inline'" not in APP_CSP.split("style-src")[0]
    )
