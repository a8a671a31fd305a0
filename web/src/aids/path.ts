// The path to the target, in words a trainee can follow: how far to slide and which way,
// how to tilt, rock and turn. The remaining motion is the target minus the pose (the
// server's `target.delta`); each step is shown only while it exceeds its tolerance.

import type { TargetState } from "../net/messages";

export interface PadWords {
  /** what +x and +y on the pad mean on this body region (from the case manifest) */
  plus_x: string;
  minus_x: string;
  plus_y: string;
  minus_y: string;
}

// Pad frame P (docs/case-format.md): x forward (away from the trainee), y to the right.
export const DEFAULT_WORDS: PadWords = {
  plus_x: "forward",
  minus_x: "back",
  plus_y: "to the right",
  minus_y: "to the left",
};

export interface Step {
  kind: "slide" | "tilt" | "rock" | "turn" | "done";
  text: string;
}

export function wrapDeg(a: number): number {
  return ((((a + 180) % 360) + 360) % 360) - 180;
}

/** The words for a direction on the pad, given as an angle from the pad's +x (forward)
 *  toward +y (right), clockwise seen from above: one axis word, or two when the direction
 *  lies between the axes (more than 22.5° off each). */
export function directionWords(angleDeg: number, words: PadWords = DEFAULT_WORDS): string {
  const a = (angleDeg * Math.PI) / 180;
  const fx = Math.cos(a);
  const fy = Math.sin(a);
  const parts: string[] = [];
  const off = Math.sin(Math.PI / 8);
  if (Math.abs(fx) > off) parts.push(fx > 0 ? words.plus_x : words.minus_x);
  if (Math.abs(fy) > off) parts.push(fy > 0 ? words.plus_y : words.minus_y);
  return parts.join(" and ");
}

/** The steps still to do. `yawDeg` is the probe's heading on the pad at the target (the
 *  pose's yaw plus the yaw still to turn): it says where the probe's front points, so the
 *  tilt is named in the pad's (anatomical) directions rather than the probe's. */
export function pathSteps(t: TargetState, words: PadWords = DEFAULT_WORDS, yawDeg = 0): Step[] {
  const steps: Step[] = [];
  const d = t.delta;
  const tolMm = t.tolerance.position_mm;
  const tolDeg = t.tolerance.angle_deg;
  const dist = Math.hypot(d.x_mm, d.y_mm);
  if (dist > tolMm) {
    const parts: string[] = [];
    if (Math.abs(d.x_mm) > tolMm / 2) parts.push(`${Math.abs(d.x_mm).toFixed(0)} mm ${d.x_mm > 0 ? words.plus_x : words.minus_x}`);
    if (Math.abs(d.y_mm) > tolMm / 2) parts.push(`${Math.abs(d.y_mm).toFixed(0)} mm ${d.y_mm > 0 ? words.plus_y : words.minus_y}`);
    steps.push({ kind: "slide", text: `Slide ${parts.join(" and ")}` });
  }
  const yaw = wrapDeg(d.yaw_deg);
  if (Math.abs(yaw) > tolDeg) {
    steps.push({ kind: "turn", text: `Turn ${Math.abs(yaw).toFixed(0)}° ${yaw > 0 ? "clockwise" : "anticlockwise"} (seen from above)` });
  }
  // roll turns about x_b (normal to the image): the image rocks within its own plane;
  // +roll presses the array's +y end (away from the marker) into the skin.
  if (Math.abs(d.roll_deg) > tolDeg) {
    steps.push({
      kind: "rock",
      text: `Rock ${Math.abs(d.roll_deg).toFixed(0)}° heel–toe: press the ${d.roll_deg > 0 ? "end away from the marker" : "marker end"} in`,
    });
  }
  // pitch turns about y_b (the array): the beam fans out of the image plane; +pitch aims
  // the beam toward the probe's front x_b, which points along yaw on the pad.
  if (Math.abs(d.pitch_deg) > tolDeg) {
    const toward = directionWords(d.pitch_deg > 0 ? yawDeg : yawDeg + 180, words);
    steps.push({ kind: "tilt", text: `Tilt ${Math.abs(d.pitch_deg).toFixed(0)}°: fan the beam ${toward}` });
  }
  if (!steps.length) steps.push({ kind: "done", text: "On target: hold the probe still and read the image." });
  return steps;
}

/** The words for the pad's directions that the case gives (case.json pad.axis_words, e.g.
 *  "proximally" for +x on a limb), or null when it gives none (an imported recording):
 *  then the generic DEFAULT_WORDS. */
export function anatomicalWords(axisWords: PadWords | null | undefined): PadWords | null {
  if (!axisWords) return null;
  const { plus_x, minus_x, plus_y, minus_y } = axisWords;
  return plus_x && minus_x && plus_y && minus_y ? { plus_x, minus_x, plus_y, minus_y } : null;
}
