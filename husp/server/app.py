"""The aiohttp application: static web app, case library API, and the live WebSocket.

Routes and message types are documented in docs/architecture.md ("Server API").

Flow control on the WebSocket: the server keeps at most one pose/frame message in flight
per page. The page acknowledges each (`ack`) once it has put it on its canvas, and
reports it (`drawn`) in the requestAnimationFrame after that; on the ack the server takes
the NEWEST pose and renders the next one (while the browser paints). So frames go out no
faster than the page takes them, and a pose that was overtaken while a frame was in
flight is never sent (newest wins, nothing queues).
"""

import asyncio
import collections
import contextlib
import functools
import json
import logging
import math
import time
from pathlib import Path

from aiohttp import WSCloseCode, WSMsgType, web

from husp import REPO_ROOT
from husp.cases.errors import CaseError
from husp.server.frames import encode_frame
from husp.server.jsonsafe import dumps
from husp.server.library import CaseLibrary
from husp.server.pose import Pose, PoseSlot
from husp.server.sources import ManualSource, Recorder, Source, new_recorder

log = logging.getLogger("husp.server")

PROTOCOL_VERSION = 1
ACK_TIMEOUT_S = 0.25  # a page that stops acknowledging (hidden tab) still gets 4 frames/s
MAX_MESSAGE_BYTES = 64 * 1024
STATUS_PERIOD_S = 0.5
LIBRARY_POLL_S = 1.0  # how often the case library folder is looked at for changes
LATENCY_KEEP = 20000
# One page's messages are handled at most MESSAGE_RATE a second (bursts of MESSAGE_BURST):
# a page sends about 200 a second (ack + drawn per frame, pad and key moves, pings); a
# flooding client is then read no faster, so the other pages keep their share of the loop.
MESSAGE_RATE = 1000.0
MESSAGE_BURST = 200
WS_CLOSE_TIMEOUT_S = 2.0  # how long a closing page may take to answer the close frame

HUB = web.AppKey("hub", object)
WEB_DIR = web.AppKey("web_dir", Path)
STATUS_TASK = web.AppKey("status_task", asyncio.Task)
LIBRARY_TASK = web.AppKey("library_task", asyncio.Task)
CHECK_HOST = web.AppKey("check_host", bool)

DEFAULT_WEB_DIR = REPO_ROOT / "web" / "dist"
DEFAULT_RECORDINGS_DIR = REPO_ROOT / "out" / "recordings"


class MessageError(ValueError):
    """A page's message that is not valid: rejected, logged, answered with an error."""


def _num(msg: dict, key: str, lo: float, hi: float) -> float:
    v = msg.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise MessageError(f"'{key}' must be a finite number")
    if not lo <= v <= hi:
        raise MessageError(f"'{key}' = {v} outside [{lo}, {hi}]")
    return float(v)


