// HUSP trainee app: wires the server link to the views, the aids and the controls.

import "./style.css";
import { Link, type Frame, type Pose, type ServerStatus, type TargetState } from "./net/socket";
import { UltrasoundView } from "./views/ultrasound";
import { PadView } from "./views/pad";
import { Body3DView, type AnatomyMesh } from "./views/body3d";
import { hasAnchor, regionAnchor } from "./views/anchors";
import { PadMouse } from "./input/padmouse";
import { pathSteps, anatomicalWords, directionWords, wrapDeg, DEFAULT_WORDS, type PadWords } from "./aids/path";
import { renderMarkdown, escapeHtml } from "./aids/text";

interface CaseSummary {
  id: string;
  title: string;
  body_region: string;
  side: string;
  description: string;
  targets: number;
  /** the loader's message for a case that cannot be used (then only id and title count) */
  error?: string;
}

interface CaseInfo extends CaseSummary {
  pad: { x_range_mm: [number, number]; y_range_mm: [number, number]; pad_to_recording: number[][]; axis_words?: PadWords | null };
  probe: { width_mm: number; depth_mm: number; mm_per_px: number };
  image_source: string;
  structures: { name: string; kind: string; colour: string; description: string }[];
  targets_list?: never;
  targets: any;
  teaching: { anatomy: string; reading: string; mistakes: string };
}

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

