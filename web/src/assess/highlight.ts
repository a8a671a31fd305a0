// Name the structure (docs/assessment.md §5): the one structure to name is outlined on the
// image, without its name, whatever the contour aid shows.

import type { Contour } from "../net/messages";
import type { Rect } from "../aids/contours";

export function drawHighlight(c: CanvasRenderingContext2D, contour: Contour, r: Rect, sx: number, sy: number): void {
  c.save();
  c.lineWidth = 3;
  c.strokeStyle = "#ffe14d";
  c.shadowColor = "rgba(0,0,0,0.9)";
  c.shadowBlur = 4;
  for (const path of contour.polylines) {
    if (path.length < 2) continue;
    c.beginPath();
    path.forEach(([x, y], i) => (i === 0 ? c.moveTo(r.x + x * sx, r.y + y * sy) : c.lineTo(r.x + x * sx, r.y + y * sy)));
    c.stroke();
  }
  c.restore();
}