class Hub:
    """The server's state: the pose slot, the active source, the case library, the pages."""

    def __init__(
        self,
        library: CaseLibrary,
        source_factory,
        source_spec: str = "none",
        recordings_dir: Path = DEFAULT_RECORDINGS_DIR,
    ) -> None:
        self.slot = PoseSlot()
        self.library = library
        self.source_factory = source_factory  # (spec, slot, trusted) -> Source
        self.source_spec = source_spec
        self.source: Source = ManualSource(self.slot)
        self._source_task: asyncio.Task | None = None
        self.recordings_dir = Path(recordings_dir)
        self.recorder: Recorder | None = None
        self.latency_ms: collections.deque[float] = collections.deque(maxlen=LATENCY_KEEP)
        self.server_ms: collections.deque[float] = collections.deque(maxlen=LATENCY_KEEP)
        self.clients: set[Client] = set()
        self.recording_error: str | None = None
        self.rejected = 0
        self.ack_timeout_s = ACK_TIMEOUT_S
        self.message_rate, self.message_burst = MESSAGE_RATE, MESSAGE_BURST
        self._render_cache: dict = {}
        self._render_lock = asyncio.Lock()
        # one source switch at a time (and none after stop): two pages switching at once
        # must not leave a source running that the hub no longer holds
        self._source_lock = asyncio.Lock()
        self._stopped = False
        self._tasks: set[asyncio.Task] = set()

    async def start(self) -> None:
        await self.set_source(self.source_spec)

    async def stop(self) -> None:
        async with self._source_lock:
            self._stopped = True
            await self._stop_source()
        self.stop_recording()

    async def _stop_source(self) -> None:
        if self._source_task is not None:
            self._source_task.cancel()
            try:
                await self._source_task
            except (asyncio.CancelledError, Exception):
                pass
            self._source_task = None
        await self.source.close()

    async def set_source(self, spec: str, trusted: bool = True) -> None:
        """Switch the pose source. `trusted` (the command line) may name any replay file;
        a page may only pick recordings in the recordings folder and listed serial ports."""
        async with self._source_lock:
            if self._stopped:
                raise ValueError("the server is stopping")
            # building a source may read a long recording or list the ports: off the loop
            loop = asyncio.get_running_loop()
            build = functools.partial(self.source_factory, spec, self.slot, trusted)
            new = await loop.run_in_executor(None, build)  # ValueError on a bad spec
            await self._stop_source()
            self.source, self.source_spec = new, spec
            self._source_task = asyncio.create_task(self._run_source(new))
        log.info("pose source: %s", new.label)

    async def _run_source(self, source: Source) -> None:
        try:
            await source.run()
        except asyncio.CancelledError:
            raise
        except Exception as e:  # a source failing must not take the server down
            log.exception("pose source %s failed", source.label)
            source.state, source.detail = "failed", str(e)

    def start_recording(self) -> Path:
        """A new recording (OSError if it cannot even start: the page is told)."""
        self.stop_recording()
        self.recording_error = None
        try:
            self.recorder = new_recorder(self.recordings_dir, on_error=self._recording_failed)
        except OSError as e:
            self.recording_error = f"cannot record: {e.strerror or e}"
            raise
        self.slot.listeners.append(self.recorder.write)
        log.info("recording poses to %s", self.recorder.path)
        return self.recorder.path

    def stop_recording(self) -> None:
        rec, self.recorder = self.recorder, None
        if rec is None:
            return
        with contextlib.suppress(ValueError):
            self.slot.listeners.remove(rec.write)
        rec.close()  # never raises: a failed last write calls _recording_failed
        if rec.error is None:
            log.info("recorded %d poses to %s", rec.kept, rec.path)

    def _recording_failed(self, rec: Recorder) -> None:
        """The disk filled (or failed) while recording: stop it, keep the file, tell the
        pages. The pose source goes on."""
        if rec is self.recorder:
            self.recorder = None
            with contextlib.suppress(ValueError):
                self.slot.listeners.remove(rec.write)
        self.recording_error = f"recording stopped: {rec.error}; {rec.kept} poses kept"
        try:
            asyncio.get_running_loop()
        except RuntimeError:
            return
        self._spawn(broadcast(self, {"type": "error", "message": self.recording_error}))
        self._spawn(broadcast(self, self.status()))

    def _spawn(self, coro) -> None:
        task = asyncio.create_task(coro)
        self._tasks.add(task)  # held until done: the loop keeps only weak references
        task.add_done_callback(self._tasks.discard)

    def status(self) -> dict:
        return {
            "type": "status",
            "source": self.source.status(),
            "recording": str(self.recorder.path.name) if self.recorder else None,
            "recording_error": self.recording_error,
            "clients": len(self.clients),
            "rejected_messages": self.rejected,
        }

    async def render(
        self, case_id: str, pose: Pose, contours: bool, encoding: str, target: str | None = None
    ) -> bytes:
        """One encoded frame for (case, pose); shared by every page showing the same."""
        key = (case_id, pose.seq, contours, encoding, target)
        async with self._render_lock:
            hit = self._render_cache.get(key)
            if hit is not None:
                return hit
            case = self.library.get(case_id)
            loop = asyncio.get_running_loop()

            def work() -> bytes:
                image, meta = case.frame(pose, contours=contours, target_id=target)
                meta.update(type="frame", case=case_id, seq=pose.seq, t_src_ns=pose.t_src_ns)
                meta["pose"] = pose.to_json()
                meta["t_sent_ns"] = time.monotonic_ns()
                return encode_frame(meta, image, encoding)

            data = await loop.run_in_executor(None, work)
            self._render_cache = {key: data}
            return data

    def latency_summary(self) -> dict:
        def summary(vals) -> dict:
            if not vals:
                return {"count": 0}
            s = sorted(vals)
            n = len(s)
            return {
                "count": n,
                "median_ms": round(s[n // 2], 3),
                "p99_ms": round(s[min(n - 1, int(0.99 * n))], 3),
                "max_ms": round(s[-1], 3),
            }

        return {
            "source_to_drawn": summary(self.latency_ms),
            "source_to_sent": summary(self.server_ms),
        }


class Client:
    """One page on the WebSocket."""

    def __init__(self, hub: Hub, ws: web.WebSocketResponse, peer: str) -> None:
        self.hub, self.ws, self.peer = hub, ws, peer
        self.case_id: str | None = None
        self.contours = False
        self.encoding = "raw"
        self.target_id: str | None = None
        self.dirty = True
        self.acked = asyncio.Event()
        self.acked.set()
        # seq -> t_src_ns of the frames sent whose `drawn` report has not come yet
        self.sent: dict[int, int] = {}
        self.in_flight: int | None = None  # the seq whose `ack` releases the next frame

    async def send_json(self, obj: dict) -> None:
        if not self.ws.closed:
            await self.ws.send_str(dumps(obj))

    async def sender(self) -> None:
        last_seq = -1
        while not self.ws.closed:
            try:
                await asyncio.wait_for(self.acked.wait(), self.hub.ack_timeout_s)
            except TimeoutError:
                pass
            pose = await self.hub.slot.newer_than(last_seq, timeout=0.1)
            if pose is None:
                if not self.dirty:
                    continue
                pose = self.hub.slot.pose
            self.dirty = False
            last_seq = pose.seq
            self.acked.clear()
            self.in_flight = pose.seq
            self.sent[pose.seq] = pose.t_src_ns
            if len(self.sent) > 8:  # reports that never came (hidden tab): forget them
                del self.sent[min(self.sent)]
            if self.case_id is not None:
                try:
                    data = await self.hub.render(
                        self.case_id, pose, self.contours, self.encoding, self.target_id
                    )
                except Exception as e:
                    log.exception("rendering %s failed", self.case_id)
                    await self.send_json({"type": "error", "message": f"render failed: {e}"})
                    self.case_id = None
                    continue
                self.hub.server_ms.append((time.monotonic_ns() - pose.t_src_ns) / 1e6)
                if not self.ws.closed:
                    await self.ws.send_bytes(data)
            else:
                msg = {"type": "pose", "seq": pose.seq, "t_src_ns": pose.t_src_ns}
                msg["pose"] = pose.to_json()
                await self.send_json(msg)

    async def handle(self, text: str) -> None:
        if len(text) > MAX_MESSAGE_BYTES:
            raise MessageError("message too long")
        try:
            msg = json.loads(text)
        except json.JSONDecodeError as e:
            raise MessageError(f"not JSON: {e}") from None
        except RecursionError:
            raise MessageError("not JSON: nested too deeply") from None
        if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
            raise MessageError("a message is a JSON object with a string 'type'")
        kind = msg["type"]
        handler = getattr(self, "on_" + kind, None) if kind.isidentifier() else None
        if handler is None:
            raise MessageError(f"unknown message type {kind!r}")
        await handler(msg)

    async def on_ping(self, msg: dict) -> None:
        t = _num(msg, "t_page_ms", -1e15, 1e15)
        await self.send_json({"type": "pong", "t_page_ms": t, "t_server_ns": time.monotonic_ns()})

    async def on_ack(self, msg: dict) -> None:
        """The page has the frame on its canvas: the next one may be rendered while the
        browser paints this one (its `drawn` report follows with the paint's time)."""
        seq = int(_num(msg, "seq", 0, 2**53))
        if seq == self.in_flight:
            self.acked.set()

    async def on_drawn(self, msg: dict) -> None:
        seq = int(_num(msg, "seq", 0, 2**53))
        if seq == self.in_flight:
            self.acked.set()  # a page that only reports `drawn` (no `ack`) works too
        t_src = self.sent.pop(seq, None)
        if t_src is None:
            return  # a report for a frame forgotten after a time-out: ignore
        if "t_drawn_server_ns" in msg:
            t_drawn = _num(msg, "t_drawn_server_ns", 0, 2**63)
            lat = (t_drawn - t_src) / 1e6
            if -50.0 < lat < 10000.0:  # a bad clock estimate must not poison the figures
                self.hub.latency_ms.append(lat)

    async def on_select_case(self, msg: dict) -> None:
        case_id = msg.get("id")
        if case_id is None:
            self.case_id = None
        elif not isinstance(case_id, str) or case_id not in self.hub.library.ids():
            raise MessageError(f"no case {case_id!r}")
        else:
            try:  # load now (in a worker thread), so errors come back here
                await self.hub.library.open(case_id)
            except (KeyError, CaseError) as e:
                raise MessageError(f"case {case_id!r} is unusable: {e}") from None
            self.case_id = case_id
        self.dirty = True
        self.acked.set()
        await self.send_json({"type": "case", "id": self.case_id})

    async def on_options(self, msg: dict) -> None:
        if "contours" in msg:
            if not isinstance(msg["contours"], bool):
                raise MessageError("'contours' must be true or false")
            self.contours = msg["contours"]
        if "encoding" in msg:
            if msg["encoding"] not in ("raw", "png"):
                raise MessageError("'encoding' must be 'raw' or 'png'")
            self.encoding = msg["encoding"]
        if "target" in msg:
            t = msg["target"]
            if t is not None and (not isinstance(t, str) or len(t) > 200):
                raise MessageError("'target' must be a target id or null")
            self.target_id = t
        self.dirty = True

    async def on_recentre(self, msg: dict) -> None:
        self.hub.slot.recentre(referenced=not self.hub.source.manual_orientation)

    async def on_pad(self, msg: dict) -> None:
        x = _num(msg, "x_mm", -1000, 1000)
        y = _num(msg, "y_mm", -1000, 1000)
        if self.hub.source.drives_pad:
            return  # a replay moves the pad itself
        self.hub.slot.update("pad", x_mm=x, y_mm=y)

    async def on_orient(self, msg: dict) -> None:
        roll = _num(msg, "roll_deg", -180, 180)
        pitch = _num(msg, "pitch_deg", -90, 90)
        yaw = _num(msg, "yaw_deg", -360, 360)
        if not self.hub.source.manual_orientation:
            return  # the probe sets the orientation; keys are ignored, not an error
        self.hub.source.orient(roll, pitch, yaw)

    async def on_set_source(self, msg: dict) -> None:
        spec = msg.get("spec")
        if not isinstance(spec, str) or len(spec) > 200:
            raise MessageError("'spec' must be a string")
        try:
            await self.hub.set_source(spec, trusted=False)
        except (ValueError, OSError) as e:
            raise MessageError(str(e)) from None
        await broadcast(self.hub, self.hub.status())

    async def on_record(self, msg: dict) -> None:
        on = msg.get("on")
        if not isinstance(on, bool):
            raise MessageError("'on' must be true or false")
        if on:
            try:
                self.hub.start_recording()
            except OSError:
                await broadcast(self.hub, self.hub.status())
                raise MessageError(self.hub.recording_error) from None
        else:
            self.hub.stop_recording()
        await broadcast(self.hub, self.hub.status())


async def broadcast(hub: Hub, obj: dict) -> None:
    text = dumps(obj)
    for c in list(hub.clients):
        if not c.ws.closed:
            try:
                await c.ws.send_str(text)
            except ConnectionError:
                pass


class TokenBucket:
    """`rate` events a second on average, `burst` at once: take() is the wait (s) before
    the next event may go ahead."""

    def __init__(self, rate: float, burst: float) -> None:
        self.rate, self.burst = rate, burst
        self.tokens = float(burst)
        self._t = time.monotonic()

    def take(self) -> float:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self._t) * self.rate)
        self._t = now
        self.tokens -= 1.0
        return 0.0 if self.tokens >= 0 else -self.tokens / self.rate


