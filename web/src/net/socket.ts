// The WebSocket link to the HUSP server: JSON messages both ways, binary image frames in,
// reconnect with back-off, and a clock estimate so the page can report when it drew a pose
// in the server's monotonic clock (docs/architecture.md, "Server API").

export interface Pose {
  x_mm: number;
  y_mm: number;
  roll_deg: number;
  pitch_deg: number;
  yaw_deg: number;
  seq: number;
  t_src_ns: number;
  source: string;
}

export interface Contour {
  name: string;
  kind: string;
  color: string;
  /** closed polylines in image pixels [[col,row],...] */
  paths: number[][][];
}

export interface TargetState {
  id: string;
  name: string;
  plane?: number[][];
  structures_missing?: string[];
  state: "green" | "yellow" | "red";
  structure?: string;
  structure_visible?: boolean;
  /** signed errors from the pose to the target: what remains to do */
  delta: { x_mm: number; y_mm: number; roll_deg: number; pitch_deg: number; yaw_deg: number };
  tolerance: { position_mm: number; angle_deg: number };
  distance_mm: number;
  angle_deg: number;
  box?: number[] | null;
}

export interface FrameMeta {
  type: "frame";
  case: string;
  seq: number;
  t_src_ns: number;
  width: number;
  height: number;
  encoding: "raw" | "png";
  spacing_mm: [number, number];
  depth_mm: number;
  width_mm: number;
  pose: Pose;
  contours?: Contour[];
  target?: TargetState | null;
  plane?: number[][];
}

export interface Frame {
  meta: FrameMeta;
  pixels: Uint8Array | null;
  png: Blob | null;
}

export interface SourceStatus {
  kind: string;
  label: string;
  state: string;
  detail: string;
  rate_hz: number;
  frames: number;
  drops: number;
  crc_errors: number;
  manual_orientation: boolean;
}

export interface ServerStatus {
  type: "status";
  source: SourceStatus;
  recording: string | null;
  /** why the last recording stopped or could not start (disk full, no folder), else null */
  recording_error: string | null;
  clients: number;
}

type Handler = (msg: any) => void;

export class Link {
  private ws: WebSocket | null = null;
  private handlers = new Map<string, Handler[]>();
  private retryMs = 250;
  private pingTimer = 0;
  /** server_ns ≈ page_ms * 1e6 + offsetNs; from the ping with the shortest round trip */
  private offsetNs = 0;
  private bestRttMs = Infinity;
  connected = false;

  constructor(private url: string) {}

  on(type: string, h: Handler): void {
    const list = this.handlers.get(type) ?? [];
    list.push(h);
    this.handlers.set(type, list);
  }

  private emit(type: string, msg: any): void {
    for (const h of this.handlers.get(type) ?? []) h(msg);
  }

  connect(): void {
    const ws = new WebSocket(this.url);
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    ws.onopen = () => {
      this.connected = true;
      this.retryMs = 250;
      this.bestRttMs = Infinity;
      this.emit("open", {});
      for (let i = 0; i < 5; i++) setTimeout(() => this.ping(), i * 40);
      this.pingTimer = window.setInterval(() => this.ping(), 2000);
    };
    ws.onclose = () => {
      this.connected = false;
      window.clearInterval(this.pingTimer);
      this.emit("close", {});
      setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 4000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") {
        let msg: any;
        try {
          msg = JSON.parse(ev.data);
        } catch {
          console.warn("husp: bad message from server", ev.data);
          return;
        }
        if (msg.type === "pong") this.onPong(msg);
        this.emit(msg.type, msg);
      } else {
        const frame = decodeFrame(ev.data as ArrayBuffer);
        if (frame) this.emit("frame", frame);
      }
    };
  }

  send(msg: object): void {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(msg));
  }

  private ping(): void {
    this.send({ type: "ping", t_page_ms: performance.now() });
  }

  private onPong(msg: { t_page_ms: number; t_server_ns: number }): void {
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

export function decodeFrame(buf: ArrayBuffer): Frame | null {
  const bytes = new Uint8Array(buf);
  if (bytes.length < 8 || bytes[0] !== 0x48 || bytes[1] !== 0x55 || bytes[2] !== 0x53 || bytes[3] !== 0x46) {
    console.warn("husp: not a frame");
    return null;
  }
  const n = new DataView(buf).getUint32(4, true);
  const meta = JSON.parse(new TextDecoder().decode(bytes.subarray(8, 8 + n))) as FrameMeta;
  const body = bytes.subarray(8 + n);
  if (meta.encoding === "raw") return { meta, pixels: body, png: null };
  return { meta, pixels: null, png: new Blob([body], { type: "image/png" }) };
}
