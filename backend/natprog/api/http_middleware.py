"""The base of this app's plain ASGI middlewares: they act on HTTP requests only and pass
everything else (lifespan, websockets) through untouched. Plain ASGI classes rather than
BaseHTTPMiddleware: no per-request task and no body buffering."""

from __future__ import annotations

from starlette.types import ASGIApp, Receive, Scope, Send


class HttpMiddleware:
    """Calls `http(scope, receive, send)` for HTTP requests; other scopes go straight on."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        await self.http(scope, receive, send)

    async def http(self, scope: Scope, receive: Receive, send: Send) -> None:
        raise NotImplementedError
