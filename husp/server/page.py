"""One page on the WebSocket: its session (the case it shows, its options, the frame in
flight), the messages it may send (HANDLERS: one handler per type, docs/architecture.md
"Page → server"), and the loop that reads them within a per-page budget.

Flow control: the server keeps at most one pose/frame message in flight per page. The
page acknowledges each (`ack`) once it has put it on its canvas, and reports it (`drawn`)
in the requestAnimationFrame after that; on the ack the server takes the NEWEST pose and
renders the next one (while the browser paints). So frames go out no faster than the page
takes them, and a pose that was overtaken while a frame was in flight is never sent
(newest wins, nothing queues).
"""

import asyncio
import dataclasses
import json
import logging
import math
import time

from aiohttp import WSMsgType, web

from husp.cases.errors import CaseError
from husp.scanner.state import ScanState
from husp.server import console, doppler, exercise, shapes
from husp.server.hub import Hub, broadcast
from husp.server.jsonsafe import dumps
from husp.server.middleware import json_response, origin_allowed

log = logging.getLogger("husp.server")

MAX_MESSAGE_BYTES = 64 * 1024
WS_CLOSE_TIMEOUT_S = 2.0  # how long a closing page may take to answer the close frame
HUB = web.AppKey("hub", Hub)
PRESSURE_MAX_N = 50.0  # ScanState's range: past any force a trainee presses with


class MessageError(ValueError):
    """A page's message that is not valid: rejected, logged, answered with an error."""


def _num(msg: dict, key: str, lo: float, hi: float) -> float:
    v = msg.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise MessageError(f"'{key}' must be a finite number")
    if not lo <= v <= hi:
        raise MessageError(f"'{key}' = {v} outside [{lo}, {hi}]")
    return float(v)