class LogLimiter:
    """A page's rejected messages go to the log at most 10 at once, then one each 5 s;
    the next line says how many were left out (they are all counted in the status)."""

    def __init__(self, burst: int = 10, every_s: float = 5.0) -> None:
        self._bucket = TokenBucket(1.0 / every_s, burst)
        self.suppressed = 0

    def note(self) -> str | None:
        """None: do not log this one; else a suffix ('' or the count left out)."""
        if self._bucket.take() > 0:
            self._bucket.tokens += 1.0  # a refused line costs nothing
            self.suppressed += 1
            return None
        n, self.suppressed = self.suppressed, 0
        return f" ({n} more not logged)" if n else ""


def origin_allowed(request: web.Request) -> bool:
    """A page may connect only from the origin the server itself serves (same host:port).
    Tools without a browser send no Origin; a page always does, so a foreign page is
    refused while local scripts and tests still connect."""
    origin = request.headers.get("Origin")
    if origin is None:
        return True
    host = request.headers.get("Host", "")
    return origin in (f"http://{host}", f"https://{host}")


async def ws_handler(request: web.Request) -> web.StreamResponse:
    hub: Hub = request.app[HUB]
    if not origin_allowed(request):
        log.warning("refused WebSocket from origin %r", request.headers.get("Origin"))
        return json_response({"error": "origin not allowed"}, status=403)
    ws = web.WebSocketResponse(
        heartbeat=10.0, max_msg_size=MAX_MESSAGE_BYTES, timeout=WS_CLOSE_TIMEOUT_S
    )
    await ws.prepare(request)
    client = Client(hub, ws, request.remote or "?")
    budget = TokenBucket(hub.message_rate, hub.message_burst)
    quiet = LogLimiter()

    def warn(text: str, *args, exc: bool = False) -> None:
        suffix = quiet.note()
        if suffix is not None:
            (log.exception if exc else log.warning)(text + "%s", *args, suffix)

    hub.clients.add(client)
    await client.send_json(
        {"type": "hello", "version": PROTOCOL_VERSION, "cases": hub.library.summaries()}
    )
    await client.send_json(hub.status())
    sender = asyncio.create_task(client.sender())
    try:
        async for msg in ws:
            if msg.type == WSMsgType.TEXT:
                try:
                    await client.handle(msg.data)
                except MessageError as e:
                    hub.rejected += 1
                    warn("rejected message from %s: %s", client.peer, e)
                    await client.send_json({"type": "error", "message": str(e)})
                except Exception as e:  # a bug met by one message must not end the session
                    hub.rejected += 1
                    warn("message from %s failed", client.peer, exc=True)
                    await client.send_json({"type": "error", "message": f"failed: {e}"})
            elif msg.type == WSMsgType.BINARY:
                hub.rejected += 1
                warn("rejected binary message from %s", client.peer)
                await client.send_json({"type": "error", "message": "binary messages not accepted"})
            elif msg.type == WSMsgType.ERROR:
                log.warning("WebSocket error from %s: %s", client.peer, ws.exception())
            # Fairness: aiohttp hands out messages already buffered without yielding, so a
            # flooding client would hold the loop. Yield after every message, and past the
            # budget wait: this client's socket is then read no faster (TCP pushes back).
            await asyncio.sleep(budget.take())
    finally:
        sender.cancel()
        hub.clients.discard(client)
    return ws


