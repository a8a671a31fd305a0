// What the trainee does to the pose (the pad position, the orientation in no-hardware mode),
// sent at most once per animation frame, the newest winning.

import type { Link } from "../net/socket";
import type { AppState } from "../state";

export class PoseOutbox {
  /** the pad position not sent yet (the pad view shows it at once) */
  pad: [number, number] | null = null;
  private orient = false;

  constructor(
    private link: Link,
    private state: AppState,
  ) {
    requestAnimationFrame(this.flush);
  }

  setPad(x: number, y: number): void {
    this.pad = [x, y];
  }

  /** Turns the manual orientation by these steps (deg), within ±60° of tilt and rock. */
  nudge(droll: number, dpitch: number, dyaw: number): void {
    const m = this.state.manual;
    m.roll = Math.max(-60, Math.min(60, m.roll + droll));
    m.pitch = Math.max(-60, Math.min(60, m.pitch + dpitch));
    m.yaw = ((((m.yaw + dyaw + 180) % 360) + 360) % 360) - 180;
    this.orient = true;
  }

  /** The probe upright again, not turned. */
  upright(): void {
    this.state.manual = { roll: 0, pitch: 0, yaw: 0 };
    this.orient = true;
  }

  /** Sends what is pending now, not at the next animation frame (an exercise's start pose
   * must reach the server before the exercise_start that judges from it). */
  sendNow(): void {
    this.send();
  }

  private flush = (): void => {
    this.send();
    requestAnimationFrame(this.flush);
  };

  private send(): void {
    if (this.pad) {
      this.link.send({ type: "pad", x_mm: this.pad[0], y_mm: this.pad[1] });
      this.pad = null;
    }
    if (this.orient && this.state.status?.source.manual_orientation) {
      const m = this.state.manual;
      this.link.send({ type: "orient", roll_deg: m.roll, pitch_deg: m.pitch, yaw_deg: m.yaw });
    }
    this.orient = false;
  }
}
