// Above and below the image: the target badge (on target, close, far), the target picker,
// the pose read-out and the path's steps to the target.

import type { CaseTarget, Pose, TargetState } from "../net/messages";
import { pathSteps, wrapDeg, type PadWords } from "../aids/path";
import { byId, h } from "./dom";

const WORD = { at: "On target", close: "Close", far: "Far" };

export class TargetPanel {
  private badge = byId("target-badge");
  private steps = byId("steps");
  private readout = byId("pose-readout");
  private select = byId<HTMLSelectElement>("target-select");
  private stale = false;

  constructor(onPick: (targetId: string) => void) {
    this.select.onchange = () => onPick(this.select.value);
    // after a choice the focus goes back to the page, so the next key is a shortcut again
    this.select.addEventListener("change", () => this.select.blur());
  }

  /** The case's targets in the picker (shown only when there is a choice). */
  setTargets(targets: CaseTarget[]): void {
    const sel = this.select;
    sel.replaceChildren();
    for (const t of targets) sel.add(new Option(t.title, t.id));
    sel.hidden = targets.length < 2;
  }

  /** Shows `id` as the chosen target (a replay picked it). */
  showTarget(id: string): void {
    this.select.value = id;
  }

  /** The badge and, with the path shown, the steps that remain (in the case's words). */
  render(t: TargetState | null, pose: Pose | null, showPath: boolean, words: PadWords): void {
    const { badge, steps } = this;
    if (!t) {
      badge.className = this.stale ? "target-badge stale" : "target-badge";
      badge.textContent = "no target";
      badge.dataset.state = "none";
      steps.replaceChildren();
      return;
    }
    // kept greyed while stale: a frame drawn after the status said so must not clear it
    badge.className = `target-badge ${t.state}${this.stale ? " stale" : ""}`;
    badge.dataset.state = t.state;
    badge.textContent = `${WORD[t.state]} · ${t.distance_mm.toFixed(0)} mm · ${t.angle_deg.toFixed(0)}°`;
    if (showPath) {
      // the heading the probe will have at the target: where its front, hence a tilt, points
      const yaw = wrapDeg((pose?.yaw_deg ?? 0) + t.delta.yaw_deg);
      steps.replaceChildren(...pathSteps(t, words, yaw).map((s) => h("li", s.kind, s.text)));
    } else {
      steps.replaceChildren();
    }
  }

  /** Greyed while no live pose comes (the last image is held). */
  setStale(stale: boolean): void {
    this.stale = stale;
    this.badge.classList.toggle("stale", stale);
  }

  renderPose(p: Pose): void {
    this.readout.textContent = `x ${p.x_mm.toFixed(0)} y ${p.y_mm.toFixed(0)} mm · roll ${p.roll_deg.toFixed(0)}° pitch ${p.pitch_deg.toFixed(0)}° yaw ${p.yaw_deg.toFixed(0)}°`;
  }
}
