"""The aiohttp application: wiring only. The parts live in their own modules:

- hub.py: the shared state (pose slot, source, recording, case library, render cache,
  latency) and the tasks that reach every page;
- page.py: one page's WebSocket session and HANDLERS, its message table;
- routes.py: the HTTP handlers and ROUTES, the one route table;
- middleware.py: the Host and Origin checks, the security headers;
- shapes.py: every JSON shape the server sends;
- source_spec.py: pose source specs and their trust rules.

Routes and message types are documented in docs/architecture.md ("Server API").
"""

import asyncio
from pathlib import Path

from aiohttp import WSCloseCode, web

from husp import REPO_ROOT
from husp.server.author import STUDIO
from husp.server.hub import Hub, library_watch, status_loop
from husp.server.middleware import CHECK_HOST, security_headers
from husp.server.page import HUB, MAX_MESSAGE_BYTES
from husp.server.routes import WEB_DIR, add_routes

__all__ = ["Hub", "make_app"]

STATUS_TASK = web.AppKey("status_task", asyncio.Task)
LIBRARY_TASK = web.AppKey("library_task", asyncio.Task)

DEFAULT_WEB_DIR = REPO_ROOT / "web" / "dist"


def make_app(
    hub: Hub, web_dir: Path = DEFAULT_WEB_DIR, loopback_only: bool = True, studio=None
) -> web.Application:
    """`studio` (husp.server.author.Studio) turns the authoring routes on (`husp author`)."""
    app = web.Application(middlewares=[security_headers], client_max_size=MAX_MESSAGE_BYTES)
    if studio is not None:
        app[STUDIO] = studio
    app[CHECK_HOST] = loopback_only
    app[HUB] = hub
    app[WEB_DIR] = Path(web_dir)
    add_routes(app)

    async def on_startup(app: web.Application) -> None:
        await hub.start()
        app[STATUS_TASK] = asyncio.create_task(status_loop(hub))
        app[LIBRARY_TASK] = asyncio.create_task(library_watch(hub))

    async def on_shutdown(app: web.Application) -> None:
        # Before aiohttp waits for the open requests to end: an open WebSocket ends only
        # when closed, so the server would otherwise wait for the heartbeat to fail (15 s).
        app[STATUS_TASK].cancel()
        closing = [
            c.ws.close(code=WSCloseCode.GOING_AWAY, message=b"server shutting down")
            for c in list(hub.clients)
        ]
        await asyncio.gather(*closing, return_exceptions=True)

    async def on_cleanup(app: web.Application) -> None:
        app[STATUS_TASK].cancel()
        app[LIBRARY_TASK].cancel()
        await hub.stop()
        if studio is not None:
            studio.close()

    app.on_startup.append(on_startup)
    app.on_shutdown.append(on_shutdown)
    app.on_cleanup.append(on_cleanup)
    return app
