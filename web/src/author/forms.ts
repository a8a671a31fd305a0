// The studio's forms: the case's header and placement, the structures, the targets and the
// teaching texts. Each change goes out as one edit operation (husp/authoring/session.py
// OPS); the loader's message for a field is shown under that field (data-field names the
// manifest's field, as the loader spells it: title, targets[0].tolerance_mm, …).

import { h } from "../panels/dom";
import { markdownNodes } from "../aids/text";
import type { AuthorProblem, AuthorSession, AuthorState } from "../net/messages";

export type Tab = "case" | "structures" | "targets" | "teaching";
export type Op = Record<string, unknown> & { op: string };

export interface FormHooks {
  edit: (op: Op) => void;
  select: (structure: string) => void;
  selected: () => string | null;
  frame: () => number;
  selectTarget: (i: number) => void;
  selectedTarget: () => number;
}

const TEACHING: [keyof AuthorSession["doc"]["teaching"], string][] = [
  ["anatomy", "Anatomy"],
  ["reading", "Reading the image"],
  ["mistakes", "Common mistakes"],
];

function field(label: string, input: HTMLElement, key: string): HTMLElement {
  input.dataset.field = key;
  const l = h("label", "field", h("span", null, label), input);
  return l;
}

function text(value: string, onChange: (v: string) => void, key: string): HTMLInputElement {
  const i = h("input");
  i.type = "text";
  i.value = value ?? "";
  i.dataset.key = key;
  i.addEventListener("change", () => onChange(i.value));
  return i;
}

function number(value: number | undefined, onChange: (v: number | null) => void, key: string, step = "0.5"): HTMLInputElement {
  const i = h("input");
  i.type = "number";
  i.step = step;
  i.value = value === undefined || value === null ? "" : String(value);
  i.dataset.key = key;
  i.addEventListener("change", () => onChange(i.value.trim() === "" ? null : Number(i.value)));
  return i;
}

function select(options: [string, string][], value: string, onChange: (v: string) => void, key: string): HTMLSelectElement {
  const s = h("select");
  for (const [v, label] of options) {
    const o = h("option", null, label);
    o.value = v;
    s.append(o);
  }
  s.value = value;
  s.dataset.key = key;
  s.addEventListener("change", () => onChange(s.value));
  return s;
}

function button(label: string, onClick: () => void, testid?: string, title?: string): HTMLButtonElement {
  const b = h("button", null, label);
  if (testid) b.dataset.testid = testid;
  if (title) b.title = title;
  b.addEventListener("click", onClick);
  return b;
}

/** The input of a field, or of the nearest field holding it (targets[0].required_structures[1]
 *  → targets[0].required_structures). */
function fieldElement(root: HTMLElement, key: string): HTMLElement | null {
  for (let k = key; k;) {
    const el = root.querySelector<HTMLElement>(`[data-field="${CSS.escape(k)}"]`);
    if (el) return el;
    const up = k.replace(/(\[\d+\]|\.[^.[\]]+)$/, "");
    if (up === k) break;
    k = up;
  }
  return null;
}

/** The loader's messages, each under the input of its field (or on top when no input). */
export function showProblems(root: HTMLElement, problems: AuthorProblem[]): void {
  root.querySelectorAll(".problem, .problem-bar").forEach((e) => e.remove());
  for (const p of problems) {
    let key = p.field ?? "";
    const m = p.file.match(/(anatomy|reading|mistakes)\.md$/);
    if (m) key = `teaching.${m[1]}`;
    const el = key ? fieldElement(root, key) : null;
    const note = h("div", el ? "problem" : "problem-bar", el ? p.message : p.text);
    note.dataset.testid = "problem";
    note.setAttribute("role", "alert");
    const holder = el?.closest(".field");
    if (holder) holder.append(note);
    else if (el) el.after(note);
    else root.prepend(note);
  }
}

export function renderTab(tab: Tab, state: AuthorState, hooks: FormHooks): HTMLElement {
  const s = state.session!;
  const body = h("div");
  if (tab === "case") renderCase(body, s, state, hooks);
  if (tab === "structures") renderStructures(body, s, state, hooks);
  if (tab === "targets") renderTargets(body, s, hooks);
  if (tab === "teaching") renderTeaching(body, s, hooks);
  return body;
}

