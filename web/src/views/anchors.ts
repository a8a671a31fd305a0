// Where each body region lies on the body model (web/public/models/body.glb: metres, y up,
// the figure faces +z, its left side on +x). A region's anchor gives the skin point under
// the pad's centre and the model-frame directions of the case's ANATOMICAL axes — the frame
// the bundled phantoms are built in (husp/phantom/anatomy.py): x across the limb (radial ->
// ulnar at the wrist, lateral -> medial at the thigh), y along the limb (proximal ->
// distal), z into the skin. Positions come from the MakeHuman joint helpers of base.obj
// (elbow, hand, upper leg, knee: scripts/make_body_model.py --joints prints them) for the
// LEFT side; `right` mirrors them in x.

import type { RegionAnchor } from "./body3d";

type V = [number, number, number];

const sub = (a: V, b: V): V => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a: V, b: V): V => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a: V, k: number): V => [a[0] * k, a[1] * k, a[2] * k];
const dot = (a: V, b: V) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const norm = (v: V): V => scale(v, 1 / Math.hypot(...v));
const cross = (a: V, b: V): V => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
/** v without its component along unit u, normalised */
const ortho = (v: V, u: V): V => norm(sub(v, scale(u, dot(v, u))));

/** y along the limb; z into the skin (made orthogonal to y); x = y × z (right-handed). */
function limb(skin: V, alongDistal: V, intoSkin: V, camera: V): RegionAnchor {
  const y = norm(alongDistal);
  const z = ortho(intoSkin, y);
  const x = cross(y, z);
  return { position: skin, axes: [x, y, z], camera };
}

// MakeHuman joint centres (left side), metres
const L_ELBOW: V = [0.313, 0.349, 0.013];
const L_WRIST: V = [0.431, 0.245, 0.176];
const L_HIP: V = [0.11, 0.049, 0.012];
const L_KNEE: V = [0.158, -0.369, 0.032];

const forearm = norm(sub(L_WRIST, L_ELBOW));
// The base mesh's palms face the thighs and forward (thumbs forward): the volar skin faces
// medially and forward, so the beam goes in laterally and backward. The skin is ~2 cm from
// the forearm's axis near the wrist, ~3 cm at mid-forearm.
const volarOut: V = norm([-0.7, 0, 0.7]);
const volarIn: V = scale(volarOut, -1);
const wristSkin = add(add(L_WRIST, scale(forearm, -0.045)), scale(ortho(volarOut, forearm), 0.02));
const forearmSkin = add(add(L_ELBOW, scale(forearm, 0.11)), scale(ortho(volarOut, forearm), 0.03));
const thighAxis = norm(sub(L_KNEE, L_HIP));
const thighSkin = add(add(L_HIP, scale(thighAxis, 0.1)), [0, 0, 0.08]);

const ANCHORS: Record<string, RegionAnchor> = {
  wrist: limb(wristSkin, forearm, volarIn, add(wristSkin, [-0.12, -0.05, 0.42])),
  forearm: limb(forearmSkin, forearm, volarIn, add(forearmSkin, [-0.12, -0.05, 0.5])),
  thigh: limb(thighSkin, thighAxis, [0, 0, -1], add(thighSkin, [0.35, 0.1, 0.6])),
  groin: limb(thighSkin, thighAxis, [0, 0, -1], add(thighSkin, [0.35, 0.1, 0.6])),
  knee: limb(add(L_KNEE, [0, 0.05, 0.06]), thighAxis, [0, 0, -1], add(L_KNEE, [0.35, 0.1, 0.6])),
};
// Cases whose frame is not anatomical (an imported phantom recording): beside the body.
const ELSEWHERE: RegionAnchor = {
  position: [0.0, 0.25, 0.45],
  axes: [
    [1, 0, 0],
    [0, -1, 0],
    [0, 0, -1],
  ],
  camera: [0.4, 0.45, 1.0],
};

export function hasAnchor(region: string): boolean {
  return region.toLowerCase() in ANCHORS;
}

/** The anchor for a region and side: the left side's, mirrored in x for `right`. A mirror
 *  flips handedness, so x (across the limb) is recomputed as y × z afterwards — which also
 *  keeps "radial -> ulnar" anatomical on both sides. */
export function regionAnchor(region: string, side: string): RegionAnchor {
  const base = ANCHORS[region.toLowerCase()] ?? ELSEWHERE;
  if (side !== "right" || !(region.toLowerCase() in ANCHORS)) return base;
  const m = (v: V): V => [-v[0], v[1], v[2]];
  const y = m(base.axes[1] as V);
  const z = m(base.axes[2] as V);
  return { position: m(base.position), axes: [cross(y, z), y, z], camera: m(base.camera) };
}