class Page:
    """One page on the WebSocket: its session state and its message handlers."""

    def __init__(self, hub: Hub, ws: web.WebSocketResponse, peer: str) -> None:
        self.hub, self.ws, self.peer = hub, ws, peer
        self.case_id: str | None = None
        self.contours = False
        self.encoding = "raw"
        self.gpu = False  # the page reslices on its GPU the frames it can (options `gpu`)
        self.target_id: str | None = None
        self.dirty = True
        self.acked = asyncio.Event()
        self.acked.set()
        # seq -> t_src_ns of the frames sent whose `drawn` report has not come yet
        self.sent: dict[int, int] = {}
        self.in_flight: int | None = None  # the seq whose `ack` releases the next frame
        self.logged_target: tuple | None = None  # (target id, state) last logged in a recording
        self.run = None  # the exercise attempt running on this page (husp/server/exercise.py)
        self.scan = ScanState()  # its console (console.py, doppler.py) and its keys' force
        self.pulsing = False  # the last frame showed an artery: a still probe's image beats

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
            beating = self.pulsing or doppler.on(self.scan)  # the heart moves the image
            wait = self.hub.pulse_interval_s() if beating else 0.1
            pose = await self.hub.slot.newer_than(last_seq, timeout=wait)
            beat = False  # a still probe's frame, only for the beating artery
            if pose is None:
                await exercise.tick(self)
                if not self.dirty and not self.pulsing and not doppler.on(self.scan):
                    continue
                beat = not self.dirty
                pose = self.hub.slot.pose
            self.dirty = False
            fresh = pose.seq != last_seq  # not a still probe's beat, re-rendered
            last_seq = pose.seq
            self.acked.clear()
            self.in_flight = pose.seq
            if fresh:  # only a new pose has a latency from its source to the screen
                self.sent[pose.seq] = pose.t_src_ns
            if len(self.sent) > 8:  # reports that never came (hidden tab): forget them
                del self.sent[min(self.sent)]
            if self.case_id is not None:
                try:
                    highlight = exercise.highlighting(self)  # needs the traced outline
                    contours = self.contours or highlight
                    data, meta = await self.hub.render_frame(
                        self.case_id, pose, contours, self.encoding, self.target_id,
                        self.scan_now(pose), self.gpu and not highlight,
                    )  # fmt: skip
                    target = meta.get("target")
                    self.pulsing = bool(meta.get("tissue", {}).get("pulsing"))
                    if not beat:  # the same pose again: nothing new for the log or an attempt
                        self.log_target(pose, target)
                        if exercise.feed(self, pose, target):
                            await exercise.finish(self)
                except Exception as e:
                    log.exception("rendering %s failed", self.case_id)
                    await self.send_json(shapes.error(f"render failed: {e}"))
                    self.case_id = None
                    continue
                if fresh:
                    self.hub.server_ms.append((time.monotonic_ns() - pose.t_src_ns) / 1e6)
                if not self.ws.closed:
                    await self.ws.send_bytes(data)
                    self.hub.frames_sent["gpu" if "gpu" in meta else "pixels"] += 1
            else:
                await self.send_json(shapes.pose_message(pose))

    def scan_now(self, pose) -> ScanState:
        """The page's ScanState for this frame: the probe's own force when it has a sensor
        (else the page's keys'), the scan time from the server's clock."""
        force = pose.pressure_n if pose.pressure_n is not None else self.scan.pressure_n
        force = min(max(float(force), 0.0), PRESSURE_MAX_N)
        return dataclasses.replace(self.scan, pressure_n=force, t_s=self.hub.scan_time_s())

    def log_target(self, pose, target: dict | None) -> None:
        """Into the recording this page started: each change of its target's state."""
        rec = self.hub.recorder
        if rec is None or self.hub.recording_page is not self or target is None:
            return
        now = (target["id"], target["state"])
        if now != self.logged_target:
            self.logged_target = now
            rec.note(
                pose.t_src_ns,
                "target",
                target=target["id"],
                state=target["state"],
                distance_mm=round(target["distance_mm"], 3),
                angle_deg=round(target["angle_deg"], 3),
                missing=target["structures_missing"],
            )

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
        handler = HANDLERS.get(msg["type"])
        if handler is None:
            raise MessageError(f"unknown message type {msg['type']!r}")
        try:
            await handler(self, msg)
        except (exercise.ExerciseMessageError, console.ConsoleMessageError) as e:
            raise MessageError(str(e)) from None

    async def on_ping(self, msg: dict) -> None:
        t = _num(msg, "t_page_ms", -1e15, 1e15)
        await self.send_json(shapes.pong(t, time.monotonic_ns()))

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
        # the animation frame that painted it, and (optionally) the page's own stages before;
        # all read before any is kept, so a bad stamp records none of the report
        stamps = [(_num(msg, key, 0, 2**63), figures) for key, figures in (
            ("t_drawn_server_ns", self.hub.latency_ms),
            ("t_received_server_ns", self.hub.received_ms),
            ("t_canvas_server_ns", self.hub.canvas_ms),
        ) if key in msg]  # fmt: skip
        for t, figures in stamps:
            lat = (t - t_src) / 1e6
            if -50.0 < lat < 10000.0:  # a bad clock estimate must not poison the figures
                figures.append(lat)

    async def on_select_case(self, msg: dict) -> None:
        case_id = msg.get("id")
        if case_id is None:
            self.case_id = None
        elif not isinstance(case_id, str) or case_id not in self.hub.library.ids():
            raise MessageError(f"no case {case_id!r}")
        else:
            try:  # load now (in a worker thread), so errors come back here
                live = await self.hub.library.open(case_id)
            except (KeyError, CaseError) as e:
                raise MessageError(f"case {case_id!r} is unusable: {e}") from None
            self.case_id = case_id
            pad = live.case.pad  # the probe's own motion sensor stays on it
            self.hub.slot.pad_bounds = (*pad.x_range_mm, *pad.y_range_mm)
        self.dirty = True
        self.acked.set()
        await self.send_json(shapes.case_selected(self.case_id))

    async def on_options(self, msg: dict) -> None:
        if "contours" in msg:
            if not isinstance(msg["contours"], bool):
                raise MessageError("'contours' must be true or false")
            self.contours = msg["contours"]
        if "encoding" in msg:
            if msg["encoding"] not in ("raw", "png"):
                raise MessageError("'encoding' must be 'raw' or 'png'")
            self.encoding = msg["encoding"]
        if "gpu" in msg:
            if not isinstance(msg["gpu"], bool):
                raise MessageError("'gpu' must be true or false")
            self.gpu = msg["gpu"]
        if "target" in msg:
            t = msg["target"]
            if t is not None and (not isinstance(t, str) or len(t) > 200):
                raise MessageError("'target' must be a target id or null")
            self.target_id = t
        self.dirty = True

    async def on_doppler(self, msg: dict) -> None:
        try:
            self.scan = doppler.updated(self.scan, msg)
        except ValueError as e:
            raise MessageError(str(e)) from None
        self.dirty = True

    async def on_pressure(self, msg: dict) -> None:
        force = _num(msg, "pressure_n", 0.0, PRESSURE_MAX_N)
        self.scan = dataclasses.replace(self.scan, pressure_n=force)
        self.hub.source.press(force)  # the virtual probe's force sensor: back in its frames
        self.dirty = True

    async def on_recentre(self, msg: dict) -> None:
        self.hub.slot.recentre(referenced=not self.hub.source.manual_orientation)

    async def on_pad(self, msg: dict) -> None:
        x = _num(msg, "x_mm", -1000, 1000)
        y = _num(msg, "y_mm", -1000, 1000)
        if self.hub.source.drives_pad:
            return  # a replay moves the pad itself
        self.hub.source.place_pad(x, y)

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
        meta = {"case": self.case_id, "target": self.target_id}
        for k in ("trainee", "exercise"):
            v = msg.get(k)
            if v is not None and (not isinstance(v, str) or not 0 < len(v) <= 64):
                raise MessageError(f"'{k}' must be a name (1 to 64 characters) or null")
            meta[k] = v
        if on:
            self.logged_target = None
            try:
                self.hub.start_recording(meta, page=self)
            except OSError:
                await broadcast(self.hub, self.hub.status())
                raise MessageError(self.hub.recording_error) from None
        else:
            self.hub.stop_recording()
        await broadcast(self.hub, self.hub.status())


