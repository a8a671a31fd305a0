// Draws the marks as a scanner does: dotted lines and outlines, "+" at the ends, each
// measurement's number beside it, the numbered readouts in a list in the top-right corner,
// and the body marker (the case's region and side, the probe's orientation) bottom-left.

import { ellipseOutline, type Px } from "./geometry";
import type { Mark, Marks } from "./marks";

export interface ImageRect {
  x: number;
  y: number;
  w: number;
  h: number;
}

/** Where a mark goes on the screen: image pixels → the overlay's CSS pixels. */
type ToScreen = (p: Px) => Px;

const INK = "rgba(255,236,140,0.95)"; // the scanners' caliper yellow
const INK_DRAFT = "rgba(140,220,255,0.95)";
const SHADOW = "rgba(0,0,0,0.85)";
const CROSS_PX = 5;

export interface BodyMarker {
  /** e.g. "wrist", "knee" */
  region: string;
  side: string;
  /** the probe's turn seen from above, deg (clockwise +) */
  yawDeg: number;
}

export function drawMarks(
  c: CanvasRenderingContext2D,
  r: ImageRect,
  width: number,
  height: number,
  marks: Marks,
  body: BodyMarker | null,
): void {
  const sx = r.w / width;
  const sy = r.h / height;
  const at: ToScreen = (p) => [r.x + p[0] * sx, r.y + p[1] * sy];
  c.save();
  c.beginPath();
  c.rect(r.x, r.y, r.w, r.h);
  c.clip();
  const numbers = marks.numbers();
  marks.marks.forEach((m, i) => drawMark(c, m, at, numbers.get(i), m.kind === "ellipse" ? marks : null, INK));
  drawDraft(c, marks, at);
  c.restore();
  drawList(c, r, marks.readouts());
  if (body) drawBodyMarker(c, r, body);
}

function dotted(c: CanvasRenderingContext2D, pts: Px[], closed: boolean, ink: string): void {
  if (pts.length < 2) return;
  c.beginPath();
  c.moveTo(pts[0][0], pts[0][1]);
  for (const p of pts.slice(1)) c.lineTo(p[0], p[1]);
  if (closed) c.closePath();
  c.lineWidth = 1.5;
  c.setLineDash([2, 4]);
  c.strokeStyle = SHADOW;
  c.lineWidth = 3;
  c.stroke();
  c.strokeStyle = ink;
  c.lineWidth = 1.5;
  c.stroke();
  c.setLineDash([]);
}

function cross(c: CanvasRenderingContext2D, p: Px, ink: string): void {
  c.beginPath();
  c.moveTo(p[0] - CROSS_PX, p[1]);
  c.lineTo(p[0] + CROSS_PX, p[1]);
  c.moveTo(p[0], p[1] - CROSS_PX);
  c.lineTo(p[0], p[1] + CROSS_PX);
  c.strokeStyle = SHADOW;
  c.lineWidth = 3;
  c.stroke();
  c.strokeStyle = ink;
  c.lineWidth = 1.5;
  c.stroke();
}

function label(c: CanvasRenderingContext2D, text: string, p: Px, ink: string, align: CanvasTextAlign = "left"): void {
  c.font = "600 12px system-ui, sans-serif";
  c.textAlign = align;
  c.textBaseline = "middle";
  c.lineWidth = 3;
  c.strokeStyle = SHADOW;
  c.strokeText(text, p[0], p[1]);
  c.fillStyle = ink;
  c.fillText(text, p[0], p[1]);
}

