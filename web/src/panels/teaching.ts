// The teaching panel: its tabs (anatomy, reading the image, common mistakes, structures) over
// the case's texts, and the notes shown there while no case can be used.

import type { CaseInfo } from "../net/messages";
import { markdownNodes } from "../aids/text";
import { byId, h, type Child } from "./dom";

export type Tab = "anatomy" | "reading" | "mistakes" | "structures";

export class TeachingPanel {
  private text = byId("teach-text");
  private tabs = [...document.querySelectorAll<HTMLButtonElement>("#tabs button")];

  constructor(onTab: (tab: Tab) => void) {
    for (const b of this.tabs) {
      b.onclick = () => onTab(b.dataset.tab as Tab);
      b.title = b.textContent ?? ""; // the whole name when a narrow column shortens it
    }
  }

  /** The tab's text for this case; on the anatomy tab, the chosen target first. */
  render(info: CaseInfo, tab: Tab, targetId: string | null): void {
    for (const b of this.tabs) b.classList.toggle("on", b.dataset.tab === tab);
    if (tab === "structures") {
      const items = info.structures.map((s) => {
        const swatch = h("span", "sw");
        swatch.style.background = s.colour;
        return h(
          "li",
          null,
          swatch,
          h("b", null, s.name),
          " ",
          h("span", "muted", s.kind),
          s.description && h("br"),
          s.description && h("span", "muted", s.description),
        );
      });
      this.text.replaceChildren(h("ul", "structs", ...items));
      return;
    }
    const tgt = info.targets.find((t) => t.id === targetId);
    const head =
      tab === "anatomy" && tgt
        ? h("div", "goal", h("b", null, "Find:"), ` ${tgt.title}`, tgt.description && ` — ${tgt.description}`)
        : null;
    this.text.replaceChildren(...(head ? [head] : []), markdownNodes(info.teaching[tab] ?? ""));
  }

  private note(cls: string, ...parts: Child[]): void {
    this.text.replaceChildren(h("p", cls, ...parts));
  }

  /** The case in use went away or can no longer be loaded. */
  caseGone(why: string): void {
    this.note("muted", `${why} Choose another case (`, h("kbd", null, "L"), ").");
  }

  noCase(unusable: number): void {
    if (unusable)
      this.note(
        "muted",
        `No usable case in the library: ${unusable} case${unusable === 1 ? "" : "s"} could not be loaded (the case browser, `,
        h("kbd", null, "L"),
        ", says why).",
      );
    else
      this.note(
        "muted",
        "No cases in the library. Build the bundled ones with ",
        h("code", null, "husp cases build"),
        ", or start with ",
        h("code", null, "husp demo"),
        ".",
      );
  }

  loadFailed(id: string, why: string): void {
    this.note("error", `Case ${id} could not be loaded: ${why}`);
  }
}
