// HUSP case studio (author.html, `husp author`): open or import a case, browse its frames,
// set targets from the live probe or a frame, outline structures with keyframes, write the
// teaching text, undo/redo, save (atomic, versioned) and export. docs/authoring.md is the
// author's guide; the edit model is the server's (husp/authoring/).

import "../style.css";
import "./author.css";
import { Link } from "../net/socket";
import type { AuthorState, CaseSummary, Pose } from "../net/messages";
import { byId, h } from "../panels/dom";
import { getState, post, reslicePixels, upload, StudioError } from "./api";
import { FramePanel } from "./framepanel";
import { PadZone } from "./padzone";
import { renderTab, showProblems, type Op, type Tab } from "./forms";

interface StudioPage {
  state: AuthorState | null;
  pose: Pose | null;
  frame: number;
  tab: Tab;
  structure: string | null;
  target: number;
  busy: number;
  edits: number;
}
const page: StudioPage = { state: null, pose: null, frame: 0, tab: "case", structure: null, target: 0, busy: 0, edits: 0 };
declare global {
  interface Window {
    huspAuthor: StudioPage;
    huspZone: PadZone;
    huspFrame: FramePanel;
  }
}
window.huspAuthor = page; // for the browser tests and the curious

const banner = byId("banner");
function say(text: string | null): void {
  banner.textContent = text ?? "";
  banner.classList.toggle("hidden", !text);
}

const slider = byId<HTMLInputElement>("frame-slider");
const editBody = byId("edit-body");
const colourOf = (name: string) => page.state?.session?.doc.structures.find((s) => s.name === name)?.colour ?? "#ffffff";
const frames = new FramePanel(
  byId("frame-host"),
  (structure, polylines) => void edit({ op: "set_keyframe", structure, frame: page.frame, polylines }),
  colourOf,
);
window.huspFrame = frames;

