// The pad view: the scanning pad seen from above, the probe's footprint where it is and how
// it is turned, the target footprint, and the path between them (an arrow to slide along,
// a curved arrow to turn). Pad frame P: x forward = up the screen, y right = screen right.

import type { PadBounds } from "../input/padmouse";
import type { PadWords } from "../aids/path";
import { STATE_COLOURS } from "../aids/box";
import type { TargetState } from "../net/messages";

export interface PadScene {
  bounds: PadBounds;
  probe: { x: number; y: number; yaw: number };
  target: { x: number; y: number; yaw: number; state: string; tolDeg: number } | null;
  footprintMm: number;
  showPath: boolean;
  region: string;
  words: PadWords;
}

type Mapping = {
  k: number;
  sx: (y: number) => number;
  sy: (x: number) => number;
  y: (sx: number) => number;
  x: (sy: number) => number;
};

export class PadView {
  readonly canvas: HTMLCanvasElement;
  private ctx: CanvasRenderingContext2D;
  scene: PadScene | null = null;

  constructor(private host: HTMLElement) {
    this.canvas = document.createElement("canvas");
    this.canvas.className = "pad-canvas";
    this.canvas.dataset.testid = "pad";
    host.append(this.canvas);
    this.ctx = this.canvas.getContext("2d")!;
    new ResizeObserver(() => this.draw()).observe(host);
  }

  private mapping(): Mapping {
    const b = this.scene!.bounds;
    const w = this.host.clientWidth;
    const h = this.host.clientHeight;
    const m = 22;
    const spanY = b.y_max - b.y_min; // across the screen
    const spanX = b.x_max - b.x_min; // up the screen
    const k = Math.max(0.1, Math.min((w - 2 * m) / spanY, (h - 2 * m) / spanX));
    const ox = (w - k * spanY) / 2;
    const oy = (h - k * spanX) / 2;
    return {
      k,
      sx: (y) => ox + (y - b.y_min) * k,
      sy: (x) => oy + (b.x_max - x) * k,
      y: (sx) => b.y_min + (sx - ox) / k,
      x: (sy) => b.x_max - (sy - oy) / k,
    };
  }

  /** The edge labels' colour: the page's muted text colour (--muted), opaque, so small text
   *  keeps WCAG AA contrast (4.5:1) on the panel. */
  labelColour(): string {
    return getComputedStyle(this.host).getPropertyValue("--muted").trim() || "#8a97a8";
  }

  /** A point on the canvas (client px) as pad coordinates (x_mm, y_mm). */
  toPad(clientX: number, clientY: number): [number, number] | null {
    if (!this.scene) return null;
    const r = this.canvas.getBoundingClientRect();
    const m = this.mapping();
    return [m.x(clientY - r.top), m.y(clientX - r.left)];
  }

  /** Pad coordinates (mm) -> a client point on the canvas (used by the browser tests). */
  toClient(x: number, y: number): [number, number] | null {
    if (!this.scene) return null;
    const r = this.canvas.getBoundingClientRect();
    const m = this.mapping();
    return [r.left + m.sx(y), r.top + m.sy(x)];
  }

  draw(): void {
    const dpr = window.devicePixelRatio || 1;
    const w = this.host.clientWidth;
    const h = this.host.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    const c = this.ctx;
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.clearRect(0, 0, w, h);
    const s = this.scene;
    if (!s) return;
    const m = this.mapping();
    const b = s.bounds;
    const left = m.sx(b.y_min);
    const top = m.sy(b.x_max);
    const pw = (b.y_max - b.y_min) * m.k;
    const ph = (b.x_max - b.x_min) * m.k;
    c.fillStyle = "#1b2430";
    c.fillRect(left, top, pw, ph);
    c.strokeStyle = "rgba(255,255,255,0.07)";
    c.lineWidth = 1;
    c.beginPath();
    for (let y = Math.ceil(b.y_min / 10) * 10; y <= b.y_max; y += 10) {
      c.moveTo(m.sx(y), top);
      c.lineTo(m.sx(y), top + ph);
    }
    for (let x = Math.ceil(b.x_min / 10) * 10; x <= b.x_max; x += 10) {
      c.moveTo(left, m.sy(x));
      c.lineTo(left + pw, m.sy(x));
    }
    c.stroke();
    c.strokeStyle = "rgba(255,255,255,0.3)";
    c.strokeRect(left, top, pw, ph);
    c.fillStyle = this.labelColour();
    c.font = "12px system-ui, sans-serif";
    c.textAlign = "center";
    // the pad's edges named as the path names them (anatomical where the case allows)
    const bare = (w: string) =>
      w
        .replace(/^(to the |toward the )/, "")
        .replace(/ side$/, "")
        .replace(/ally$/, "al");
    c.fillText(`↑ ${bare(s.words.plus_x)}`, left + pw / 2, top - 6);
    c.fillText(`${bare(s.words.minus_x)} ↓ · ${s.region} · 10 mm grid`, left + pw / 2, top + ph + 14);
    c.save();
    c.translate(left + pw + 12, top + ph / 2);
    c.rotate(Math.PI / 2);
    c.fillText(bare(s.words.plus_y), 0, 0);
    c.restore();
    c.save();
    c.translate(left - 7, top + ph / 2);
    c.rotate(-Math.PI / 2);
    c.fillText(bare(s.words.minus_y), 0, 0);
    c.restore();
    if (s.target) {
      const col = STATE_COLOURS[s.target.state as TargetState["state"]] ?? "#fff";
      this.footprint(m, s.target.x, s.target.y, s.target.yaw, s.footprintMm, col, true);
      if (s.showPath) this.path(m, s, col);
    }
    this.footprint(m, s.probe.x, s.probe.y, s.probe.yaw, s.footprintMm, "#e8eef7", false);
  }