async def library_watch(app: web.Application) -> None:
    """Poll the case library folder: a case added, changed or removed reaches every page
    as a `cases` message, without a restart."""
    hub: Hub = app[HUB]
    loop = asyncio.get_running_loop()
    while True:
        await asyncio.sleep(LIBRARY_POLL_S)
        try:
            changed = await loop.run_in_executor(None, hub.library.scan)
        except Exception:  # a scan failing must not end the watch
            log.exception("scanning the case library failed")
            continue
        if changed:
            await library_changed(hub)


async def library_changed(hub: Hub) -> None:
    """Pages showing a case that is gone (or now unusable) are deselected (`case` with
    id null: poses only from now on); every page gets the new list; pages showing a case
    that changed get a frame of its new version."""
    usable = set(hub.library.ids())
    for c in list(hub.clients):
        if c.case_id is not None and c.case_id not in usable:
            c.case_id = None
            await c.send_json({"type": "case", "id": None})
        c.dirty = True  # the next frame (flow control as ever) comes from the new version
    hub._render_cache = {}  # a changed case must not be answered from the old one's frame
    await broadcast(hub, {"type": "cases", "cases": hub.library.summaries()})


async def status_loop(app: web.Application) -> None:
    hub: Hub = app[HUB]
    while True:
        await asyncio.sleep(STATUS_PERIOD_S)
        await broadcast(hub, hub.status())


