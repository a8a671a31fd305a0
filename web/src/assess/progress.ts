// The progress page (docs/assessment.md §8): for one trainee, per case, exercise and mode,
// the learning curve of each metric over her attempts (passed green, failed red) and where
// she stands against the standard — mastered once passed twice in a row.

import type { AttemptSummary } from "../net/messages";
import { h } from "../panels/dom";

const MASTERY_RUN = 2;
const CURVES: Record<AttemptSummary["exercise"], [string, string][]> = {
  find_view: [
    ["score", ""],
    ["duration_s", "s"],
    ["path_length_mm", "mm"],
    ["dimensionless_jerk", ""],
  ],
  identify: [
    ["score", ""],
    ["response_time_s", "s"],
  ],
};
const SVG = "http://www.w3.org/2000/svg";

export class ProgressView {
  private dialog: HTMLDialogElement;
  private body = h("div", "progress-body");

  constructor() {
    this.dialog = h(
      "dialog",
      "dialog progress-dialog",
      h("h2", null, "Progress"),
      this.body,
      h("form", null, h("button", "ghost", "Close")),
    );
    (this.dialog.querySelector("form") as HTMLFormElement).method = "dialog";
    this.dialog.dataset.testid = "progress";
    document.body.append(this.dialog);
  }

  async open(trainee: string): Promise<void> {
    this.body.replaceChildren(h("p", "muted", "Loading…"));
    this.dialog.showModal();
    const res = await fetch(`/api/attempts?trainee=${encodeURIComponent(trainee)}`);
    if (!res.ok) {
      this.body.replaceChildren(h("p", "error", `History unavailable: ${await res.text()}`));
      return;
    }
    const { attempts } = (await res.json()) as { attempts: AttemptSummary[] };
    this.render(trainee, attempts);
  }

  private render(trainee: string, attempts: AttemptSummary[]): void {
    if (!attempts.length) {
      this.body.replaceChildren(h("p", "muted", `${trainee} has no attempts yet.`));
      return;
    }
    const groups = new Map<string, AttemptSummary[]>();
    for (const a of attempts) {
      const key = `${a.case} · ${a.exercise === "find_view" ? "find the view" : "identify"} (${a.mode})`;
      groups.set(key, [...(groups.get(key) ?? []), a]);
    }
    const parts: HTMLElement[] = [
      h("p", "muted", `${trainee}: ${attempts.length} attempts. Mastered = passed ${MASTERY_RUN} times in a row.`),
    ];
    for (const [key, list] of groups) {
      const passed = list.filter((a) => a.passed).length;
      const mastered = list.length >= MASTERY_RUN && list.slice(-MASTERY_RUN).every((a) => a.passed);
      const stand = h("span", mastered ? "progress-mastered" : "progress-open", mastered ? "mastered" : "not yet mastered");
      const section = h("section", "progress-group", h("h3", null, key), h("p", null, `${passed} of ${list.length} passed · `, stand));
      section.dataset.group = key;
      const row = h("div", "progress-curves");
      for (const [metric, unit] of CURVES[list[0].exercise]) row.append(curve(list, metric, unit));
      section.append(row);
      parts.push(section);
    }
    this.body.replaceChildren(...parts);
  }
}

/** One metric over the attempts, as a small SVG line chart with its range. */
function curve(list: AttemptSummary[], metric: string, unit: string): HTMLElement {
  const W = 180; // four side by side in the dialog
  const H = 90;
  const P = 12;
  const vals = list.map((a) => (metric === "score" ? a.score : a.metrics[metric]) ?? null);
  const known = vals.filter((v): v is number => v !== null);
  const lo = Math.min(...known);
  const hi = Math.max(...known);
  const x = (i: number) => P + (list.length > 1 ? (i * (W - 2 * P)) / (list.length - 1) : (W - 2 * P) / 2);
  const y = (v: number) => H - P - (hi > lo ? ((v - lo) * (H - 2 * P)) / (hi - lo) : (H - 2 * P) / 2);
  const svg = document.createElementNS(SVG, "svg");
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("width", String(W));
  svg.setAttribute("height", String(H));
  svg.dataset.metric = metric;
  const pts = vals.map((v, i) => (v === null ? null : `${x(i)},${y(v)}`)).filter(Boolean);
  const line = document.createElementNS(SVG, "polyline");
  line.setAttribute("points", pts.join(" "));
  line.setAttribute("fill", "none");
  line.setAttribute("stroke", "#8a97a8");
  svg.append(line);
  vals.forEach((v, i) => {
    if (v === null) return;
    const c = document.createElementNS(SVG, "circle");
    c.setAttribute("cx", String(x(i)));
    c.setAttribute("cy", String(y(v)));
    c.setAttribute("r", "4");
    c.setAttribute("fill", list[i].passed ? "#35d07f" : "none");
    c.setAttribute("stroke", list[i].passed ? "#35d07f" : "#ff5a5a");
    svg.append(c);
  });
  const span = lo === hi ? fmt(lo) : `${fmt(lo)}–${fmt(hi)}`;
  const range = known.length ? `${span}${unit ? " " + unit : ""}` : "not measured";
  return h("figure", "progress-curve", svg, h("figcaption", null, `${metric} (${range})`));
}

function fmt(v: number): string {
  return Math.abs(v) >= 1000 ? v.toExponential(1) : v.toFixed(1);
}
