// The page's frame decoder (web/src/net/socket.ts decodeFrame, transpiled as the page runs
// it) on messages the server's encoder (husp/server/frames.py encode_frame, run by the
// project's Python) made: the pixels, the contours' points that follow them and the Doppler
// map that ends the message each come back as sent, whatever the pixels' length (the points
// then sit off a 4-byte boundary); a message shorter than its JSON says is refused.

import { test } from "node:test";
import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { existsSync } from "node:fs";
import { join } from "node:path";
import { REPO } from "./helpers.mjs";
import { importTranspiled } from "./page-source.mjs";

const PYTHON = join(REPO, ".venv", "bin", "python");

// 7 x 5 pixels (35 bytes: the points start off a 4-byte boundary), two outlines, a map
const ENCODE = `
import sys, numpy as np
from husp.scanner.doppler import DopplerMap
from husp.server.frames import encode_frame
img = np.arange(35, dtype=np.uint8).reshape(5, 7)
contours = [
    {"name": "nerve", "kind": "nerve", "colour": "#ff0", "polylines": [[[0.1, 0.2], [6.9, 4.3], [0.1, 0.2]]]},
    {"name": "vein", "kind": "vessel", "colour": "#00f", "polylines": [[[1.0, 1.0], [2.5, -0.7]], [[3.3, 3.3], [4.0, 4.0], [5.0, 1.0]]]},
]
dmap = DopplerMap("colour", (1, 1, 4, 3), (0.0, 0.0, 1.0, 1.0),
                  np.array([[-3, 0, 5], [127, -127, 1]], np.int8),
                  np.array([[9, 8, 7], [6, 5, 4]], np.uint8), 30.0, 0.0)
sys.stdout.buffer.write(encode_frame({"type": "frame", "seq": 1, "contours": contours}, img, "raw", dmap))
`;

function encoded() {
  assert.ok(existsSync(PYTHON), `${PYTHON} missing: run make setup`);
  const r = spawnSync(PYTHON, ["-c", ENCODE], { cwd: REPO, maxBuffer: 1 << 20 });
  assert.equal(r.status, 0, String(r.stderr));
  const b = r.stdout;
  return b.buffer.slice(b.byteOffset, b.byteOffset + b.length);
}

test("pixels, contours' points and the Doppler map come back as the server sent them", async () => {
  const { decodeFrame } = await importTranspiled("net/socket.ts");
  const f = decodeFrame(encoded());
  assert.deepEqual(
    [...f.pixels],
    Array.from({ length: 35 }, (_, i) => i),
  );
  assert.deepEqual(f.meta.contours, [
    {
      name: "nerve",
      kind: "nerve",
      colour: "#ff0",
      polylines: [
        [
          [0.1, 0.2],
          [6.9, 4.3],
          [0.1, 0.2],
        ],
      ],
    },
    {
      name: "vein",
      kind: "vessel",
      colour: "#00f",
      polylines: [
        [
          [1, 1],
          [2.5, -0.7],
        ],
        [
          [3.3, 3.3],
          [4, 4],
          [5, 1],
        ],
      ],
    },
  ]);
  assert.deepEqual([...f.doppler.velocity], [-3, 0, 5, 127, -127, 1]);
  assert.deepEqual([...f.doppler.power], [9, 8, 7, 6, 5, 4]);
});

test("a message shorter than its contours' points is refused, not misread", async () => {
  const { decodeFrame } = await importTranspiled("net/socket.ts");
  const buf = encoded();
  const n = new DataView(buf).getUint32(4, true);
  const warn = console.warn;
  const said = [];
  console.warn = (m) => said.push(m);
  try {
    assert.equal(decodeFrame(buf.slice(0, 8 + n + 4)), null);
  } finally {
    console.warn = warn;
  }
  assert.match(said.join(" "), /overrun/);
});