# --- HTTP ---------------------------------------------------------------------------


def json_response(obj, status: int = 200) -> web.Response:
    """A JSON answer without NaN/Infinity (husp.server.jsonsafe)."""
    return web.json_response(obj, status=status, dumps=dumps)


def safe_join(root: Path, rel: str) -> Path | None:
    """root/rel if it stays inside root (after resolving '..' and symlinks), else None."""
    if "\x00" in rel:
        return None
    root = root.resolve()
    try:
        path = (root / rel.lstrip("/")).resolve()
    except (OSError, ValueError):
        return None
    return path if path.is_relative_to(root) else None


async def static_handler(request: web.Request) -> web.StreamResponse:
    web_dir: Path = request.app[WEB_DIR]
    rel = request.match_info.get("path", "") or "index.html"
    path = safe_join(web_dir, rel)
    if path is None:
        raise web.HTTPForbidden(text="path outside the web app")
    if path.is_dir():
        path = path / "index.html"
    if not path.is_file():
        if not (web_dir / "index.html").is_file():
            raise web.HTTPNotFound(
                text="the web app is not built: run `make web` (npm run build in web/)"
            )
        raise web.HTTPNotFound()
    return web.FileResponse(path, headers={"Cache-Control": "no-cache"})


async def api_status(request: web.Request) -> web.Response:
    return json_response(request.app[HUB].status())


