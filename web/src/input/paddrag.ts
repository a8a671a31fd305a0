// Pointer on the pad view (while the mouse is not captured): a click or drag places the probe
// there; Shift + drag tilts and rocks, Alt + drag turns; a double click captures the mouse.

import type { PadMouse } from "./padmouse";
import type { PadView } from "../views/pad";

export function listenPadDrag(
  el: HTMLElement,
  pad: PadView,
  mouse: PadMouse,
  nudge: (droll: number, dpitch: number, dyaw: number) => void,
): void {
  let drag: { x: number; y: number; mode: "slide" | "tilt" | "turn" } | null = null;
  const place = (e: PointerEvent): void => {
    const p = pad.toPad(e.clientX, e.clientY);
    if (p) mouse.set(p[0], p[1]);
  };
  el.addEventListener("pointerdown", (e) => {
    if (mouse.locked) return;
    const mode = e.shiftKey ? "tilt" : e.altKey ? "turn" : "slide";
    drag = { x: e.clientX, y: e.clientY, mode };
    el.setPointerCapture(e.pointerId);
    if (mode === "slide") place(e);
  });
  el.addEventListener("pointermove", (e) => {
    if (!drag || mouse.locked) return;
    const dx = e.clientX - drag.x;
    const dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.mode === "slide") place(e);
    else if (drag.mode === "tilt") nudge(dx * 0.3, -dy * 0.3, 0);
    else nudge(0, 0, dx * 0.5);
  });
  el.addEventListener("pointerup", () => (drag = null));
  el.addEventListener("dblclick", () => void mouse.lock());
}
