// A recording that cannot be written says so on the page (issue 15, D2): the real server with
// a recordings "folder" that is a regular file, so the recorder's file cannot be created.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { launch } from "./browser.mjs";
import { SHOTS, ensureCases, startServer } from "./helpers.mjs";

let server;
let browser;
let page;
let tmp;
const logs = [];

before(async () => {
  tmp = mkdtempSync(join(tmpdir(), "husp-rec-"));
  const notAFolder = join(tmp, "recordings");
  writeFileSync(notAFolder, "a file where the recordings folder should be\n");
  server = await startServer({ probe: "none", cases: ensureCases(), logs, args: ["--recordings", notAFolder] });
  browser = await launch({ width: 1280, height: 800 });
  page = browser.page;
  page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  await page.goto(`${server.base}/#case=wrist-carpal-tunnel`);
  await page.waitForFunction(() => window.husp.framesDrawn > 0, null, { timeout: 30000 });
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.stop();
  if (tmp) rmSync(tmp, { recursive: true, force: true });
  if (process.exitCode) console.log(logs.join(""));
});

test("a recording that cannot start says why beside the Rec button, and the page goes on", async () => {
  assert.ok(await page.isHidden("[data-testid=rec-note]"), "a note before any recording");
  await page.click("#btn-record");
  await page.waitForSelector("[data-testid=rec-note]:not(.hidden)", { timeout: 5000 });
  assert.match(await page.textContent("[data-testid=rec-note]"), /cannot record: the recordings folder is not a folder/i);
  assert.ok(!(await page.evaluate(() => document.querySelector("#btn-record").classList.contains("rec"))), "shown as recording");
  const n = await page.evaluate(() => window.husp.framesDrawn);
  await page.keyboard.press("ArrowUp"); // the probe still moves: frames keep coming
  await page.waitForFunction((n) => window.husp.framesDrawn > n, n, { timeout: 10000 });
  await page.screenshot({ path: join(SHOTS, "30-recording-failed.png") });
});