  /** The transducer's footprint: along y_b (the array), turned by yaw (clockwise from above,
   *  which is a positive canvas rotation since the canvas's y grows downwards). */
  private footprint(m: Mapping, x: number, y: number, yawDeg: number, lengthMm: number, colour: string, ghost: boolean): void {
    const c = this.ctx;
    c.save();
    c.translate(m.sx(y), m.sy(x));
    c.rotate((yawDeg * Math.PI) / 180);
    const L = lengthMm * m.k;
    const W = Math.max(6, 9 * m.k);
    c.lineWidth = 2;
    c.strokeStyle = colour;
    if (ghost) {
      c.setLineDash([5, 4]);
      c.strokeRect(-L / 2, -W / 2, L, W);
      c.setLineDash([]);
    } else {
      c.fillStyle = "rgba(232,238,247,0.9)";
      c.fillRect(-L / 2, -W / 2, L, W);
      // the orientation marker sits on the array's -y end: the screen-left side of the image
      c.fillStyle = "#4a90e2";
      c.beginPath();
      c.arc(-L / 2 + W / 2, 0, W / 3, 0, Math.PI * 2);
      c.fill();
    }
    c.restore();
  }

  private path(m: Mapping, s: PadScene, colour: string): void {
    const t = s.target!;
    const c = this.ctx;
    const x0 = m.sx(s.probe.y);
    const y0 = m.sy(s.probe.x);
    const x1 = m.sx(t.y);
    const y1 = m.sy(t.x);
    if (Math.hypot(x1 - x0, y1 - y0) > 8) {
      c.strokeStyle = colour;
      c.fillStyle = colour;
      c.lineWidth = 2.5;
      c.beginPath();
      c.moveTo(x0, y0);
      c.lineTo(x1, y1);
      c.stroke();
      const a = Math.atan2(y1 - y0, x1 - x0);
      c.beginPath();
      c.moveTo(x1, y1);
      c.lineTo(x1 - 11 * Math.cos(a - 0.4), y1 - 11 * Math.sin(a - 0.4));
      c.lineTo(x1 - 11 * Math.cos(a + 0.4), y1 - 11 * Math.sin(a + 0.4));
      c.closePath();
      c.fill();
    }
    const dyaw = ((((t.yaw - s.probe.yaw + 180) % 360) + 360) % 360) - 180;
    if (Math.abs(dyaw) > t.tolDeg) {
      // a curved arrow around the probe: which way to turn and how far
      const r = 0.5 * s.footprintMm * m.k + 10;
      const a0 = (s.probe.yaw * Math.PI) / 180 - Math.PI / 2;
      const a1 = a0 + (dyaw * Math.PI) / 180;
      c.strokeStyle = colour;
      c.lineWidth = 2;
      c.beginPath();
      c.arc(x0, y0, r, Math.min(a0, a1), Math.max(a0, a1));
      c.stroke();
      const ex = x0 + r * Math.cos(a1);
      const ey = y0 + r * Math.sin(a1);
      const tang = a1 + (dyaw > 0 ? Math.PI / 2 : -Math.PI / 2);
      c.beginPath();
      c.moveTo(ex + 8 * Math.cos(tang), ey + 8 * Math.sin(tang));
      c.lineTo(ex + 6 * Math.cos(tang + 2.3), ey + 6 * Math.sin(tang + 2.3));
      c.lineTo(ex + 6 * Math.cos(tang - 2.3), ey + 6 * Math.sin(tang - 2.3));
      c.closePath();
      c.fillStyle = colour;
      c.fill();
    }
  }
}