function renderCase(body: HTMLElement, s: AuthorSession, state: AuthorState, hooks: FormHooks): void {
  const d = s.doc;
  const set = (f: string) => (v: string) => hooks.edit({ op: "set", field: f, value: v });
  body.append(
    h("h3", null, "The case"),
    field("Title", text(d.title, set("title"), "title"), "title"),
    field("Short name (id)", text(d.id, set("id"), "id"), "id"),
    field("Description", text(d.description, set("description"), "description"), "description"),
    field("Body region", text(d.body_region, set("body_region"), "body_region"), "body_region"),
    field(
      "Side",
      select(
        state.sides.map((x) => [x, x]),
        d.side,
        set("side"),
        "side",
      ),
      "side",
    ),
    h("h3", null, "Place on the body"),
    h(
      "p",
      "muted small",
      "Say where the recording was taken, and which way its sweep ran: the 3D view and the path then speak in the body's words.",
    ),
  );
  const regions = state.regions;
  const region = select(
    regions.map((r) => [r, r]),
    regions.includes(d.body_region) ? d.body_region : regions[0],
    () => {},
    "place-region",
  );
  const side = select(
    [
      ["left", "left"],
      ["right", "right"],
    ],
    d.side === "right" ? "right" : "left",
    () => {},
    "place-side",
  );
  const sweep = select(
    state.sweeps.map((w) => [w, `the probe moved ${w}ly`]),
    s.placement && state.sweeps.includes(s.placement.sweep) ? s.placement.sweep : state.sweeps[0],
    () => {},
    "place-sweep",
  );
  body.append(
    field("Region", region, "place.region"),
    field("Side", side, "place.side"),
    field("Sweep", sweep, "place.sweep"),
    h(
      "div",
      "row",
      button(
        "Place on body",
        () => hooks.edit({ op: "place_on_body", region: region.value, side: side.value, sweep: sweep.value }),
        "place",
      ),
    ),
    h("h3", null, "Black borders"),
    h("p", "muted small", "Crop the scanner's black borders so that the image starts at the skin."),
    h(
      "div",
      "row",
      button("Crop black borders", () => hooks.edit({ op: "crop" }), "crop"),
    ),
  );
}

function renderStructures(body: HTMLElement, s: AuthorSession, state: AuthorState, hooks: FormHooks): void {
  body.append(
    h("h3", null, "Structures"),
    h(
      "p",
      "muted small",
      "Pick a structure, then draw its outline on the frame. Outlines you draw are keyframes; the frames between two keyframes are filled in.",
    ),
  );
  s.doc.structures.forEach((st, i) => {
    const keys = Object.keys(s.doc.keyframes[st.name] ?? {})
      .map(Number)
      .sort((a, b) => a - b);
    const card = h("div", `card${hooks.selected() === st.name ? " selected" : ""}`);
    card.dataset.testid = "structure-card";
    const name = text(st.name, (v) => hooks.edit({ op: "update_structure", index: i, name: v }), `structures.${i}.name`);
    name.dataset.field = `structures[${i}].name`;
    const kind = select(
      state.kinds.map((k) => [k, k]),
      st.kind,
      (v) => hooks.edit({ op: "update_structure", index: i, kind: v }),
      `structures.${i}.kind`,
    );
    kind.dataset.field = `structures[${i}].kind`;
    const colour = h("input");
    colour.type = "color";
    colour.value = /^#[0-9a-f]{6}$/i.test(st.colour) ? st.colour : "#ffffff";
    colour.dataset.key = `structures.${i}.colour`;
    colour.dataset.field = `structures[${i}].colour`;
    colour.addEventListener("change", () => hooks.edit({ op: "update_structure", index: i, colour: colour.value }));
    card.append(
      h(
        "div",
        "row",
        button(hooks.selected() === st.name ? "◉" : "○", () => hooks.select(st.name), "select-structure", "Draw this structure"),
        name,
        kind,
        colour,
        button("✕", () => hooks.edit({ op: "remove_structure", index: i }), "remove-structure", "Remove the structure"),
      ),
      h("div", "muted small", keys.length ? `keyframes ◆ on frames ${keys.map((k) => k + 1).join(", ")}` : "no outline yet"),
    );
    const about = text(
      st.description ?? "",
      (v) => hooks.edit({ op: "update_structure", index: i, description: v }),
      `structures.${i}.description`,
    );
    about.dataset.field = `structures[${i}].description`;
    about.placeholder = "what it is, in a few words (the trainee reads it)";
    card.append(about);
    body.append(card);
  });
  body.append(
    h(
      "div",
      "row",
      button("+ Structure", () => hooks.edit({ op: "add_structure", kind: "other" }), "add-structure"),
    ),
  );
}