#: the messages a page may send, and their handlers (docs/architecture.md "Page → server")
HANDLERS = {
    "ping": Page.on_ping,
    "ack": Page.on_ack,
    "drawn": Page.on_drawn,
    "select_case": Page.on_select_case,
    "options": Page.on_options,
    "pad": Page.on_pad,
    "orient": Page.on_orient,
    "pressure": Page.on_pressure,
    "recentre": Page.on_recentre,
    "set_source": Page.on_set_source,
    "record": Page.on_record,
    "doppler": Page.on_doppler,
    **exercise.HANDLERS,
    **console.HANDLERS,
}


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


async def serve_page(request: web.Request) -> web.StreamResponse:
    hub: Hub = request.app[HUB]
    if not origin_allowed(request):
        log.warning("refused WebSocket from origin %r", request.headers.get("Origin"))
        return json_response(shapes.http_error("origin not allowed"), status=403)
    # compress=False: aiohttp would otherwise accept the permessage-deflate every browser
    # offers and deflate each 433 kB frame (zlib, in a worker thread) for Chromium's network
    # process to inflate: 11 ms of a frame's way to the page on loopback, to save bytes that
    # cost nothing there (`husp bench socket_floor`, docs/app.md "Timing")
    ws = web.WebSocketResponse(
        heartbeat=10.0, max_msg_size=MAX_MESSAGE_BYTES, timeout=WS_CLOSE_TIMEOUT_S,
        compress=False,
    )  # fmt: skip
    await ws.prepare(request)
    client = Page(hub, ws, request.remote or "?")
    budget = TokenBucket(hub.message_rate, hub.message_burst)
    quiet = LogLimiter()

    def warn(text: str, *args, exc: bool = False) -> None:
        suffix = quiet.note()
        if suffix is not None:
            (log.exception if exc else log.warning)(text + "%s", *args, suffix)

    hub.clients.add(client)
    await client.send_json(shapes.hello(hub.library.summaries()))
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
                    await client.send_json(shapes.error(str(e)))
                except Exception as e:  # a bug met by one message must not end the session
                    hub.rejected += 1
                    warn("message from %s failed", client.peer, exc=True)
                    await client.send_json(shapes.error(f"failed: {e}"))
            elif msg.type == WSMsgType.BINARY:
                hub.rejected += 1
                warn("rejected binary message from %s", client.peer)
                await client.send_json(shapes.error("binary messages not accepted"))
            elif msg.type == WSMsgType.ERROR:
                log.warning("WebSocket error from %s: %s", client.peer, ws.exception())
            # Fairness: aiohttp hands out messages already buffered without yielding, so a
            # flooding client would hold the loop. Yield after every message, and past the
            # budget wait: this client's socket is then read no faster (TCP pushes back).
            await asyncio.sleep(budget.take())
    finally:
        sender.cancel()
        hub.clients.discard(client)
        try:  # an attempt still running is kept, abandoned
            await exercise.abandon(client)
        except Exception:
            log.exception("the abandoned attempt of %s was not stored", client.peer)
    return ws
