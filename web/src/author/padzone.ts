// The pad as the studio shows it: the recorded sweep (where the frames were taken), each
// target's zone — green within its tolerance, yellow within three times it (the engine's
// "close"), red beyond —, and the live probe. A click puts the probe there.
// Pad frame P: x forward = up the screen, y right = screen right (as the trainee's pad).

import { STATE_COLOURS } from "../aids/box";
import type { AuthorTarget, Pose } from "../net/messages";

export interface ZoneScene {
  x_range_mm: [number, number];
  y_range_mm: [number, number];
  sweep: number[][];
  targets: AuthorTarget[];
  selectedTarget: number;
  probeWidthMm: number;
}

export class PadZone {
  readonly canvas = document.createElement("canvas");
  private ctx = this.canvas.getContext("2d")!;
  scene: ZoneScene | null = null;
  probe: Pose | null = null;

  constructor(
    private host: HTMLElement,
    onPlace: (x_mm: number, y_mm: number) => void,
  ) {
    this.canvas.dataset.testid = "zone-pad";
    host.append(this.canvas);
    new ResizeObserver(() => this.draw()).observe(host);
    this.canvas.addEventListener("pointerdown", (e) => {
      const m = this.mapping();
      if (!m) return;
      const r = this.canvas.getBoundingClientRect();
      onPlace(m.x(e.clientY - r.top), m.y(e.clientX - r.left));
    });
  }

  /** Screen position of pad point (x_mm, y_mm), for the browser tests. */
  screenOf(x: number, y: number): [number, number] | null {
    const m = this.mapping();
    if (!m) return null;
    const r = this.canvas.getBoundingClientRect();
    return [r.left + m.sx(y), r.top + m.sy(x)];
  }

  private mapping() {
    const s = this.scene;
    if (!s) return null;
    const w = this.host.clientWidth;
    const h = this.host.clientHeight;
    const [x0, x1] = s.x_range_mm;
    const [y0, y1] = s.y_range_mm;
    const m = 16;
    const k = Math.max(0.05, Math.min((w - 2 * m) / (y1 - y0), (h - 2 * m) / (x1 - x0)));
    const ox = (w - k * (y1 - y0)) / 2;
    const oy = (h - k * (x1 - x0)) / 2;
    return {
      k,
      sx: (y: number) => ox + (y - y0) * k,
      sy: (x: number) => oy + (x1 - x) * k,
      y: (sx: number) => y0 + (sx - ox) / k,
      x: (sy: number) => x1 - (sy - oy) / k,
    };
  }

  draw(): void {
    const dpr = devicePixelRatio || 1;
    const w = this.host.clientWidth;
    const h = this.host.clientHeight;
    this.canvas.width = Math.round(w * dpr);
    this.canvas.height = Math.round(h * dpr);
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    const c = this.ctx;
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.clearRect(0, 0, w, h);
    const m = this.mapping();
    const s = this.scene;
    if (!m || !s) return;
    const [x0, x1] = s.x_range_mm;
    const [y0, y1] = s.y_range_mm;
    // the pad, red (far) everywhere a target's zone does not reach
    c.fillStyle = s.targets.length ? "rgba(255, 90, 90, 0.16)" : "#1a212c";
    c.fillRect(m.sx(y0), m.sy(x1), (y1 - y0) * m.k, (x1 - x0) * m.k);
    c.strokeStyle = "#3a4860";
    c.strokeRect(m.sx(y0), m.sy(x1), (y1 - y0) * m.k, (x1 - x0) * m.k);
    // the sweep: where each frame was recorded
    c.fillStyle = "#8a97a8";
    for (const [x, y] of s.sweep) c.fillRect(m.sx(y) - 1.5, m.sy(x) - 1.5, 3, 3);
    s.targets.forEach((t, i) => {
      const tol = t.tolerance_mm ?? 0;
      if (!(tol > 0)) return;
      const cx = m.sx(t.pose.y_mm);
      const cy = m.sy(t.pose.x_mm);
      c.fillStyle = "rgba(245, 197, 66, 0.35)";
      c.beginPath();
      c.arc(cx, cy, 3 * tol * m.k, 0, 2 * Math.PI);
      c.fill();
      c.fillStyle = "rgba(53, 208, 127, 0.6)";
      c.beginPath();
      c.arc(cx, cy, tol * m.k, 0, 2 * Math.PI);
      c.fill();
      this.footprint(m, t.pose.x_mm, t.pose.y_mm, t.pose.yaw_deg, i === s.selectedTarget ? "#ffffff" : STATE_COLOURS.at);
      c.fillStyle = "#dfe6ee";
      c.font = "12px system-ui, sans-serif";
      c.fillText(t.title, cx + tol * m.k + 4, cy + 4);
    });
    if (this.probe) this.footprint(m, this.probe.x_mm, this.probe.y_mm, this.probe.yaw_deg, "#4a90e2", 3);
  }

  private footprint(m: NonNullable<ReturnType<PadZone["mapping"]>>, x: number, y: number, yawDeg: number, colour: string, width = 2): void {
    // the array lies along the probe's y axis, turned by yaw on the pad
    const half = (this.scene!.probeWidthMm / 2) * m.k;
    const a = (yawDeg * Math.PI) / 180;
    const dx = Math.cos(a) * half; // screen x along pad +y
    const dy = -Math.sin(a) * half; // pad +x is up the screen
    const cx = m.sx(y);
    const cy = m.sy(x);
    const c = this.ctx;
    c.strokeStyle = colour;
    c.lineWidth = width;
    c.beginPath();
    c.moveTo(cx - dx, cy + dy);
    c.lineTo(cx + dx, cy - dy);
    c.stroke();
    c.beginPath();
    c.arc(cx - dx, cy + dy, 3, 0, 2 * Math.PI); // the marker end (−y)
    c.fillStyle = colour;
    c.fill();
  }
}