function drawMark(c: CanvasRenderingContext2D, m: Mark, at: ToScreen, n: number | undefined, withSpacing: Marks | null, ink: string): void {
  const tag = n !== undefined ? String(n) : "";
  switch (m.kind) {
    case "caliper": {
      const [a, b] = m.pts.map(at);
      dotted(c, [a, b], false, ink);
      cross(c, a, ink);
      cross(c, b, ink);
      label(c, tag, [b[0] + 8, b[1] - 8], ink);
      break;
    }
    case "ellipse": {
      const s = withSpacing!.spacing;
      dotted(c, ellipseOutline(m.pts[0], m.pts[1], m.pts[2], s).map(at), true, ink);
      const [a, b] = [at(m.pts[0]), at(m.pts[1])];
      cross(c, a, ink);
      cross(c, b, ink);
      cross(c, at(m.pts[2]), ink);
      label(c, tag, [b[0] + 8, b[1] - 8], ink);
      break;
    }
    case "trace": {
      const pts = m.pts.map(at);
      dotted(c, pts, true, ink);
      const top = pts.reduce((best, p) => (p[1] < best[1] ? p : best), pts[0]);
      label(c, tag, [top[0] + 8, top[1] - 8], ink);
      break;
    }
    case "text": {
      const p = at(m.pts[0]);
      label(c, m.text, p, "#ffffff");
      break;
    }
  }
}

/** The mark being placed: its clicks so far and a rubber band to the pointer. */
function drawDraft(c: CanvasRenderingContext2D, marks: Marks, at: ToScreen): void {
  const pts = marks.draft.map(at);
  if (!pts.length) return;
  if (marks.tool === "trace") {
    dotted(c, pts, false, INK_DRAFT);
    return;
  }
  const cur = marks.cursor ? at(marks.cursor) : null;
  if (marks.tool === "ellipse" && marks.draft.length === 2 && marks.cursor) {
    const [p, q] = marks.draft;
    dotted(c, ellipseOutline(p, q, marks.cursor, marks.spacing).map(at), true, INK_DRAFT);
  } else if (cur) {
    dotted(c, [pts[pts.length - 1], cur], false, INK_DRAFT);
  }
  for (const p of pts) cross(c, p, INK_DRAFT);
}

/** The readouts, numbered, in the top-right corner of the image. */
function drawList(c: CanvasRenderingContext2D, r: ImageRect, lines: string[]): void {
  if (!lines.length) return;
  c.font = "600 12px system-ui, sans-serif";
  const w = Math.max(...lines.map((l) => c.measureText(l).width)) + 16;
  const lh = 17;
  const x = r.x + r.w - w - 8;
  const y = r.y + 8;
  c.fillStyle = "rgba(0,0,0,0.6)";
  c.fillRect(x, y, w, lines.length * lh + 8);
  lines.forEach((l, i) => {
    c.textAlign = "left";
    c.textBaseline = "middle";
    c.fillStyle = INK;
    c.fillText(l, x + 8, y + 4 + lh * (i + 0.5));
  });
}

/** The body marker: a box with the region and side, and the probe drawn on it turned as it
 *  was when frozen (its marked end, the image's left, as a dot). */
function drawBodyMarker(c: CanvasRenderingContext2D, r: ImageRect, b: BodyMarker): void {
  const W = 84;
  const H = 58;
  const x = r.x + 8;
  const y = r.y + r.h - H - 8;
  c.fillStyle = "rgba(0,0,0,0.6)";
  c.fillRect(x, y, W, H);
  c.strokeStyle = "rgba(200,215,235,0.8)";
  c.lineWidth = 1;
  c.strokeRect(x + 0.5, y + 0.5, W - 1, H - 1);
  const side = b.side === "left" ? "L " : b.side === "right" ? "R " : "";
  c.font = "600 11px system-ui, sans-serif";
  c.textAlign = "center";
  c.textBaseline = "top";
  c.fillStyle = "#dfe7f2";
  c.fillText(`${side}${b.region}`.toUpperCase(), x + W / 2, y + 5);
  const cx = x + W / 2;
  const cy = y + 37;
  const t = (b.yawDeg * Math.PI) / 180;
  const half = 18;
  const dx = Math.cos(t) * half;
  const dy = Math.sin(t) * half;
  c.strokeStyle = "#7fb8ff";
  c.lineWidth = 5;
  c.lineCap = "round";
  c.beginPath();
  c.moveTo(cx - dx, cy - dy);
  c.lineTo(cx + dx, cy + dy);
  c.stroke();
  c.lineCap = "butt";
  c.fillStyle = "#ffffff";
  c.beginPath();
  c.arc(cx - dx, cy - dy, 3, 0, Math.PI * 2);
  c.fill();
}