function renderTargets(body: HTMLElement, s: AuthorSession, hooks: FormHooks): void {
  body.append(
    h("h3", null, "Targets"),
    h(
      "p",
      "muted small",
      "A target is a pose the trainee must find: put the probe there (on the pad, or with the real probe) and press “Target at the probe”, or use the frame shown.",
    ),
    h(
      "div",
      "row",
      button("+ Target at the probe", () => hooks.edit({ op: "add_target", from: "probe" }), "target-from-probe"),
      button("+ Target at this frame", () => hooks.edit({ op: "add_target", frame: hooks.frame() }), "target-from-frame"),
    ),
  );
  s.doc.targets.forEach((t, i) => {
    const card = h("div", `card${hooks.selectedTarget() === i ? " selected" : ""}`);
    card.dataset.testid = "target-card";
    card.addEventListener("focusin", () => hooks.selectTarget(i));
    const upd = (extra: Record<string, unknown>) => hooks.edit({ op: "update_target", index: i, ...extra });
    const p = t.pose;
    const chips = h("div", "chips");
    for (const st of s.doc.structures) {
      const cb = h("input");
      cb.type = "checkbox";
      cb.checked = t.required_structures.includes(st.name);
      cb.dataset.key = `targets.${i}.req.${st.name}`;
      cb.addEventListener("change", () => {
        const req = new Set(t.required_structures);
        if (cb.checked) req.add(st.name);
        else req.delete(st.name);
        upd({ required_structures: [...req] });
      });
      chips.append(h("label", null, cb, ` ${st.name}`));
    }
    const req = h("div", null, chips);
    req.dataset.field = `targets[${i}].required_structures`;
    card.append(
      field(
        "Title",
        text(t.title, (v) => upd({ title: v }), `targets.${i}.title`),
        `targets[${i}].title`,
      ),
      field(
        "What to see",
        text(t.description, (v) => upd({ description: v }), `targets.${i}.description`),
        `targets[${i}].description`,
      ),
      h(
        "div",
        "muted small",
        `pose: x ${p.x_mm.toFixed(1)} mm, y ${p.y_mm.toFixed(1)} mm · roll ${p.roll_deg.toFixed(1)}° pitch ${p.pitch_deg.toFixed(1)}° yaw ${p.yaw_deg.toFixed(1)}°`,
      ),
      field(
        "Tolerance (mm)",
        number(t.tolerance_mm, (v) => upd({ tolerance_mm: v }), `targets.${i}.tolerance_mm`),
        `targets[${i}].tolerance_mm`,
      ),
      field(
        "Tolerance (°)",
        number(t.tolerance_deg, (v) => upd({ tolerance_deg: v }), `targets.${i}.tolerance_deg`),
        `targets[${i}].tolerance_deg`,
      ),
      field("Must be in view", req, `targets[${i}].required_structures`),
      h(
        "div",
        "row",
        button("Move to the probe", () => upd({ from: "probe" }), "target-move-probe"),
        button("Move to this frame", () => upd({ frame: hooks.frame() }), "target-move-frame"),
        button("✕ Remove", () => hooks.edit({ op: "remove_target", index: i }), "remove-target"),
      ),
    );
    body.append(card);
  });
}

let teachTimer = 0;
function renderTeaching(body: HTMLElement, s: AuthorSession, hooks: FormHooks): void {
  body.append(h("p", "muted small", "Markdown: # heading, **bold**, *italic*, - list. The preview shows what the trainee reads."));
  for (const [key, label] of TEACHING) {
    const area = h("textarea");
    area.value = s.doc.teaching[key];
    area.dataset.key = `teaching.${key}`;
    area.dataset.field = `teaching.${key}`;
    area.dataset.testid = `teaching-${key}`;
    const preview = h("div", "preview teach-text");
    preview.dataset.testid = `preview-${key}`;
    preview.replaceChildren(markdownNodes(area.value));
    area.addEventListener("input", () => {
      preview.replaceChildren(markdownNodes(area.value));
      window.clearTimeout(teachTimer);
      teachTimer = window.setTimeout(() => hooks.edit({ op: "set_teaching", key, text: area.value }), 500);
    });
    area.addEventListener("change", () => {
      window.clearTimeout(teachTimer);
      if (area.value !== s.doc.teaching[key]) hooks.edit({ op: "set_teaching", key, text: area.value });
    });
    const f = h("label", "field", area);
    area.setAttribute("aria-label", label);
    f.style.gridTemplateColumns = "1fr";
    body.append(h("h3", null, label), f, preview);
  }
}
