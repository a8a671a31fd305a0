// The frame being looked at: its image, every structure's outline on it (keyframe or
// blended), drawing a new outline point by point and dragging the points of the selected
// structure's outline. Pixel coordinates are the frame's own [col, row] (row 0 at the skin).

import type { AuthorContour } from "../net/messages";
import { framePixels, frameContours } from "./api";

const CLOSE_PX = 10; // a click this near (screen px) the first point closes the outline
const GRAB_PX = 9; // a press this near a point drags it

export interface Outline {
  name: string;
  colour: string;
  contour: AuthorContour;
}

export class FramePanel {
  readonly canvas = document.createElement("canvas");
  private ctx = this.canvas.getContext("2d")!;
  private image: HTMLCanvasElement = document.createElement("canvas");
  frame = 0;
  width = 0;
  height = 0;
  outlines: Outline[] = [];
  selected: string | null = null;
  drawing: number[][] | null = null;
  private drag: { line: number; point: number; lines: number[][][] } | null = null;
  private loadSeq = 0;

  /** onOutline(structure, polylines): a drawn or edited outline to keep as a keyframe */
  constructor(
    host: HTMLElement,
    private onOutline: (structure: string, polylines: number[][][]) => void,
    private colourOf: (name: string) => string,
  ) {
    this.canvas.dataset.testid = "frame-canvas";
    host.append(this.canvas);
    this.canvas.addEventListener("pointerdown", (e) => this.down(e));
    this.canvas.addEventListener("pointermove", (e) => this.move(e));
    this.canvas.addEventListener("pointerup", () => this.up());
  }

  /** Shows frame n (pixels and outlines fetched from the server). */
  async show(n: number, width: number, height: number): Promise<void> {
    const seq = ++this.loadSeq;
    const [px, cs] = await Promise.all([framePixels(n), frameContours(n)]);
    if (seq !== this.loadSeq) return; // a newer frame was asked for meanwhile
    this.frame = n;
    if (width !== this.width || height !== this.height) {
      this.width = this.canvas.width = this.image.width = width;
      this.height = this.canvas.height = this.image.height = height;
    }
    this.paint(px);
    this.outlines = Object.entries(cs.contours).map(([name, contour]) => ({ name, colour: this.colourOf(name), contour }));
    this.draw();
  }

  /** Shows an image that is not a frame (the volume resliced at the probe): no outlines,
   *  nothing to draw on. */
  showImage(px: Uint8Array, width: number, height: number): void {
    this.loadSeq++;
    this.width = this.canvas.width = this.image.width = width;
    this.height = this.canvas.height = this.image.height = height;
    this.paint(px);
    this.outlines = [];
    this.drawing = null;
    this.draw();
  }

  private paint(px: Uint8Array): void {
    const img = this.image.getContext("2d")!.createImageData(this.width, this.height);
    for (let i = 0; i < px.length; i++) {
      img.data[4 * i] = img.data[4 * i + 1] = img.data[4 * i + 2] = px[i];
      img.data[4 * i + 3] = 255;
    }
    this.image.getContext("2d")!.putImageData(img, 0, 0);
  }

  /** The outlines again (after an edit), on the same frame. */
  async refresh(): Promise<void> {
    if (this.width) await this.show(this.frame, this.width, this.height);
  }

  startDrawing(): void {
    this.drawing = [];
    this.draw();
  }

  cancelDrawing(): void {
    this.drawing = null;
    this.draw();
  }

  /** Hands the outline being drawn over: closed (at least three points, the first repeated
   *  at the end), or left open as a line (at least two points: a bone surface, a fascia). */
  finishDrawing(closed = true): void {
    const pts = this.drawing;
    this.drawing = null;
    if (pts && this.selected) {
      if (closed && pts.length >= 3) this.onOutline(this.selected, [[...pts, pts[0]]]);
      else if (!closed && pts.length >= 2) this.onOutline(this.selected, [pts]);
    }
    this.draw();
  }

  outlineOf(name: string | null): Outline | undefined {
    return this.outlines.find((o) => o.name === name);
  }

