// The help overlay: the key table (from input/keymap.ts) with the words for the arrows and
// the tilt keys in this case's directions.

import { directionWords, type PadWords } from "../aids/path";
import { helpRows } from "../input/keymap";
import { byId, h } from "./dom";

export class HelpPanel {
  private dialog = byId<HTMLDialogElement>("help-dialog");

  /** `words`: the case's pad words; `yaw`: the probe's heading now (deg). */
  constructor(
    private words: () => PadWords,
    private yaw: () => number,
  ) {
    document.querySelector("[data-testid=help-keys]")!.replaceChildren(h("tbody", null, ...helpRows()));
    byId("btn-help").onclick = () => this.open();
  }

  open(): void {
    const w = this.words();
    const yaw = this.yaw();
    byId("help-slide").textContent = `here ${w.plus_x}, ${w.minus_x}, ${w.minus_y}, ${w.plus_y}`;
    byId("help-tilt").textContent = `as the probe points now: W ${directionWords(yaw, w)}, S ${directionWords(yaw + 180, w)}`;
    if (!this.dialog.open) this.dialog.showModal();
  }
}
