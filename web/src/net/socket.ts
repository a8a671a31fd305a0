// The WebSocket link to the HUSP server: JSON messages both ways, binary image frames in,
// reconnect with back-off, and a clock estimate so the page can report when it drew a pose
// in the server's monotonic clock (docs/architecture.md, "Server API").

import type { Contour, FrameMeta, PageMessage, PongMessage, ServerMessages } from "./messages";
import type { DopplerMap } from "../doppler/overlay";

export interface Frame {
  meta: FrameMeta;
  pixels: Uint8Array | null;
  png: Blob | null;
  /** performance.now() when its message was handled (the page's first stage) */
  receivedMs: number;
  /** the Doppler box's map, when the frame has one (meta.doppler) */
  doppler?: DopplerMap;
}

/** What the link reports: the server's text messages by type, a decoded image frame, and
 *  the connection opening and closing. */
export type LinkEvents = ServerMessages & { frame: Frame; open: void; close: void };

type Handler<K extends keyof LinkEvents> = (msg: LinkEvents[K]) => void;

// the types the page handles; anything else the server may add later is left alone
const KNOWN: Record<keyof ServerMessages, true> = {
  hello: true,
  cases: true,
  status: true,
  pose: true,
  pong: true,
  case: true,
  error: true,
  exercise: true,
};

export class Link {
  private ws: WebSocket | null = null;
  private handlers: { [K in keyof LinkEvents]?: Handler<K>[] } = {};
  private retryMs = 250;
  private pingTimer = 0;
  /** server_ns ≈ page_ms * 1e6 + offsetNs; from the ping with the shortest round trip */
  private offsetNs = 0;
  private bestRttMs = Infinity;
  connected = false;

  constructor(private url: string) {}

  on<K extends keyof LinkEvents>(type: K, h: Handler<K>): void {
    const list: Handler<K>[] = this.handlers[type] ?? [];
    list.push(h);
    this.handlers[type] = list as (typeof this.handlers)[K];
  }

  private emit<K extends keyof LinkEvents>(type: K, msg: LinkEvents[K]): void {
    for (const h of this.handlers[type] ?? []) (h as Handler<K>)(msg);
  }

  connect(): void {
    const ws = new WebSocket(this.url);
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    ws.onopen = () => {
      this.connected = true;
      this.retryMs = 250;
      this.bestRttMs = Infinity;
      this.emit("open", undefined);
      for (let i = 0; i < 5; i++) setTimeout(() => this.ping(), i * 40);
      this.pingTimer = window.setInterval(() => this.ping(), 2000);
    };
    ws.onclose = () => {
      this.connected = false;
      window.clearInterval(this.pingTimer);
      this.emit("close", undefined);
      setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 4000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") {
        let msg: ServerMessages[keyof ServerMessages];
        try {
          msg = JSON.parse(ev.data) as ServerMessages[keyof ServerMessages];
        } catch {
          console.warn("husp: bad message from server", ev.data);
          return;
        }
        if (msg.type === "pong") this.onPong(msg);
        if (Object.hasOwn(KNOWN, msg.type)) this.emit(msg.type, msg);
      } else {
        const frame = decodeFrame(ev.data as ArrayBuffer, performance.now());
        if (frame) this.emit("frame", frame);
      }
    };
  }

  send(msg: PageMessage): void {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(msg));
  }

  private ping(): void {
    this.send({ type: "ping", t_page_ms: performance.now() });
  }

  private onPong(msg: PongMessage): void {
    const now = performance.now();
    const rtt = now - msg.t_page_ms;
    // NTP's estimate: the server stamped its clock half-way through the round trip.
    if (rtt <= this.bestRttMs * 1.5 || rtt < 2) {
      this.bestRttMs = Math.min(this.bestRttMs, rtt);
      this.offsetNs = msg.t_server_ns - ((msg.t_page_ms + now) / 2) * 1e6;
    }
  }

  /** A page time (performance.now(), ms) in the server's monotonic clock (ns). */
  serverNs(pageMs: number): number {
    return pageMs * 1e6 + this.offsetNs;
  }
}

export function decodeFrame(buf: ArrayBuffer, receivedMs = 0): Frame | null {
  const bytes = new Uint8Array(buf);
  if (bytes.length < 8 || bytes[0] !== 0x48 || bytes[1] !== 0x55 || bytes[2] !== 0x53 || bytes[3] !== 0x46) {
    console.warn("husp: not a frame");
    return null;
  }
  const n = new DataView(buf).getUint32(4, true);
  const meta = JSON.parse(new TextDecoder().decode(bytes.subarray(8, 8 + n))) as FrameMeta;
  // with Doppler, its map ends the message: n int8 velocities, then n uint8 powers
  let doppler: DopplerMap | undefined;
  let end = bytes.length;
  if (meta.doppler) {
    const [c0, r0, c1, r1] = meta.doppler.box_px;
    const cells = (c1 - c0) * (r1 - r0);
    end -= 2 * cells;
    doppler = { velocity: new Int8Array(buf, end, cells), power: bytes.subarray(end + cells) };
  }
  // with contours, their points come after the pixels (husp/server/frames.py)
  if (meta.contours?.length) {
    end = takeContours(meta, buf, end, 8 + n);
    if (end < 0) {
      console.warn("husp: a frame whose contours' points overrun its message");
      return null;
    }
  }
  const body = bytes.subarray(8 + n, end);
  // raw pixels are a view of the message itself: no copy on the way to the canvas
  if (meta.encoding === "raw") return { meta, pixels: body, png: null, receivedMs, doppler };
  // the page reslices it on its GPU (gpu/reslice.ts): no pixels came
  if (meta.encoding === "gpu") return { meta, pixels: null, png: null, receivedMs, doppler };
  return { meta, pixels: null, png: new Blob([body], { type: "image/png" }), receivedMs, doppler };
}

/** The outlines' points on the wire: int32 (col, row) in tenths of a pixel. */
const POINT_SCALE = 10;

/** Fills meta.contours' polylines from the points that end at `end` (each contour's JSON
 *  has only `points`, its polylines' lengths); returns where the points start, or -1 when
 *  they would start before `first` (the message is not what its JSON says). */
function takeContours(meta: FrameMeta, buf: ArrayBuffer, end: number, first: number): number {
  type WireContour = Omit<Contour, "polylines"> & { points: number[] };
  const wire = meta.contours as unknown as WireContour[];
  let total = 0;
  for (const c of wire) for (const k of c.points ?? []) total += k;
  const start = end - 8 * total;
  if (!(start >= first)) return -1;
  // a DataView: little-endian whatever the platform, and at any offset (the pixels before
  // the points are any number of bytes)
  const view = new DataView(buf, start, 8 * total);
  let at = 0;
  meta.contours = wire.map(({ points, ...head }) => ({
    ...head,
    polylines: (points ?? []).map((k) => {
      const line: number[][] = new Array<number[]>(k);
      for (let j = 0; j < k; j++, at += 8) {
        line[j] = [view.getInt32(at, true) / POINT_SCALE, view.getInt32(at + 4, true) / POINT_SCALE];
      }
      return line;
    }),
  }));
  return start;
}
