// Measuring on the frozen image: the marks, the pointer on the image and the tool buttons
// together. Freezing keeps the frame (and its spacing_mm); a tool chosen while live freezes
// first; unfreezing clears every mark.

import type { FrameMeta } from "../net/messages";
import { byId } from "../panels/dom";
import { drawMarks, type BodyMarker, type ImageRect } from "./draw";
import { Marks, type Tool } from "./marks";
import { MeasurePointer, type MeasureSurface } from "./pointer";

const TOOLS: Tool[] = ["caliper", "ellipse", "trace", "text"];
/** What to do next with each tool (the line under the buttons). */
const HINTS: Record<Tool | "none", string> = {
  none: "Frozen: choose a tool (M caliper, O ellipse, V trace, N note) · drag a + to move it · F goes live and clears",
  caliper: "Caliper: click one end, then the other",
  ellipse: "Ellipse: click both ends of one axis, then how far the other axis reaches",
  trace: "Trace: press and drag round the structure; releasing closes it",
  text: "Text: click where the note goes, type, Enter",
};

export class MeasureSession {
  readonly marks = new Marks();
  private pointer: MeasurePointer;
  private frozen = false;
  private meta: FrameMeta | null = null;
  private buttons = new Map<Tool, HTMLElement>(TOOLS.map((t) => [t, byId(`btn-${t}`)]));

  /** `freeze`: freezes the image (the page's freeze, so the console shows it). */
  constructor(
    private surface: MeasureSurface,
    private freeze: () => void,
    private body: () => Omit<BodyMarker, "yawDeg"> | null,
  ) {
    this.pointer = new MeasurePointer(surface, this.marks);
    for (const [t, b] of this.buttons) b.onclick = () => this.useTool(t);
    byId("btn-mark-delete").onclick = () => this.deleteOne();
    byId("btn-mark-clear").onclick = () => this.clear();
  }

  /** The image froze (on the frame `meta`) or went live again: live clears the marks. */
  setFrozen(on: boolean, meta: FrameMeta | null): void {
    this.frozen = on;
    this.surface.host.closest(".us-panel")?.classList.toggle("frozen", on);
    this.meta = on ? meta : null;
    if (meta && on) this.marks.spacing = [meta.spacing_mm[0], meta.spacing_mm[1]];
    if (on) byId("measure-hint").textContent = HINTS[this.marks.tool ?? "none"];
    if (!on) {
      this.marks.clear();
      this.useTool(null);
    }
  }

  /** The frame the marks are on (null while live). */
  get frame(): FrameMeta | null {
    return this.meta;
  }

  /** Takes a tool (again: puts it down); a tool taken while live freezes the image. */
  useTool(t: Tool | null): void {
    if (t && !this.frozen) this.freeze();
    if (t && !this.frozen) return; // nothing to freeze yet (no frame)
    const next = t === this.marks.tool ? null : t;
    this.marks.setTool(next);
    for (const [k, b] of this.buttons) b.classList.toggle("on", k === next);
    byId("measure-hint").textContent = HINTS[next ?? "none"];
    this.pointer.setActive(next !== null || this.marks.marks.length > 0);
    this.surface.redraw();
  }

  deleteOne(): void {
    this.marks.deleteOne();
    this.pointer.setActive(this.marks.tool !== null || this.marks.marks.length > 0);
    this.surface.redraw();
  }

  clear(): void {
    this.marks.clear();
    this.pointer.setActive(this.marks.tool !== null);
    this.surface.redraw();
  }

  /** Draws the marks, the list and the body marker over the frozen image. */
  draw(c: CanvasRenderingContext2D, r: ImageRect): void {
    if (!this.frozen || !this.meta) return;
    const b = this.body();
    drawMarks(c, r, this.meta.width, this.meta.height, this.marks, b ? { ...b, yawDeg: this.meta.pose.yaw_deg } : null);
  }
}
