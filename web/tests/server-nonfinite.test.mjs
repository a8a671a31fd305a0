// NaN from the probe must not blank the page: the server sends only finite numbers (JSON
// has no NaN; the browser's JSON.parse throws on the whole message). A probe on a
// pseudo-terminal (tests/fixtures/nan_probe.py) announces itself with a NaN sample rate;
// the page's status bar must show it, and "Probe disconnected" when it is unplugged.

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { launch } from "./browser.mjs";
import { freePort, until } from "./helpers.mjs";

const WEB = resolve(dirname(fileURLToPath(import.meta.url)), "..");
const REPO = resolve(WEB, "..");
const PY = join(REPO, ".venv", "bin", "python");
const HUSP = join(REPO, ".venv", "bin", "husp");

let tmp, probe, server, browser, page, base;
const logs = [];

function lineFrom(proc, want) {
  return new Promise((ok, fail) => {
    let buf = "";
    proc.stdout.on("data", (d) => {
      buf += String(d);
      if (buf.includes(want)) ok();
    });
    proc.once("exit", (code) => fail(new Error(`exited (${code}) before "${want}"`)));
  });
}

before(async () => {
  if (!existsSync(HUSP)) throw new Error(`${HUSP} missing: run make setup`);
  tmp = mkdtempSync(join(tmpdir(), "husp-nonfinite-"));
  const link = join(tmp, "probe");
  probe = spawn(PY, [join(WEB, "tests", "fixtures", "nan_probe.py"), link], {
    stdio: ["pipe", "pipe", "pipe"],
  });
  probe.stderr.on("data", (d) => logs.push(`probe: ${d}`));
  await lineFrom(probe, "ready");
  const port = await freePort();
  base = `http://127.0.0.1:${port}`;
  server = spawn(HUSP, ["serve", "--probe", link, "--port", String(port), "--cases", tmp, "--recordings", tmp], {
    stdio: ["ignore", "pipe", "pipe"],
  });
  server.stdout.on("data", (d) => logs.push(String(d)));
  server.stderr.on("data", (d) => logs.push(String(d)));
  await until("the server and the probe", async () => {
    try {
      const r = await fetch(`${base}/api/status`);
      return (await r.json()).source.state === "connected";
    } catch {
      return false;
    }
  });
  browser = await launch({ width: 1200, height: 800 });
  page = browser.page;
  page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  page.on("console", (m) => logs.push(`console: ${m.text()}`));
});

after(async () => {
  if (browser) await browser.close();
  for (const p of [server, probe]) {
    if (p && p.exitCode === null) {
      p.kill("SIGTERM");
      await new Promise((r) => p.once("exit", r));
    }
  }
  if (tmp) rmSync(tmp, { recursive: true, force: true });
  if (process.exitCode) console.log(logs.join(""));
});

test("a HELLO with a NaN sample rate: the status bar shows the probe, then its unplugging", async () => {
  await page.goto(base + "/?3d=off");
  await page.waitForFunction(() => /nan-probe/.test(document.querySelector("[data-testid=source-status]")?.textContent ?? ""), null, {
    timeout: 20000,
  });
  assert.match(await page.textContent("[data-testid=source-status]"), /Hz/);
  assert.ok(await page.$("[data-testid=banner].hidden"), "the banner shows while the probe is connected");
  // the server's answer is strict JSON, what the page parses: the rate is unknown (null)
  const text = await (await fetch(`${base}/api/status`)).text();
  assert.doesNotMatch(text, /NaN|Infinity/);
  assert.equal(JSON.parse(text).source.probe.sample_rate_hz, null);

  probe.stdin.write("unplug\n");
  await page.waitForSelector("[data-testid=banner]:not(.hidden)", { timeout: 10000 });
  assert.match(await page.textContent("[data-testid=banner]"), /Probe disconnected/);
  assert.match(await page.textContent("[data-testid=source-status]"), /disconnected/);
  assert.ok(!logs.some((l) => l.startsWith("pageerror")), logs.filter((l) => l.startsWith("pageerror")).join("\n"));
});