async def api_cases(request: web.Request) -> web.Response:
    return json_response({"cases": request.app[HUB].library.summaries()})


async def _case(request: web.Request):
    """The case of the URL, loaded off the event loop: 404 for an unknown id, 422 with the
    loader's message for a case that cannot be loaded."""
    hub: Hub = request.app[HUB]
    case_id = request.match_info["case"]
    try:
        return await hub.library.open(case_id)
    except KeyError:
        raise web.HTTPNotFound(text=f"no case {case_id!r}") from None
    except CaseError as e:
        raise web.HTTPUnprocessableEntity(text=f"case {case_id} is unusable: {e}") from None


async def api_case(request: web.Request) -> web.Response:
    return json_response((await _case(request)).describe())


async def api_anatomy(request: web.Request) -> web.Response:
    case = await _case(request)
    loop = asyncio.get_running_loop()
    index = await loop.run_in_executor(None, case.anatomy_index)
    return json_response(index)


async def api_anatomy_mesh(request: web.Request) -> web.Response:
    case = await _case(request)
    name = request.match_info["name"]
    loop = asyncio.get_running_loop()
    data = await loop.run_in_executor(None, case.anatomy_mesh, name)
    if data is None:
        raise web.HTTPNotFound(text=f"no mesh {name!r}")
    return web.Response(body=data, content_type="application/octet-stream")