  private toPixel(e: PointerEvent): [number, number] {
    const r = this.canvas.getBoundingClientRect();
    const s = Math.min(r.width / this.width, r.height / this.height);
    const ox = (r.width - this.width * s) / 2;
    const oy = (r.height - this.height * s) / 2;
    const col = (e.clientX - r.left - ox) / s;
    const row = (e.clientY - r.top - oy) / s;
    return [Math.max(0, Math.min(this.width - 1, col)), Math.max(0, Math.min(this.height - 1, row))];
  }

  /** Screen px per frame px. */
  private scale(): number {
    const r = this.canvas.getBoundingClientRect();
    return Math.min(r.width / this.width, r.height / this.height) || 1;
  }

  private down(e: PointerEvent): void {
    if (!this.width) return;
    const [c, r] = this.toPixel(e);
    const near = (p: number[]) => Math.hypot(p[0] - c, p[1] - r) * this.scale();
    if (this.drawing) {
      if (this.drawing.length >= 3 && near(this.drawing[0]) < CLOSE_PX) this.finishDrawing();
      else {
        this.drawing.push([Math.round(c * 10) / 10, Math.round(r * 10) / 10]);
        this.draw();
      }
      return;
    }
    const o = this.outlineOf(this.selected);
    if (!o) return;
    const lines = o.contour.polylines.map((l) => l.map((p) => [...p]));
    for (let li = 0; li < lines.length; li++)
      for (let pi = 0; pi < lines[li].length; pi++)
        if (near(lines[li][pi]) < GRAB_PX) {
          this.drag = { line: li, point: pi, lines };
          this.canvas.setPointerCapture(e.pointerId);
          return;
        }
  }

  private move(e: PointerEvent): void {
    if (!this.drag) return;
    const [c, r] = this.toPixel(e);
    const { lines, line, point } = this.drag;
    const l = lines[line];
    const closed = l.length > 2 && l[0][0] === l[l.length - 1][0] && l[0][1] === l[l.length - 1][1];
    l[point] = [c, r];
    if (closed && point === 0) l[l.length - 1] = [c, r];
    if (closed && point === l.length - 1) l[0] = [c, r];
    const o = this.outlineOf(this.selected);
    if (o) o.contour = { polylines: lines, keyframe: true };
    this.draw();
  }

  private up(): void {
    if (!this.drag || !this.selected) return;
    const lines = this.drag.lines.map((l) => l.map((p) => [Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10]));
    this.drag = null;
    this.onOutline(this.selected, lines);
  }

  draw(): void {
    const { ctx } = this;
    ctx.clearRect(0, 0, this.width, this.height);
    ctx.drawImage(this.image, 0, 0);
    const lw = Math.max(1.5, 2 / this.scale());
    for (const o of this.outlines) {
      const sel = o.name === this.selected;
      ctx.strokeStyle = o.colour;
      ctx.lineWidth = sel ? lw * 1.6 : lw;
      ctx.setLineDash(o.contour.keyframe ? [] : [6 * lw, 4 * lw]); // dashed: blended
      for (const line of o.contour.polylines) {
        ctx.beginPath();
        line.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
        ctx.stroke();
        // a blended outline has many points (resampled): smaller handles keep the image readable
        const hs = o.contour.keyframe ? 2.5 * lw : lw;
        if (sel)
          for (const p of line) {
            ctx.fillStyle = o.colour;
            ctx.fillRect(p[0] - hs, p[1] - hs, 2 * hs, 2 * hs);
          }
      }
    }
    ctx.setLineDash([]);
    if (this.drawing) {
      ctx.strokeStyle = this.selected ? this.colourOf(this.selected) : "#fff";
      ctx.lineWidth = lw * 1.6;
      ctx.beginPath();
      this.drawing.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
      ctx.stroke();
      ctx.fillStyle = "#fff";
      for (const p of this.drawing) ctx.fillRect(p[0] - 3 * lw, p[1] - 3 * lw, 6 * lw, 6 * lw);
    }
  }
}
