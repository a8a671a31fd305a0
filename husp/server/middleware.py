"""Who may ask: the Host check (DNS rebinding), the Origin check on state-changing requests
and on the WebSocket, and the security headers on every answer."""

import logging

from aiohttp import web

from husp.server import shapes
from husp.server.jsonsafe import dumps

log = logging.getLogger("husp.server")

CHECK_HOST = web.AppKey("check_host", bool)
LOOPBACK_NAMES = {"127.0.0.1", "localhost", "::1", "[::1]"}


def json_response(obj, status: int = 200) -> web.Response:
    """A JSON answer without NaN/Infinity (husp.server.jsonsafe): every HTTP answer."""
    return web.json_response(obj, status=status, dumps=dumps)


def origin_allowed(request: web.Request) -> bool:
    """A page may connect only from the origin the server itself serves (same host:port).
    Tools without a browser send no Origin; a page always does, so a foreign page is
    refused while local scripts and tests still connect."""
    origin = request.headers.get("Origin")
    if origin is None:
        return True
    host = request.headers.get("Host", "")
    return origin in (f"http://{host}", f"https://{host}")


def host_name(host: str) -> str:
    """'localhost:8770' -> 'localhost', '[::1]:8770' -> '[::1]'."""
    if host.startswith("["):
        return host.split("]")[0] + "]"
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


@web.middleware
async def security_headers(request: web.Request, handler):
    # DNS rebinding: a foreign page whose name resolves to 127.0.0.1 would pass the
    # same-origin check with its own Host; only loopback names are served (unless the
    # server was started for remote use).
    if request.app[CHECK_HOST] and host_name(request.headers.get("Host", "")) not in LOOPBACK_NAMES:
        log.warning("refused request for host %r", request.headers.get("Host"))
        return json_response(shapes.http_error("host not allowed"), status=403)
    # A foreign page may send a "simple" POST (no preflight) to the loopback: a request
    # that changes state must come from the app's own origin, as the WebSocket must.
    if request.method not in ("GET", "HEAD", "OPTIONS") and not origin_allowed(request):
        log.warning("refused %s %s from origin %r", request.method, request.path,
                    request.headers.get("Origin"))  # fmt: skip
        return json_response(shapes.http_error("origin not allowed"), status=403)
    resp = await handler(request)
    resp.headers.setdefault("X-Content-Type-Options", "nosniff")
    resp.headers.setdefault("Referrer-Policy", "no-referrer")
    return resp