async def api_case_file(request: web.Request) -> web.StreamResponse:
    case = await _case(request)
    path = safe_join(case.root, request.match_info["path"])
    if path is None:
        raise web.HTTPForbidden(text="path outside the case folder")
    if not path.is_file():
        raise web.HTTPNotFound()
    return web.FileResponse(path)


async def api_latency(request: web.Request) -> web.Response:
    hub: Hub = request.app[HUB]
    if request.method == "POST":
        hub.latency_ms.clear()
        hub.server_ms.clear()
    return json_response(hub.latency_summary())


async def api_ports(request: web.Request) -> web.Response:
    from serial.tools import list_ports

    from husp.server.sources import probe_like

    # the ports a page may pick: the ones that may be a probe (the source factory's rule)
    loop = asyncio.get_running_loop()
    found = await loop.run_in_executor(None, list_ports.comports)
    ports = [{"device": p.device, "description": p.description} for p in found if probe_like(p)]
    recs = sorted(p.name for p in request.app[HUB].recordings_dir.glob("*.jsonl"))
    return json_response({"ports": ports, "recordings": recs})


LOOPBACK_NAMES = {"127.0.0.1", "localhost", "::1", "[::1]"}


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
        return json_response({"error": "host not allowed"}, status=403)
    # A foreign page may send a "simple" POST (no preflight) to the loopback: a request
    # that changes state must come from the app's own origin, as the WebSocket must.
    if request.method not in ("GET", "HEAD", "OPTIONS") and not origin_allowed(request):
        log.warning("refused %s %s from origin %r", request.method, request.path,
                    request.headers.get("Origin"))  # fmt: skip
        return json_response({"error": "origin not allowed"}, status=403)
    resp = await handler(request)
    resp.headers.setdefault("X-Content-Type-Options", "nosniff")
    resp.headers.setdefault("Referrer-Policy", "no-referrer")
    return resp


def make_app(
    hub: Hub, web_dir: Path = DEFAULT_WEB_DIR, loopback_only: bool = True
) -> web.Application:
    app = web.Application(middlewares=[security_headers], client_max_size=MAX_MESSAGE_BYTES)
    app[CHECK_HOST] = loopback_only
    app[HUB] = hub
    app[WEB_DIR] = Path(web_dir)
    app.router.add_get("/ws", ws_handler)
    app.router.add_get("/api/status", api_status)
    app.router.add_get("/api/cases", api_cases)
    app.router.add_get("/api/cases/{case}", api_case)
    app.router.add_get("/api/cases/{case}/anatomy", api_anatomy)
    app.router.add_get("/api/cases/{case}/anatomy/{name}.bin", api_anatomy_mesh)
    app.router.add_get("/api/cases/{case}/files/{path:.+}", api_case_file)
    app.router.add_route("*", "/api/latency", api_latency)
    app.router.add_get("/api/ports", api_ports)
    app.router.add_get("/{path:.*}", static_handler)

    async def on_startup(app: web.Application) -> None:
        await hub.start()
        app[STATUS_TASK] = asyncio.create_task(status_loop(app))
        app[LIBRARY_TASK] = asyncio.create_task(library_watch(app))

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

    app.on_startup.append(on_startup)
    app.on_shutdown.append(on_shutdown)
    app.on_cleanup.append(on_cleanup)
    return app
