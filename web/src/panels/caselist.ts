// The case browser (a dialog of the library's cases; the unusable ones greyed with the
// loader's message) and the top bar's button that names the case in use and opens it.

import type { CaseSummary } from "../net/messages";
import { byId, h } from "./dom";

export class CaseListPanel {
  private dialog = byId<HTMLDialogElement>("case-dialog");
  private list = byId("case-list");
  private noteEl = byId("case-note");
  private title = byId("case-title");
  private region = byId("case-region");
  private cases: CaseSummary[] = [];

  /** `current` tells the case in use (marked in the list). */
  constructor(
    private onPick: (id: string) => void,
    private current: () => string | null,
  ) {
    byId("btn-cases").onclick = () => this.open();
  }

  get isOpen(): boolean {
    return this.dialog.open;
  }

  /** The cases to offer. */
  render(cases: CaseSummary[]): void {
    this.cases = cases;
    this.list.replaceChildren(...cases.map((c) => this.card(c)));
  }

  private card(c: CaseSummary): HTMLButtonElement {
    const b = h("button", "case-card");
    b.dataset.caseId = c.id;
    if (c.error) {
      // a case the loader refused: shown with its message, greyed, not selectable
      b.className = "case-card unusable";
      b.disabled = true;
      b.title = `This case cannot be loaded: ${c.error}`;
      const e = h("span", "e", c.error);
      e.dataset.testid = "case-error";
      b.append(h("span", "t", c.title), h("span", "r", "cannot be loaded"), e);
      return b;
    }
    if (c.id === this.current()) b.className = "case-card current";
    const where = `${c.body_region}${c.side !== "none" ? " · " + c.side : ""} · ${c.targets} target${c.targets === 1 ? "" : "s"}`;
    b.append(h("span", "t", c.title), h("span", "r", where), h("span", "d", c.description));
    b.onclick = () => this.onPick(c.id);
    return b;
  }

  /** Opens the browser, the case in use marked. */
  open(): void {
    this.render(this.cases);
    if (!this.dialog.open) this.dialog.showModal();
  }

  close(): void {
    this.dialog.close();
  }

  /** The top bar's button: the case in use, or null for none ("Choose a case…"). */
  showCase(c: { title: string; body_region: string; side: string } | null): void {
    this.title.textContent = c ? c.title : "Choose a case…";
    this.region.textContent = c ? `${c.body_region}${c.side !== "none" ? ", " + c.side : ""}` : "";
  }

  /** A word above the list (why the case in use went away); "" clears it. */
  set note(text: string) {
    this.noteEl.textContent = text;
  }

  get note(): string {
    return this.noteEl.textContent ?? "";
  }
}
