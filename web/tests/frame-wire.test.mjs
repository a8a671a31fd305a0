// A frame's way from the server to the canvas (docs/app.md "Timing"), in Debian's Chromium
// (headless) against the real server with the virtual probe (the real huspd over its chip
// emulator): the page's WebSocket carries the frames uncompressed (the server declines the
// permessage-deflate Chromium offers: deflating and inflating each 433 kB frame was 11 ms of
// its way), and with contours on their points come after the pixels as binary, decoded by
// the page into the outlines it draws, the pixels untouched. A screenshot with the contours:
// web/test-artifacts/frame-wire.png.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { join } from "node:path";
import { SHOTS, until } from "./helpers.mjs";
import { openServedPage } from "./served-page.mjs";

const CASE = "femoral-triangle-sax";
let app;
let page;

before(async () => {
  app = await openServedPage({
    server: { probe: "virtual" },
    width: 1280,
    height: 800,
    path: `/?3d=off#case=${CASE}`,
    ready: (id) => window.husp.info?.id === id && window.husp.framesDrawn >= 1,
    arg: CASE,
    timeout: 60000,
  });
  ({ page } = app);
});

after(() => app?.close());

test("the page's socket is not deflated", async () => {
  // a socket opened as the page's own (socket.ts): what Chromium and the server agreed on
  const extensions = await page.evaluate(
    () =>
      new Promise((ok, fail) => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        ws.onopen = () => {
          ok(ws.extensions);
          ws.close();
        };
        ws.onerror = () => fail(new Error("the socket did not open"));
      }),
  );
  assert.equal(extensions, "", `extensions negotiated: ${extensions}`);
});

test("contours come as binary points after the pixels and are drawn", async () => {
  await page.click("[data-testid=contours]");
  const got = await until(
    "a frame with contours",
    () =>
      page.evaluate(() => {
        const f = window.huspUs.last;
        if (!f?.meta.contours?.length) return null;
        return {
          width: f.meta.width,
          height: f.meta.height,
          pixels: f.pixels?.length ?? -1,
          contours: f.meta.contours.map((c) => ({ name: c.name, keys: Object.keys(c).sort(), polylines: c.polylines })),
        };
      }),
    60000,
  );
  // the pixels are the image's alone: the points were cut off their end
  assert.equal(got.pixels, got.width * got.height);
  for (const c of got.contours) {
    assert.deepEqual(c.keys, ["colour", "kind", "name", "polylines"], c.name);
    assert.ok(c.polylines.length > 0 && c.polylines.every((l) => l.length >= 2), c.name);
    for (const [col, row] of c.polylines.flat()) {
      // on the image (the tracer's outlines lie within it) and on the server's 0.1 px grid
      assert.ok(col >= -1 && col <= got.width && row >= -1 && row <= got.height, `${c.name}: ${col}, ${row}`);
      assert.ok(Math.abs(col * 10 - Math.round(col * 10)) < 1e-6 && Math.abs(row * 10 - Math.round(row * 10)) < 1e-6);
    }
    // a traced outline is closed: its first point repeated at its end
    for (const l of c.polylines) assert.deepEqual(l[0], l[l.length - 1], c.name);
  }
  await page.screenshot({ path: join(SHOTS, "frame-wire.png") });
});
