// The measurements' geometry, pure: points are image pixels [col, row], spacing_mm the frame's
// pixel size [along a row (lateral), down a column (axial)], so the results are in mm and mm².

export type Px = [number, number];
export type Spacing = [number, number];

/** A point in mm from the image's top-left corner. */
export function toMm(p: Px, s: Spacing): Px {
  return [p[0] * s[0], p[1] * s[1]];
}

/** Caliper: the distance between two points, mm. */
export function distanceMm(a: Px, b: Px, s: Spacing): number {
  const [ax, ay] = toMm(a, s);
  const [bx, by] = toMm(b, s);
  return Math.hypot(bx - ax, by - ay);
}

/** An ellipse given as a first axis (its two ends, centre halfway) and a point through which
 *  the second axis passes: its semi-axes in mm (the second one perpendicular to the first). */
export function ellipseAxesMm(end1: Px, end2: Px, side: Px, s: Spacing): { a: number; b: number } {
  const p = toMm(end1, s);
  const q = toMm(end2, s);
  const r = toMm(side, s);
  const a = Math.hypot(q[0] - p[0], q[1] - p[1]) / 2;
  if (a === 0) return { a: 0, b: 0 };
  const cx = (p[0] + q[0]) / 2;
  const cy = (p[1] + q[1]) / 2;
  // distance of `side` from the first axis' line: |cross(axis unit, r − c)|
  const ux = (q[0] - p[0]) / (2 * a);
  const uy = (q[1] - p[1]) / (2 * a);
  const b = Math.abs(ux * (r[1] - cy) - uy * (r[0] - cx));
  return { a, b };
}

/** The ellipse's area, π·a·b (mm² for semi-axes in mm). */
export function ellipseArea(a: number, b: number): number {
  return Math.PI * a * b;
}

/** The ellipse's circumference (Ramanujan's second approximation: within 1e-4 % of the
 *  exact value for any ellipse a scanner draws). */
export function ellipseCircumference(a: number, b: number): number {
  if (a + b === 0) return 0;
  const h = ((a - b) / (a + b)) ** 2;
  return Math.PI * (a + b) * (1 + (3 * h) / (10 + Math.sqrt(4 - 3 * h)));
}

/** A closed polygon's area by the shoelace formula (units² of the points; either winding). */
export function shoelaceArea(points: Px[]): number {
  let twice = 0;
  for (let i = 0, j = points.length - 1; i < points.length; j = i++) {
    twice += points[j][0] * points[i][1] - points[i][0] * points[j][1];
  }
  return Math.abs(twice) / 2;
}

/** Freehand trace: the area of the closed polygon through the points, mm². */
export function polygonAreaMm2(points: Px[], s: Spacing): number {
  return shoelaceArea(points.map((p) => toMm(p, s)));
}

/** The trace's length round the closed polygon, mm. */
export function perimeterMm(points: Px[], s: Spacing): number {
  let len = 0;
  for (let i = 0, j = points.length - 1; i < points.length; j = i++) len += distanceMm(points[j], points[i], s);
  return points.length > 1 ? len : 0;
}

/** The points of an ellipse's outline (for drawing), image pixels. */
export function ellipseOutline(end1: Px, end2: Px, side: Px, s: Spacing, n = 72): Px[] {
  const { a, b } = ellipseAxesMm(end1, end2, side, s);
  const p = toMm(end1, s);
  const q = toMm(end2, s);
  const cx = (p[0] + q[0]) / 2;
  const cy = (p[1] + q[1]) / 2;
  const ux = a ? (q[0] - p[0]) / (2 * a) : 1;
  const uy = a ? (q[1] - p[1]) / (2 * a) : 0;
  const out: Px[] = [];
  for (let i = 0; i < n; i++) {
    const t = (2 * Math.PI * i) / n;
    const x = cx + a * Math.cos(t) * ux - b * Math.sin(t) * uy;
    const y = cy + a * Math.cos(t) * uy + b * Math.sin(t) * ux;
    out.push([x / s[0], y / s[1]]);
  }
  return out;
}
