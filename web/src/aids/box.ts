// The target box on the image (the original platform's aid): it frames the target's
// required structures (or the whole image while they are out of view) in the state's
// colour — green at the target, yellow close, red far. The state and the thresholds are
// the server's (husp.cases.engine.check_target: within the case's tolerance_mm and
// tolerance_deg with the structures in view = at; within 3x both = close; else far).

import type { TargetState } from "../net/messages";
import type { Rect } from "./contours";

/** The one place a target state gets its colour (box, pad footprint, 3D outline). */
export const STATE_COLOURS: Record<TargetState["state"], string> = {
  at: "#35d07f",
  close: "#f5c542",
  far: "#ff5a5a",
};

export function drawTargetBox(c: CanvasRenderingContext2D, t: TargetState, r: Rect, sx: number, sy: number): void {
  const colour = STATE_COLOURS[t.state] ?? "#fff";
  c.strokeStyle = colour;
  c.lineWidth = 3;
  if (t.box) {
    // the structure's box, kept inside the image
    const x0 = Math.max(r.x + 1.5, r.x + t.box[0] * sx);
    const y0 = Math.max(r.y + 1.5, r.y + t.box[1] * sy);
    const x1 = Math.min(r.x + r.w - 1.5, r.x + t.box[2] * sx);
    const y1 = Math.min(r.y + r.h - 1.5, r.y + t.box[3] * sy);
    c.strokeRect(x0, y0, x1 - x0, y1 - y0);
  } else {
    c.strokeRect(r.x + 1.5, r.y + 1.5, r.w - 3, r.h - 3);
  }
}
