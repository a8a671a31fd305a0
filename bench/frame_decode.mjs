// The Node half of `husp bench frame_decode` (bench/frame_decode.py): a checkout's
// decodeFrame (web/src/net/socket.ts, transpiled as the page runs it) timed on one encoded
// frame. Usage: node frame_decode.mjs SOCKET_TS FRAME RUNS; prints {"times": [ms, ...],
// "contours", "points", "pixels"}.

import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { performance } from "node:perf_hooks";

// the typescript package of this checkout's web app
const require = createRequire(join(dirname(fileURLToPath(import.meta.url)), "..", "web", "package.json"));
const ts = require("typescript");

const [socketTs, framePath, runs] = process.argv.slice(2);
const js = ts.transpileModule(readFileSync(socketTs, "utf8"), {
  compilerOptions: { module: ts.ModuleKind.ES2022, target: ts.ScriptTarget.ES2022 },
}).outputText;
const { decodeFrame } = await import(`data:text/javascript;base64,${Buffer.from(js).toString("base64")}`);
const bytes = readFileSync(framePath);
const times = [];
let frame = null;
for (let i = 0; i < Number(runs); i++) {
  // each message is a fresh buffer, as the socket's are
  const buf = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
  const t0 = performance.now();
  frame = decodeFrame(buf);
  times.push(performance.now() - t0);
}
const contours = frame.meta.contours ?? [];
const points = contours.reduce((n, c) => n + c.polylines.reduce((k, l) => k + l.length, 0), 0);
console.log(JSON.stringify({ times, contours: contours.length, points, pixels: frame.pixels?.length ?? 0 }));