// --- the live probe (the same WebSocket as the trainee's page, no case selected) --------
const link = new Link(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
const zone = new PadZone(byId("zone-host"), (x, y) => movePad(x, y));
window.huspZone = zone;
let padPos: [number, number] = [0, 0];
const orient = { roll: 0, pitch: 0, yaw: 0 };
function movePad(x: number, y: number): void {
  padPos = [x, y];
  link.send({ type: "pad", x_mm: x, y_mm: y });
}
// Reslice at probe: the volume's image where the probe is, fetched again as it moves
let reslicing = false;
let resliceBusy = false;
async function showReslice(): Promise<void> {
  if (!reslicing || resliceBusy) return;
  resliceBusy = true;
  try {
    const r = await reslicePixels();
    if (reslicing) frames.showImage(r.px, r.width, r.height);
  } catch (e) {
    say(String(e));
  } finally {
    resliceBusy = false;
  }
}
byId("btn-reslice").addEventListener("click", () => {
  reslicing = !reslicing;
  byId("btn-reslice").classList.toggle("on", reslicing);
  if (reslicing) void showReslice();
  else void showFrame(page.frame);
});

link.on("pose", (msg) => {
  page.pose = msg.pose;
  void showReslice();
  zone.probe = msg.pose;
  zone.draw();
  const p = msg.pose;
  byId("probe-readout").textContent =
    `probe: x ${p.x_mm.toFixed(1)} mm, y ${p.y_mm.toFixed(1)} mm · roll ${p.roll_deg.toFixed(1)}° pitch ${p.pitch_deg.toFixed(1)}° yaw ${p.yaw_deg.toFixed(1)}°`;
});
link.on("hello", (msg) => listCases(msg.cases));
link.on("cases", (msg) => listCases(msg.cases));
link.on("open", () => link.send({ type: "select_case", id: null }));
link.connect();

function listCases(cases: CaseSummary[]): void {
  const sel = byId<HTMLSelectElement>("open-select");
  sel.replaceChildren(h("option", null, "Open a case…"));
  (sel.firstChild as HTMLOptionElement).value = "";
  for (const c of cases) {
    if (c.error) continue;
    const o = h("option", null, `${c.title} (${c.id})`);
    o.value = c.id;
    sel.append(o);
  }
}

// --- the studio's state ---------------------------------------------------------------
async function run(what: () => Promise<AuthorState>): Promise<boolean> {
  page.busy++;
  try {
    show(await what());
    say(null);
    return true;
  } catch (e) {
    say(e instanceof StudioError ? e.message : `the server did not answer: ${String(e)}`);
    return false;
  } finally {
    page.busy--;
  }
}

function edit(op: Op): Promise<boolean> {
  page.edits++;
  return run(() => post("op", op));
}

function show(state: AuthorState): void {
  const had = page.state?.session;
  page.state = state;
  const s = state.session;
  for (const id of ["btn-undo", "btn-redo", "btn-save"]) byId<HTMLButtonElement>(id).disabled = !s;
  byId("btn-export").classList.toggle("disabled", !s?.saved);
  if (!s) return;
  byId<HTMLButtonElement>("btn-undo").disabled = !s.can_undo;
  byId<HTMLButtonElement>("btn-redo").disabled = !s.can_redo;
  byId("save-state").textContent = `${s.doc.id} · version ${s.version}${s.dirty || !s.saved ? " · not saved" : " · saved"}`;
  document.title = `${s.doc.title || s.doc.id} — HUSP studio`;
  const names = s.doc.structures.map((x) => x.name);
  if (!page.structure || !names.includes(page.structure)) page.structure = names[0] ?? null;
  if (page.target >= s.doc.targets.length) page.target = Math.max(0, s.doc.targets.length - 1);
  frames.selected = page.structure;
  byId("draw-structure").textContent = page.structure ?? "none yet";
  byId("btn-reslice").classList.toggle("hidden", !s.has_volume);
  if (!s.has_volume) reslicing = false;
  const f = s.frames;
  if (f && !reslicing) {
    slider.max = String(f.count - 1);
    if (!had || page.frame >= f.count) page.frame = Math.min(page.frame, f.count - 1);
    slider.value = String(page.frame);
    void showFrame(page.frame);
  }
  zone.scene = {
    x_range_mm: s.pad.x_range_mm,
    y_range_mm: s.pad.y_range_mm,
    sweep: f?.poses ?? [],
    targets: s.doc.targets,
    selectedTarget: page.target,
    probeWidthMm: s.probe.width_mm,
  };
  zone.draw();
  renderForms();
}

function renderForms(): void {
  const s = page.state?.session;
  if (!s) return;
  // keep what the author is typing: the focused input keeps its value and its caret
  const active = document.activeElement as HTMLInputElement | HTMLTextAreaElement | null;
  const key = active?.dataset?.key;
  const typed = key ? { value: active!.value, start: active!.selectionStart, end: active!.selectionEnd } : null;
  const body = renderTab(page.tab, page.state!, {
    edit: (op) => void edit(op),
    select: (name) => {
      page.structure = name;
      frames.selected = name;
      byId("draw-structure").textContent = name;
      frames.draw();
      renderForms();
    },
    selected: () => page.structure,
    frame: () => page.frame,
    selectTarget: (i) => {
      if (page.target === i) return;
      page.target = i;
      if (zone.scene) zone.scene.selectedTarget = i;
      zone.draw();
    },
    selectedTarget: () => page.target,
  });
  editBody.replaceChildren(body);
  showProblems(editBody, s.problems);
  if (key) {
    const again = editBody.querySelector<HTMLInputElement | HTMLTextAreaElement>(`[data-key="${CSS.escape(key)}"]`);
    if (again && typed) {
      if (again.type !== "checkbox") again.value = typed.value;
      again.focus();
      try {
        if (typed.start !== null) again.setSelectionRange(typed.start, typed.end);
      } catch {
        /* number inputs have no caret */
      }
    }
  }
}

async function showFrame(n: number): Promise<void> {
  const f = page.state?.session?.frames;
  if (!f) return;
  if (reslicing) {
    reslicing = false; // the slider brings the frames back
    byId("btn-reslice").classList.remove("on");
  }
  page.frame = n;
  byId("frame-out").textContent = `${n + 1} / ${f.count}`;
  const keyed = Object.values(page.state!.session!.doc.keyframes).some((k) => String(n) in k);
  byId("frame-out").textContent += keyed ? " ◆" : "";
  try {
    await frames.show(n, f.width, f.height);
  } catch (e) {
    say(String(e));
  }
}

slider.addEventListener("input", () => void showFrame(Number(slider.value)));

// --- controls ---------------------------------------------------------------------------
for (const b of byId("edit-tabs").querySelectorAll<HTMLButtonElement>("button")) {
  b.addEventListener("click", () => {
    page.tab = b.dataset.tab as Tab;
    byId("edit-tabs")
      .querySelectorAll("button")
      .forEach((x) => x.classList.toggle("on", x === b));
    renderForms();
  });
}

const drawBtn = byId("btn-draw");
function setDrawing(on: boolean): void {
  if (on && !page.structure) {
    say("Add a structure first (Structures tab), then draw its outline.");
    return;
  }
  if (on) frames.startDrawing();
  else frames.cancelDrawing();
  drawBtn.classList.toggle("on", on);
  byId("btn-end-line").classList.toggle("hidden", !on);
  byId("draw-hint").textContent = on
    ? "click the points · the first point again or Enter closes an outline · End line (Shift+Enter) leaves a line open · Esc cancels"
    : "drag a point of the selected outline to move it";
}
drawBtn.addEventListener("click", () => setDrawing(!frames.drawing));
byId("btn-end-line").addEventListener("click", () => frames.finishDrawing(false));
byId("btn-clear-key").addEventListener("click", () => {
  if (page.structure) void edit({ op: "set_keyframe", structure: page.structure, frame: page.frame, polylines: [] });
});
byId("btn-copy-forward").addEventListener("click", () => {
  if (!page.structure) return;
  const count = Math.max(1, Number(byId<HTMLInputElement>("copy-count").value) || 1);
  void edit({ op: "copy_forward", structure: page.structure, frame: page.frame, count }).then((ok) => {
    const f = page.state?.session?.frames;
    if (ok && f && page.frame < f.count - 1) {
      slider.value = String(page.frame + 1);
      void showFrame(page.frame + 1);
    }
  });
});
byId("btn-probe-frame").addEventListener("click", () => {
  const f = page.state?.session?.frames;
  const p = page.pose;
  if (!f || !p) return;
  let best = 0;
  f.poses.forEach((q, i) => {
    if (Math.hypot(q[0] - p.x_mm, q[1] - p.y_mm) < Math.hypot(f.poses[best][0] - p.x_mm, f.poses[best][1] - p.y_mm)) best = i;
  });
  slider.value = String(best);
  void showFrame(best);
});
const origFinish = frames.finishDrawing.bind(frames);
frames.finishDrawing = (closed = true) => {
  origFinish(closed);
  setDrawing(false);
};

byId("btn-undo").addEventListener("click", () => void run(() => post("undo")));
byId("btn-redo").addEventListener("click", () => void run(() => post("redo")));
byId("btn-save").addEventListener("click", () => void save());
async function save(): Promise<void> {
  byId("save-state").textContent = "saving…";
  await run(() => post("save"));
}

byId<HTMLSelectElement>("open-select").addEventListener("change", (e) => {
  const sel = e.target as HTMLSelectElement;
  if (sel.value) void run(() => post("open", { id: sel.value }));
  sel.value = "";
});

// --- import: the file picker or a file dropped anywhere on the page -----------------------
const dialog = byId<HTMLDialogElement>("import-dialog");
let pending: string | null = null;
async function importFile(file: File): Promise<void> {
  say(`uploading ${file.name}…`);
  let up;
  try {
    up = await upload(file);
  } catch (e) {
    say(`${file.name}: ${e instanceof Error ? e.message : String(e)}`);
    return;
  }
  say(null);
  if (up.kind === "config") {
    say("A configuration XML goes with its recording: choose it in the import window, after the recording.");
    return;
  }
  if (up.kind === "case" || up.frames.length === 0) {
    await run(() => post("import", { upload: up.upload }));
    return;
  }
  pending = up.upload;
  byId("import-name").textContent = `${up.name} (${(up.size / 1e6).toFixed(1)} MB)`;
  const ref = byId<HTMLSelectElement>("import-reference");
  ref.replaceChildren(...up.frames.map((f) => Object.assign(h("option", null, f), { value: f })));
  ref.value = up.frames.includes("Reference") ? "Reference" : up.frames[0];
  byId("import-error").textContent = "";
  dialog.showModal();
}
byId("btn-import").addEventListener("click", async (e) => {
  e.preventDefault();
  if (!pending) return;
  try {
    const xml = byId<HTMLInputElement>("import-config").files?.[0];
    const config = xml ? (await upload(xml)).upload : null;
    show(await post("import", { upload: pending, reference: byId<HTMLSelectElement>("import-reference").value, config }));
    byId<HTMLInputElement>("import-config").value = "";
    dialog.close();
    say(null);
  } catch (err) {
    byId("import-error").textContent = err instanceof Error ? err.message : String(err);
  }
});
byId<HTMLInputElement>("import-file").addEventListener("change", (e) => {
  const input = e.target as HTMLInputElement;
  if (input.files?.[0]) void importFile(input.files[0]);
  input.value = "";
});
addEventListener("dragover", (e) => {
  e.preventDefault();
  document.body.classList.add("dropping");
});
addEventListener("dragleave", (e) => {
  if (!e.relatedTarget) document.body.classList.remove("dropping");
});
addEventListener("drop", (e) => {
  e.preventDefault();
  document.body.classList.remove("dropping");
  const file = e.dataTransfer?.files?.[0];
  if (file) void importFile(file);
});

// --- keys: undo/redo/save anywhere; probe keys and drawing when not typing ---------------
addEventListener("keydown", (e) => {
  const typing = e.target instanceof HTMLInputElement || e.target instanceof HTMLTextAreaElement || e.target instanceof HTMLSelectElement;
  const mod = e.ctrlKey || e.metaKey;
  if (mod && e.key.toLowerCase() === "z" && !typing) {
    e.preventDefault();
    void run(() => post(e.shiftKey ? "redo" : "undo"));
    return;
  }
  if (mod && e.key.toLowerCase() === "s") {
    e.preventDefault();
    void save();
    return;
  }
  if (typing || mod) return;
  if (e.key === "Enter" && frames.drawing) frames.finishDrawing(!e.shiftKey);
  else if (e.key === "Escape" && frames.drawing) setDrawing(false);
  const step = e.shiftKey ? 3 : 1;
  const moves: Record<string, [number, number]> = {
    ArrowUp: [step, 0],
    ArrowDown: [-step, 0],
    ArrowLeft: [0, -step],
    ArrowRight: [0, step],
  };
  if (moves[e.key]) {
    e.preventDefault();
    movePad(padPos[0] + moves[e.key][0], padPos[1] + moves[e.key][1]);
  }
  const turns: Record<string, number> = { q: -5, e: 5 };
  if (turns[e.key.toLowerCase()] !== undefined) {
    orient.yaw = ((((orient.yaw + turns[e.key.toLowerCase()] + 180) % 360) + 360) % 360) - 180;
    link.send({ type: "orient", roll_deg: orient.roll, pitch_deg: orient.pitch, yaw_deg: orient.yaw });
  }
});

void run(getState).then(() => {
  if (!page.state?.session) byId("save-state").textContent = `library: ${page.state?.library ?? "?"}`;
});
