// The pointer on the frozen image: clicks place the caliper's and the ellipse's points, a
// drag draws the freehand trace, a drag from a "+" moves that end, a click with the text tool
// opens a field for a note there (Enter keeps it, Esc drops it). Only while measuring: then
// the overlay takes the pointer (otherwise it lets it through).

import type { Px } from "./geometry";
import type { Marks } from "./marks";
import type { ImageRect } from "./draw";

/** How near (CSS px) a press must be to an end to take hold of it. */
const GRAB_PX = 8;
/** A trace takes a point each time the pointer has moved this far (CSS px). */
const TRACE_STEP_PX = 2;

export interface MeasureSurface {
  overlay: HTMLCanvasElement;
  host: HTMLElement;
  /** where the image is on the host, CSS px */
  imageRect(): ImageRect;
  /** the frozen image's size, px */
  imageSize(): [number, number] | null;
  redraw(): void;
}

export class MeasurePointer {
  private grabbed: { mark: number; point: number } | null = null;
  private tracing = false;
  private lastTrace: [number, number] | null = null;
  private field: HTMLInputElement | null = null;
  private fieldAt: Px = [0, 0];

  constructor(
    private s: MeasureSurface,
    private marks: Marks,
  ) {
    const o = s.overlay;
    o.addEventListener("pointerdown", (e) => this.down(e));
    o.addEventListener("pointermove", (e) => this.move(e));
    o.addEventListener("pointerup", (e) => this.up(e));
    o.addEventListener("pointercancel", () => this.cancelStroke());
  }

  /** Takes the pointer on the image (a tool in hand) or lets it through. */
  setActive(on: boolean): void {
    this.s.host.classList.toggle("measuring", on);
    if (!on) {
      this.cancelStroke();
      this.closeField(false);
    }
  }

  /** Image pixels under the pointer, kept inside the image. */
  private toImage(e: PointerEvent): Px | null {
    const size = this.s.imageSize();
    if (!size) return null;
    const r = this.s.imageRect();
    const box = this.s.overlay.getBoundingClientRect();
    const x = ((e.clientX - box.left - r.x) / r.w) * size[0];
    const y = ((e.clientY - box.top - r.y) / r.h) * size[1];
    return [Math.min(size[0], Math.max(0, x)), Math.min(size[1], Math.max(0, y))];
  }

  private grabTolerance(): number {
    const size = this.s.imageSize();
    return size ? (GRAB_PX * size[0]) / this.s.imageRect().w : GRAB_PX;
  }

  private down(e: PointerEvent): void {
    const p = this.toImage(e);
    if (!p || e.button !== 0) return;
    e.preventDefault();
    this.closeField(true);
    const m = this.marks;
    const h = m.draft.length ? null : m.handleAt(p, this.grabTolerance());
    if (h) {
      this.grabbed = h;
      this.s.overlay.setPointerCapture(e.pointerId);
    } else if (m.tool === "trace") {
      this.tracing = true;
      this.lastTrace = [e.clientX, e.clientY];
      m.draft = [p];
      this.s.overlay.setPointerCapture(e.pointerId);
    } else if (m.tool === "text") {
      this.openField(p);
    } else {
      m.click(p);
    }
    this.s.redraw();
  }

  private move(e: PointerEvent): void {
    const p = this.toImage(e);
    if (!p) return;
    const m = this.marks;
    if (this.grabbed) {
      m.moveHandle(this.grabbed, p);
    } else if (this.tracing) {
      const [lx, ly] = this.lastTrace!;
      if (Math.hypot(e.clientX - lx, e.clientY - ly) < TRACE_STEP_PX) return;
      this.lastTrace = [e.clientX, e.clientY];
      m.traceTo(p);
    } else {
      m.cursor = p;
      if (!m.draft.length) return; // nothing follows the pointer
    }
    this.s.redraw();
  }

  private up(e: PointerEvent): void {
    if (this.tracing) {
      const p = this.toImage(e);
      if (p) this.marks.traceTo(p);
      this.marks.traceEnd();
    }
    this.grabbed = null;
    this.tracing = false;
    this.s.redraw();
  }

  private cancelStroke(): void {
    if (this.tracing) this.marks.draft = [];
    this.grabbed = null;
    this.tracing = false;
  }

  /** A text field over the image at p; the note is kept on Enter or a click elsewhere. */
  private openField(p: Px): void {
    const size = this.s.imageSize()!;
    const r = this.s.imageRect();
    const f = document.createElement("input");
    f.type = "text";
    f.className = "measure-note";
    f.dataset.testid = "measure-note";
    f.placeholder = "note, Enter";
    f.maxLength = 60;
    f.style.left = `${r.x + (p[0] / size[0]) * r.w}px`;
    f.style.top = `${r.y + (p[1] / size[1]) * r.h - 11}px`;
    f.addEventListener("keydown", (e) => {
      if (e.key === "Enter") this.closeField(true);
      else if (e.key === "Escape") this.closeField(false);
      e.stopPropagation();
    });
    this.s.host.append(f);
    this.field = f;
    this.fieldAt = p;
    requestAnimationFrame(() => f.focus());
  }

  private closeField(keep: boolean): void {
    const f = this.field;
    if (!f) return;
    this.field = null;
    if (keep) this.marks.addText(this.fieldAt, f.value);
    f.remove();
    this.s.redraw();
  }
}