const link = new Link(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
const us = new UltrasoundView($("us-host"));
const pad = new PadView($("pad-host"));
let body3d: Body3DView | null = null;
// ?3d=off leaves the 3D view out (for machines without a GPU: software GL is slow)
if (new URLSearchParams(location.search).get("3d") !== "off") {
  try {
    body3d = new Body3DView($("view3d"), us.image);
  } catch (e) {
    console.warn("husp: no 3D view", e);
  }
} else {
  const note = document.createElement("p");
  note.className = "muted off-note";
  note.textContent = "3D view off (?3d=off)";
  $("view3d").append(note);
}

const state = {
  cases: [] as CaseSummary[],
  info: null as CaseInfo | null,
  pose: null as Pose | null,
  status: null as ServerStatus | null,
  target: null as TargetState | null,
  targetId: null as string | null,
  manual: { roll: 0, pitch: 0, yaw: 0 },
  showPath: true,
  words: DEFAULT_WORDS as PadWords,
  tab: "anatomy",
  framesDrawn: 0,
  lastMeta: null as any,
};
(window as any).husp = state; // for the browser tests and the curious
(window as any).huspPad = pad;
if (body3d && location.search.includes("region=")) {
  // ?region=wrist&side=left shows where a region's pad lies on the body (for case authors)
  const q = new URLSearchParams(location.search);
  const a = regionAnchor(q.get("region")!, q.get("side") ?? "left");
  body3d.setAnchor(a, null, [0, 0, 0]);
  body3d.showAnchorAxes(a);
  const cam = q.get("camera");
  if (cam) body3d.lookFrom(cam.split(",").map(Number) as [number, number, number], a.position);
}

// a click (or drag) on the pad puts the probe there; a double click captures the mouse
const PAD_HINT = "click: place the probe · double-click: capture the mouse";
const PAD_HINT_LOCKED = "mouse captured: move it to slide the probe · Esc releases it";
$("pad-hint").textContent = PAD_HINT;
const padMouse = new PadMouse(
  $("pad-host"),
  { x_min: -40, x_max: 40, y_min: -40, y_max: 40 },
  (x, y) => queuePad(x, y),
  (locked) => {
    $("btn-lock").classList.toggle("on", locked);
    $("pad-hint").textContent = locked ? PAD_HINT_LOCKED : PAD_HINT;
  },
);
($("cpi") as HTMLInputElement).value = String(padMouse.cpi);
(window as any).huspMouse = padMouse; // the browser tests drive the optical-mouse path

// --- sending input: at most once per animation frame, newest wins --------------------------
let padPending: [number, number] | null = null;
let orientPending = false;
function queuePad(x: number, y: number): void {
  padPending = [x, y];
  renderPad();
}
function queueOrient(): void {
  orientPending = true;
}
function flushInput(): void {
  if (padPending) {
    link.send({ type: "pad", x_mm: padPending[0], y_mm: padPending[1] });
    padPending = null;
  }
  if (orientPending && state.status?.source.manual_orientation) {
    const m = state.manual;
    link.send({ type: "orient", roll_deg: m.roll, pitch_deg: m.pitch, yaw_deg: m.yaw });
  }
  orientPending = false;
  requestAnimationFrame(flushInput);
}
requestAnimationFrame(flushInput);

// --- the server's messages -----------------------------------------------------------
const usable = (c: CaseSummary | undefined): boolean => !!c && !c.error;

link.on("hello", (msg) => {
  state.cases = msg.cases;
  renderCaseList();
  const wanted = new URLSearchParams(location.hash.slice(1)).get("case") ?? localStorage.getItem("husp.case");
  const pick = [state.cases.find((c) => c.id === wanted)].find(usable) ?? state.cases.find(usable);
  if (state.info && usable(state.cases.find((c) => c.id === state.info!.id))) {
    link.send({ type: "select_case", id: state.info.id }); // a reconnect: carry on
    sendOptions();
  } else if (pick) {
    void selectCase(pick.id);
  } else {
    noCase();
  }
});

// the library changed (a case added, changed or removed): the browser follows it live
link.on("cases", (msg: { cases: CaseSummary[] }) => {
  const before = state.cases;
  state.cases = msg.cases;
  const cur = state.info?.id;
  if (cur) {
    const now = state.cases.find((c) => c.id === cur);
    if (!usable(now)) {
      // the case in use went away (or can no longer be loaded): say so and offer the others
      state.info = null;
      state.target = null;
      renderTarget();
      link.send({ type: "select_case", id: null });
      $("case-title").textContent = "Choose a case…";
      $("case-region").textContent = "";
      $("case-note").textContent = now
        ? `“${now.title}” can no longer be loaded: ${now.error}`
        : `The case “${cur}” was removed from the library.`;
      $("teach-text").innerHTML = `<p class="muted">${escapeHtml($("case-note").textContent!)} Choose another case (<kbd>L</kbd>).</p>`;
      renderCaseList();
      if (!($("case-dialog") as HTMLDialogElement).open) ($("case-dialog") as HTMLDialogElement).showModal();
      return;
    }
    void refreshCase(cur, JSON.stringify(before.find((c) => c.id === cur)) !== JSON.stringify(now));
  } else if (!($("case-dialog") as HTMLDialogElement).open) {
    const pick = state.cases.find(usable);
    if (pick) void selectCase(pick.id); // the library was empty (or all unusable): start
  }
  renderCaseList();
});

/** The case in use may have changed on disk (any of its files): re-read it, and take it up
 *  again (targets, texts, anatomy) if the page's copy is no longer what the server has. */
async function refreshCase(id: string, changed: boolean): Promise<void> {
  if (!changed) {
    const res = await fetch(`api/cases/${encodeURIComponent(id)}`);
    if (!res.ok || state.info?.id !== id) return;
    changed = JSON.stringify(await res.json()) !== JSON.stringify(state.info);
  }
  if (changed && state.info?.id === id) await selectCase(id);
}

function noCase(): void {
  const bad = state.cases.filter((c) => c.error).length;
  $("teach-text").innerHTML = bad
    ? `<p class="muted">No usable case in the library: ${bad} case${bad === 1 ? "" : "s"} could not be loaded (the case browser, <kbd>L</kbd>, says why).</p>`
    : `<p class="muted">No cases in the library. Build the bundled ones with <code>husp cases build</code>, or start with <code>husp demo</code>.</p>`;
}

link.on("status", (msg: ServerStatus) => {
  state.status = msg;
  renderStatus();
});
link.on("open", () => renderStatus());
link.on("close", () => {
  state.status = null; // what the server said no longer holds; it says it again on reconnect
  renderStatus();
});
link.on("error", (msg) => console.warn("husp server:", msg.message));

link.on("frame", (frame: Frame) => {
  void us.draw(frame).then((drawn) => {
    if (frame.meta.width !== fitted[0] || frame.meta.height !== fitted[1]) fitLayout();
    state.pose = frame.meta.pose;
    state.lastMeta = frame.meta;
    state.target = frame.meta.target ?? null;
    padMouse.setYaw(frame.meta.pose.yaw_deg);
    if (frame.meta.plane && body3d) body3d.setPlane(frame.meta.plane, drawn);
    renderTarget();
    renderReadout();
    renderPad();
    // The frame is on the canvas: the server may render the next while this one is painted;
    // it reaches the screen with this animation frame, whose time is reported.
    link.send({ type: "ack", seq: frame.meta.seq });
    requestAnimationFrame(() => {
      const t = performance.now();
      state.framesDrawn++;
      link.send({ type: "drawn", seq: frame.meta.seq, t_drawn_server_ns: link.serverNs(t) });
    });
  });
});

link.on("pose", (msg: { seq: number; pose: Pose }) => {
  state.pose = msg.pose;
  padMouse.setYaw(msg.pose.yaw_deg);
  renderReadout();
  renderPad();
  link.send({ type: "ack", seq: msg.seq });
  requestAnimationFrame(() => {
    link.send({ type: "drawn", seq: msg.seq, t_drawn_server_ns: link.serverNs(performance.now()) });
  });
});

// --- cases ---------------------------------------------------------------------------
async function selectCase(id: string): Promise<void> {
  const res = await fetch(`api/cases/${encodeURIComponent(id)}`);
  if (!res.ok) {
    $("teach-text").innerHTML = `<p class="error">Case ${escapeHtml(id)} could not be loaded: ${escapeHtml(await res.text())}</p>`;
    return;
  }
  const info = (await res.json()) as CaseInfo;
  state.info = info;
  $("case-note").textContent = "";
  localStorage.setItem("husp.case", id);
  history.replaceState(null, "", `#case=${encodeURIComponent(id)}`);
  $("case-title").textContent = info.title;
  $("case-region").textContent = `${info.body_region}${info.side !== "none" ? ", " + info.side : ""}`;
  const [x0, x1] = info.pad.x_range_mm;
  const [y0, y1] = info.pad.y_range_mm;
  padMouse.bounds = { x_min: x0, x_max: x1, y_min: y0, y_max: y1 };
  state.words = anatomicalWords(info.pad.axis_words) ?? DEFAULT_WORDS;
  padMouse.recentre(); // start at the pad's centre: the trainee has to find the target
  const sel = $("target-select") as HTMLSelectElement;
  sel.innerHTML = "";
  for (const t of info.targets) sel.add(new Option(t.title, t.id));
  sel.hidden = info.targets.length < 2;
  state.targetId = info.targets[0]?.id ?? null;
  us.priority = info.targets.flatMap((t: any) => t.required_structures ?? []);
  link.send({ type: "select_case", id });
  sendOptions();
  renderTeaching();
  ($("case-dialog") as HTMLDialogElement).close();
  if (body3d) {
    const anatomical = hasAnchor(info.body_region);
    body3d.setAnchor(regionAnchor(info.body_region, info.side), anatomical ? info.pad.pad_to_recording : null, [
      (x0 + x1) / 2,
      (y0 + y1) / 2,
      0,
    ]);
    void loadAnatomy(id);
  }
  renderPad();
}

async function loadAnatomy(id: string): Promise<void> {
  if (new URLSearchParams(location.search).get("anatomy") === "off") return;
  const res = await fetch(`api/cases/${encodeURIComponent(id)}/anatomy`);
  if (!res.ok || !body3d) return;
  const index = await res.json();
  const meshes: AnatomyMesh[] = [];
  for (const m of index.meshes) {
    const r = await fetch(`api/cases/${encodeURIComponent(id)}/${m.url}`);
    if (r.ok) meshes.push({ name: m.name, kind: m.kind, color: m.colour, data: await r.arrayBuffer() });
  }
  if (state.info?.id === id) body3d.setAnatomy(meshes);
}

// ?encoding=png asks for PNG frames instead of raw pixels (the latency benchmark compares them)
const ENCODING = new URLSearchParams(location.search).get("encoding") === "png" ? "png" : "raw";
function sendOptions(): void {
  link.send({ type: "options", contours: us.showContours, target: state.targetId, encoding: ENCODING });
}

function renderCaseList(): void {
  const list = $("case-list");
  list.innerHTML = "";
  for (const c of state.cases) {
    const b = document.createElement("button");
    b.dataset.caseId = c.id;
    if (c.error) {
      // a case the loader refused: shown with its message, greyed, not selectable
      b.className = "case-card unusable";
      b.disabled = true;
      b.title = `This case cannot be loaded: ${c.error}`;
      b.innerHTML = `<span class="t">${escapeHtml(c.title)}</span><span class="r">cannot be loaded</span><span class="e" data-testid="case-error">${escapeHtml(c.error)}</span>`;
      list.append(b);
      continue;
    }
    b.className = c.id === state.info?.id ? "case-card current" : "case-card";
    b.innerHTML = `<span class="t">${escapeHtml(c.title)}</span><span class="r">${escapeHtml(c.body_region)}${c.side !== "none" ? " · " + escapeHtml(c.side) : ""} · ${c.targets} target${c.targets === 1 ? "" : "s"}</span><span class="d">${escapeHtml(c.description)}</span>`;
    b.onclick = () => void selectCase(c.id);
    list.append(b);
  }
}

function renderTeaching(): void {
  const info = state.info;
  const el = $("teach-text");
  if (!info) return;
  document.querySelectorAll<HTMLButtonElement>("#tabs button").forEach((b) => b.classList.toggle("on", b.dataset.tab === state.tab));
  if (state.tab === "structures") {
    el.innerHTML =
      `<ul class="structs">` +
      info.structures
        .map(
          (s) =>
            `<li><span class="sw" style="background:${escapeHtml(s.colour)}"></span><b>${escapeHtml(s.name)}</b> <span class="muted">${escapeHtml(s.kind)}</span>${s.description ? `<br><span class="muted">${escapeHtml(s.description)}</span>` : ""}</li>`,
        )
        .join("") +
      `</ul>`;
    return;
  }
  const md = info.teaching[state.tab as "anatomy" | "reading" | "mistakes"] ?? "";
  const tgt = info.targets.find((t: any) => t.id === state.targetId);
  const head =
    state.tab === "anatomy" && tgt
      ? `<div class="goal"><b>Find:</b> ${escapeHtml(tgt.title)}${tgt.description ? ` — ${escapeHtml(tgt.description)}` : ""}</div>`
      : "";
  el.innerHTML = head + renderMarkdown(md);
}

// --- rendering the aids ---------------------------------------------------------------
function renderStatus(): void {
  const pill = $("source-status");
  const banner = $("banner");
  const s = state.status?.source;
  let cls = "ok";
  let text = "";
  // the image and the badge go grey, with a word on the image, while no live pose can come
  let offline = "";
  if (!link.connected) {
    cls = "bad";
    text = "server gone — reconnecting";
    offline = "Server gone — last image held";
    banner.textContent =
      "The HUSP server has stopped or cannot be reached. Reconnecting by itself when it is back (start it again with husp serve or husp demo).";
    banner.classList.remove("hidden");
  } else if (s) {
    const disconnected = s.state === "disconnected" || s.state === "searching" || s.state === "failed";
    const virtual = s.kind === "virtual";
    cls = disconnected ? "bad" : s.state === "manual" ? "info" : s.state === "degraded" ? "warn" : "ok";
    const rate = s.kind === "none" ? "" : ` · ${s.rate_hz.toFixed(0)} Hz`;
    const errs = s.drops || s.crc_errors ? ` · ${s.drops} dropped · ${s.crc_errors} CRC` : "";
    text = disconnected
      ? virtual
        ? "virtual probe restarting"
        : "probe disconnected"
      : `${s.label}${rate}${errs}${s.state === "degraded" ? ` · ${s.detail}` : ""}`;
    banner.classList.toggle("hidden", !disconnected);
    if (disconnected) {
      offline = virtual ? "Virtual probe restarting — last image held" : "Probe disconnected — last image held";
      // a virtual probe is a program, not a cable: the server restarts it (its exit code
      // and the daemon's words stay in the status pill's tooltip)
      if (virtual && s.state === "failed")
        banner.textContent = `The virtual probe cannot start${s.detail ? ": " + s.detail : ""}. The server tries again every few seconds.`;
      else if (virtual)
        banner.textContent = "The virtual probe stopped. The server starts a new one: the image resumes by itself in a few seconds.";
      else banner.textContent = `Probe disconnected${s.detail ? " — " + s.detail : ""}. Plug it back in: the image resumes by itself.`;
    }
    const sel = $("source-select") as HTMLSelectElement;
    if (![...sel.options].some((o) => o.value === s.kind)) sel.add(new Option(s.label, s.kind));
    if (document.activeElement !== sel) {
      const want =
        s.kind === "serial" ? ((s as any).port ?? "auto") : s.kind === "replay" ? `replay:${s.label.replace(/^replay /, "")}` : s.kind;
      sel.value = [...sel.options].some((o) => o.value === want) ? want : s.kind === "serial" ? "auto" : s.kind;
    }
    $("btn-record").classList.toggle("rec", !!state.status?.recording);
    // a recording that failed (disk full, no folder) says so beside the button until the next one
    const recError = state.status?.recording_error ?? "";
    const recNote = $("rec-note");
    recNote.textContent = recError ? `⚠ ${recError}` : "";
    recNote.title = recError;
    recNote.classList.toggle("hidden", !recError);
    $("keys-orient").classList.toggle("hidden", !s.manual_orientation);
    // only a real probe carries the mouse sensor, which turns with it; with the virtual
    // probe, no hardware or a replay the mouse is on the desk and its forward stays forward
    padMouse.rotateWithYaw = s.kind === "serial";
  } else {
    banner.classList.add("hidden");
    text = "connecting…";
  }
  if (offline !== us.offline) {
    us.offline = offline;
    us.redrawOverlay();
    $("target-badge").classList.toggle("stale", !!offline);
    $("us-host").classList.toggle("stale", !!offline);
  }
  pill.className = `status-pill ${cls}`;
  pill.dataset.state = !link.connected ? "server-gone" : (s?.state ?? "offline");
  pill.querySelector(".text")!.textContent = text;
  pill.title = s
    ? `${s.label}: ${s.state}${s.detail ? " — " + s.detail : ""}\nframes ${s.frames}, dropped ${s.drops}, CRC errors ${s.crc_errors}`
    : "";
}

function renderTarget(): void {
  const badge = $("target-badge");
  const t = state.target;
  const steps = $("steps");
  if (!t) {
    badge.className = "target-badge";
    badge.textContent = "no target";
    badge.dataset.state = "none";
    steps.innerHTML = "";
    return;
  }
  const word = { green: "On target", yellow: "Close", red: "Far" }[t.state];
  badge.className = `target-badge ${t.state}`;
  badge.dataset.state = t.state;
  badge.textContent = `${word} · ${t.distance_mm.toFixed(0)} mm · ${t.angle_deg.toFixed(0)}°`;
  if (state.showPath) {
    // the heading the probe will have at the target: where its front, hence a tilt, points
    const yaw = wrapDeg((state.pose?.yaw_deg ?? 0) + t.delta.yaw_deg);
    const list = pathSteps(t, state.words, yaw);
    steps.innerHTML = list.map((s) => `<li class="${s.kind}">${escapeHtml(s.text)}</li>`).join("");
  } else {
    steps.innerHTML = "";
  }
  body3d?.setTarget((t as any).plane ?? null, t.state, state.pose ? (us.last?.meta.plane ?? null) : null, state.showPath);
}

function renderReadout(): void {
  const p = state.pose;
  if (!p) return;
  $("pose-readout").textContent =
    `x ${p.x_mm.toFixed(0)} y ${p.y_mm.toFixed(0)} mm · roll ${p.roll_deg.toFixed(0)}° pitch ${p.pitch_deg.toFixed(0)}° yaw ${p.yaw_deg.toFixed(0)}°`;
}

function renderPad(): void {
  const info = state.info;
  if (!info) return;
  const p = state.pose;
  const t = state.target;
  const tinfo = info.targets.find((x: any) => x.id === (t?.id ?? state.targetId));
  const tp = tinfo?.pose;
  pad.scene = {
    bounds: padMouse.bounds,
    probe: { x: padPending?.[0] ?? p?.x_mm ?? 0, y: padPending?.[1] ?? p?.y_mm ?? 0, yaw: p?.yaw_deg ?? 0 },
    target: tp ? { x: tp.x_mm, y: tp.y_mm, yaw: tp.yaw_deg ?? 0, state: t?.state ?? "red", tolDeg: tinfo.tolerance_deg } : null,
    footprintMm: info.probe.width_mm,
    showPath: state.showPath,
    region: `${info.body_region}${info.side !== "none" ? " (" + info.side + ")" : ""}`,
    words: state.words,
  };
  pad.draw();
}

// --- layout: the image first ----------------------------------------------------------
// The image panel's column is made as wide as the image is at the full height the panel
// allows (plus the depth scale), so the image fills its black area without margins; the
// side column takes the rest, down to its minimum. If the image would then be narrower than
// the column (a wide image on a narrow screen), its area is cut to the image's height.
const SIDE_MIN_PX = 300;
const US_MIN_PX = 380;
const SCALE_PX = 44; // the depth scale right of the image (.us-host's padding, --scale-px)
let fitted: [number, number] = [0, 0];
function fitLayout(): void {
  const layout = document.querySelector(".layout") as HTMLElement;
  const host = $("us-host");
  const panel = host.parentElement!;
  const side = $("side");
  host.style.maxHeight = "";
  const f = us.last?.meta;
  if (innerWidth <= 900 || !f) {
    layout.style.removeProperty("--us-col");
  } else {
    fitted = [f.width, f.height];
    const aspect = f.width / f.height;
    const inner = layout.clientWidth - 20 - 10; // the layout's padding and gap
    for (let i = 0; i < 3; i++) {
      const chrome = panel.offsetWidth - host.clientWidth; // the panel's padding and border
      const want = host.clientHeight * aspect + SCALE_PX + chrome;
      const col = Math.round(Math.max(US_MIN_PX, Math.min(inner - SIDE_MIN_PX, want)));
      if (Math.abs(col - panel.offsetWidth) < 2) break;
      layout.style.setProperty("--us-col", `${col}px`);
    }
    const imgH = (host.clientWidth - SCALE_PX) / aspect;
    if (imgH < host.clientHeight - 1) host.style.maxHeight = `${Math.floor(imgH)}px`;
  }
  side.classList.toggle("wide", side.clientWidth >= 720);
}
new ResizeObserver(() => fitLayout()).observe(document.querySelector(".layout")!);
(window as any).huspFit = fitLayout;

// --- controls ------------------------------------------------------------------------
function toggle(id: string, on: boolean): void {
  $(id).classList.toggle("on", on);
}

function openCases(): void {
  renderCaseList(); // marks the current case
  ($("case-dialog") as HTMLDialogElement).showModal();
}
$("btn-cases").onclick = openCases;
$("btn-help").onclick = () => openHelp();
$("gain").oninput = (e) => {
  const v = Number((e.target as HTMLInputElement).value);
  us.setGain(v);
  $("gain-out").textContent = `${v > 0 ? "+" : ""}${v} dB`;
};
$("range").oninput = (e) => {
  const v = Number((e.target as HTMLInputElement).value);
  us.setRange(v);
  $("range-out").textContent = `${v} dB`;
};
function setFreeze(on: boolean): void {
  us.frozen = on;
  toggle("btn-freeze", on);
  us.redrawOverlay();
}
function setContours(on: boolean): void {
  us.showContours = on;
  toggle("btn-contours", on);
  sendOptions();
  us.redrawOverlay();
}
function setBox(on: boolean): void {
  us.showBox = on;
  toggle("btn-box", on);
  us.redrawOverlay();
}
function setPath(on: boolean): void {
  state.showPath = on;
  toggle("btn-path", on);
  renderTarget();
  renderPad();
}
$("btn-freeze").onclick = () => setFreeze(!us.frozen);
$("btn-contours").onclick = () => setContours(!us.showContours);
$("btn-box").onclick = () => setBox(!us.showBox);
$("btn-path").onclick = () => setPath(!state.showPath);
$("btn-skin").onclick = () => {
  const on = !$("btn-skin").classList.contains("on");
  toggle("btn-skin", on);
  body3d?.setSkinVisible(on);
};
($("target-select") as HTMLSelectElement).onchange = (e) => {
  state.targetId = (e.target as HTMLSelectElement).value;
  sendOptions();
  renderTeaching();
};
($("source-select") as HTMLSelectElement).onchange = (e) => {
  link.send({ type: "set_source", spec: (e.target as HTMLSelectElement).value });
};
$("btn-record").onclick = () => link.send({ type: "record", on: !state.status?.recording });
$("btn-lock").onclick = () => (padMouse.locked ? padMouse.unlock() : void padMouse.lock());
function recentre(): void {
  padMouse.recentre();
  link.send({ type: "recentre" });
}
$("btn-recentre").onclick = recentre;
($("cpi") as HTMLInputElement).onchange = (e) => padMouse.setCpi(Number((e.target as HTMLInputElement).value));
document.querySelectorAll<HTMLButtonElement>("#tabs button").forEach((b) => {
  b.onclick = () => {
    state.tab = b.dataset.tab!;
    renderTeaching();
  };
});

// No-hardware mode: keys and drag set the orientation; in every mode drag on the pad slides,
// and so do the arrow keys (a keyboard-only trainee can reach every target).
const KEY_STEP_DEG = 2;
const KEY_STEP_MM = 2;
function nudge(droll: number, dpitch: number, dyaw: number): void {
  const m = state.manual;
  m.roll = Math.max(-60, Math.min(60, m.roll + droll));
  m.pitch = Math.max(-60, Math.min(60, m.pitch + dpitch));
  m.yaw = ((((m.yaw + dyaw + 180) % 360) + 360) % 360) - 180;
  queueOrient();
}
/** Slides the probe in the pad's frame (x forward = up the pad view, y right). */
function slide(dx: number, dy: number): void {
  padMouse.set(padMouse.x + dx, padMouse.y + dy);
}
const helpDialog = () => $("help-dialog") as HTMLDialogElement;
/** The help's words for the arrows and the tilt keys, in this case's directions. */
function renderHelp(): void {
  const w = state.words;
  $("help-slide").textContent = `here ${w.plus_x}, ${w.minus_x}, ${w.minus_y}, ${w.plus_y}`;
  const yaw = state.pose?.yaw_deg ?? 0;
  $("help-tilt").textContent = `as the probe points now: W ${directionWords(yaw, w)}, S ${directionWords(yaw + 180, w)}`;
}
function openHelp(): void {
  renderHelp();
  if (!helpDialog().open) helpDialog().showModal();
}
function shortcut(e: KeyboardEvent): (() => void) | undefined {
  const step = e.shiftKey ? KEY_STEP_DEG * 3 : KEY_STEP_DEG;
  const mm = e.shiftKey ? KEY_STEP_MM * 3 : KEY_STEP_MM;
  const acts: Record<string, () => void> = {
    arrowup: () => slide(mm, 0),
    arrowdown: () => slide(-mm, 0),
    arrowright: () => slide(0, mm),
    arrowleft: () => slide(0, -mm),
    a: () => nudge(-step, 0, 0),
    d: () => nudge(step, 0, 0),
    w: () => nudge(0, step, 0),
    s: () => nudge(0, -step, 0),
    q: () => nudge(0, 0, -step),
    e: () => nudge(0, 0, step),
    r: () => {
      state.manual = { roll: 0, pitch: 0, yaw: 0 };
      queueOrient();
    },
    c: recentre,
    f: () => setFreeze(!us.frozen),
    t: () => setContours(!us.showContours),
    b: () => setBox(!us.showBox),
    p: () => setPath(!state.showPath),
    l: openCases,
    "?": openHelp,
  };
  return acts[e.key.toLowerCase()];
}
window.addEventListener("keydown", (e) => {
  // Shortcuts work everywhere but in fields that take text (the CPI number). On a focused
  // <select> they are taken before the select sees them and letters do not type ahead, so
  // no key selects an option by itself (R → "replay…", N → "no hardware") and an arrow
  // never changes the choice: a select is changed through its opened list (Space, Enter or
  // Alt+↓, or the mouse).
  const t = e.target;
  if ((t instanceof HTMLInputElement && t.type !== "range") || t instanceof HTMLTextAreaElement || e.ctrlKey || e.metaKey || e.altKey)
    return;
  const act = shortcut(e);
  // no type-ahead on a focused menu at all: a letter must not pick "no hardware" either
  if (t instanceof HTMLSelectElement && (act || e.key.length === 1)) e.preventDefault();
  if (!act) return;
  if (t instanceof HTMLInputElement && e.key.startsWith("Arrow")) return; // a focused slider keeps its arrows
  e.preventDefault();
  act();
});
// After a choice the focus goes back to the page, so the next key is a shortcut again.
for (const id of ["target-select", "source-select"]) $(id).addEventListener("change", () => $(id).blur());
for (const id of ["gain", "range"]) $(id).addEventListener("pointerup", () => $(id).blur());

let drag: { x: number; y: number; mode: "slide" | "tilt" | "turn" } | null = null;
const padEl = $("pad-host");
padEl.addEventListener("pointerdown", (e) => {
  if (padMouse.locked) return;
  const mode = e.shiftKey ? "tilt" : e.altKey ? "turn" : "slide";
  drag = { x: e.clientX, y: e.clientY, mode };
  padEl.setPointerCapture(e.pointerId);
  if (mode === "slide") {
    const p = pad.toPad(e.clientX, e.clientY);
    if (p) padMouse.set(p[0], p[1]);
  }
});
padEl.addEventListener("pointermove", (e) => {
  if (!drag || padMouse.locked) return;
  const dx = e.clientX - drag.x;
  const dy = e.clientY - drag.y;
  drag.x = e.clientX;
  drag.y = e.clientY;
  if (drag.mode === "slide") {
    const p = pad.toPad(e.clientX, e.clientY);
    if (p) padMouse.set(p[0], p[1]);
  } else if (drag.mode === "tilt") {
    nudge(dx * 0.3, -dy * 0.3, 0);
  } else {
    nudge(0, 0, dx * 0.5);
  }
});
padEl.addEventListener("pointerup", () => (drag = null));
padEl.addEventListener("dblclick", () => void padMouse.lock());

// the source picker also offers the serial ports present and the recorded sessions
async function fillSources(): Promise<void> {
  try {
    const r = await fetch("api/ports");
    if (!r.ok) return;
    const { ports, recordings } = await r.json();
    const sel = $("source-select") as HTMLSelectElement;
    for (const p of ports)
      if (![...sel.options].some((o) => o.value === p.device)) sel.add(new Option(`${p.device} (${p.description})`, p.device));
    for (const name of recordings) {
      const v = `replay:${name}`;
      if (![...sel.options].some((o) => o.value === v)) sel.add(new Option(`replay ${name}`, v));
    }
  } catch {
    /* the server is not there yet: the picker keeps its fixed entries */
  }
}
link.on("open", () => void fillSources());

link.connect();
