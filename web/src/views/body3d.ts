// The 3D view: the body (MakeHuman-derived, translucent skin), the case's anatomy placed on
// it, and the virtual probe placed by the live pose with its image plane (textured with the
// live image), the target plane as a ghost and the path from one to the other.

import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { STATE_COLOURS } from "../aids/box";
import type { TargetState } from "../net/messages";

export interface AnatomyMesh {
  name: string;
  kind: string;
  colour: string;
  data: ArrayBuffer;
}

/** Where a body region sits on the model (metres, model frame: y up, the figure faces +z)
 *  and how the case's frame (mm: x across the pad, y along it, z into the skin) is turned
 *  onto it. Measured on web/public/models/body.glb. */
export interface RegionAnchor {
  position: [number, number, number];
  /** the case's +x, +y, +z (into the body) as model-frame directions */
  axes: [[number, number, number], [number, number, number], [number, number, number]];
  camera: [number, number, number];
}

const KIND_STYLE: Record<string, { opacity: number }> = {
  bone: { opacity: 1.0 },
  tendon: { opacity: 0.9 },
  nerve: { opacity: 0.95 },
  artery: { opacity: 0.95 },
  vein: { opacity: 0.9 },
  muscle: { opacity: 0.35 },
  fat: { opacity: 0.12 },
  skin: { opacity: 0.1 },
};

const MIN_FRAME_MS = 40;
const SOFTWARE_MIN_FRAME_MS = 250;

export class Body3DView {
  private renderer: THREE.WebGLRenderer;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private controls: OrbitControls;
  private caseGroup = new THREE.Group();
  private anatomy = new THREE.Group();
  private probe: THREE.Group;
  private plane: THREE.Mesh;
  private planeOutline: THREE.LineLoop;
  private target: THREE.LineLoop;
  private pathLine: THREE.Line;
  private texture: THREE.CanvasTexture;
  private texSize: [number, number] = [0, 0];
  private skin: THREE.Object3D | null = null;
  private dirty = true;
  ok = true;
  software = false;

  constructor(
    private host: HTMLElement,
    imageCanvas: HTMLCanvasElement,
  ) {
    let renderer: THREE.WebGLRenderer;
    try {
      renderer = new THREE.WebGLRenderer({ antialias: true, alpha: true, preserveDrawingBuffer: true });
    } catch (e) {
      this.ok = false;
      host.classList.add("no-webgl");
      host.textContent = "3D view needs WebGL, which this browser does not offer.";
      throw e;
    }
    this.renderer = renderer;
    // Without a GPU (software GL: SwiftShader, llvmpipe) every 3D frame costs the main
    // thread tens of ms: draw it smaller and less often, so the image stays live.
    const gl = renderer.getContext();
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    this.software = /swiftshader|llvmpipe|software/i.test(name);
    renderer.setPixelRatio(this.software ? 0.75 : Math.min(1.5, window.devicePixelRatio || 1));
    renderer.domElement.dataset.testid = "body3d";
    host.append(renderer.domElement);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 20);
    this.camera.position.set(0.9, 0.5, 1.6);
    this.controls = new OrbitControls(this.camera, renderer.domElement);
    this.controls.target.set(0, 0.1, 0);
    this.controls.enableDamping = true;
    this.controls.addEventListener("change", () => (this.dirty = true));

    this.scene.background = new THREE.Color(0x10161f);
    this.scene.add(new THREE.HemisphereLight(0xdde8ff, 0x303040, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, 2, 2);
    this.scene.add(sun);

    this.scene.add(this.caseGroup);
    this.caseGroup.add(this.anatomy);

    // the probe: a handle and a footprint, built in the case frame (mm), x along the footprint
    this.probe = new THREE.Group();
    const body = new THREE.Mesh(
      new THREE.BoxGeometry(40, 10, 70).translate(0, 0, -35 - 2),
      // translucent, so the image plane and the anatomy under it stay in view
      new THREE.MeshStandardMaterial({ color: 0xdfe6ee, roughness: 0.5, transparent: true, opacity: 0.45, depthWrite: false }),
    );
    const mark = new THREE.Mesh(
      new THREE.BoxGeometry(3, 11, 10).translate(-20.5, 0, -8),
      new THREE.MeshStandardMaterial({ color: 0x4a90e2 }),
    );
    this.probe.add(body, mark);
    this.caseGroup.add(this.probe);

    this.texture = new THREE.CanvasTexture(imageCanvas);
    this.texture.colorSpace = THREE.SRGBColorSpace;
    const planeGeom = new THREE.BufferGeometry();
    planeGeom.setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(12), 3));
    planeGeom.setAttribute("uv", new THREE.Float32BufferAttribute([0, 1, 1, 1, 1, 0, 0, 0], 2));
    planeGeom.setIndex([0, 1, 2, 0, 2, 3]);
    this.plane = new THREE.Mesh(
      planeGeom,
      new THREE.MeshBasicMaterial({ map: this.texture, side: THREE.DoubleSide, transparent: true, opacity: 0.9 }),
    );
    this.caseGroup.add(this.plane);
    this.planeOutline = new THREE.LineLoop(
      new THREE.BufferGeometry().setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(12), 3)),
      new THREE.LineBasicMaterial({ color: 0x7fb8ff }),
    );
    this.caseGroup.add(this.planeOutline);
    this.target = new THREE.LineLoop(
      new THREE.BufferGeometry().setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(12), 3)),
      new THREE.LineDashedMaterial({ color: 0x35d07f, dashSize: 3, gapSize: 2 }),
    );
    this.target.visible = false;
    this.caseGroup.add(this.target);
    this.pathLine = new THREE.Line(
      new THREE.BufferGeometry().setAttribute("position", new THREE.Float32BufferAttribute(new Float32Array(6), 3)),
      new THREE.LineBasicMaterial({ color: 0xf5c542 }),
    );
    this.pathLine.visible = false;
    this.caseGroup.add(this.pathLine);

    // until the first frame: the probe upright at the pad's origin, a 38 x 40 mm plane
    this.setPlane(
      [
        [0, -19, 0],
        [0, 19, 0],
        [0, 19, 40],
        [0, -19, 40],
      ],
      false,
    );

    new GLTFLoader().load(
      "models/body.glb",
      (gltf) => {
        gltf.scene.traverse((o) => {
          const m = o as THREE.Mesh;
          if (m.isMesh) {
            m.material = new THREE.MeshStandardMaterial({
              color: 0xf0c4a8,
              emissive: 0x3a2418,
              roughness: 0.7,
              transparent: true,
              opacity: 0.32,
              depthWrite: false,
            });
            m.renderOrder = 10;
          }
        });
        this.skin = gltf.scene;
        this.scene.add(gltf.scene);
        this.dirty = true;
      },
      undefined,
      (err) => console.warn("husp: body model failed to load", err),
    );

    new ResizeObserver(() => this.resize()).observe(host);
    this.resize();
    // The 3D view is context, not the latency-critical image: it redraws only when
    // something changed, at most every MIN_FRAME_MS, so a slow GPU (or software GL) never
    // holds back the ultrasound image drawn in the same animation frame.
    let last = 0;
    const loop = (t: number) => {
      this.controls.update();
      if (this.dirty && t - last >= (this.software ? SOFTWARE_MIN_FRAME_MS : MIN_FRAME_MS)) {
        this.renderer.render(this.scene, this.camera);
        this.dirty = false;
        last = t;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  private resize(): void {
    const w = Math.max(1, this.host.clientWidth);
    const h = Math.max(1, this.host.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  /** Puts the case on the body. The server's geometry is in the pad frame P (mm); the
   *  anchor is given for the case's recording frame R (anatomical axes for the bundled
   *  cases), so body <- P = body <- R (anchor, mm -> m, the pad's centre on the anchor
   *  point) · R <- P (`padToRecording`, 4x4 rows). */
  setAnchor(a: RegionAnchor, padToRecording: number[][] | null, padCentreMm: [number, number, number]): void {
    const rp = new THREE.Matrix4();
    if (padToRecording) rp.set(...(padToRecording.flat() as Parameters<THREE.Matrix4["set"]>));
    const [ax, ay, az] = a.axes.map((v) => new THREE.Vector3(...v));
    const br = new THREE.Matrix4().makeBasis(ax, ay, az);
    br.multiply(new THREE.Matrix4().makeScale(0.001, 0.001, 0.001));
    const centreR = new THREE.Vector3(...padCentreMm).applyMatrix4(rp);
    const centreBody = centreR.clone().applyMatrix4(br);
    br.setPosition(new THREE.Vector3(...a.position).sub(centreBody));
    this.caseGroup.matrixAutoUpdate = false;
    this.caseGroup.matrix.copy(br.multiply(rp));
    this.caseGroup.matrixWorldNeedsUpdate = true;
    this.camera.position.set(...a.camera);
    this.controls.target.set(...a.position);
    this.dirty = true;
  }

  lookFrom(eye: [number, number, number], at: [number, number, number]): void {
    this.camera.position.set(...eye);
    this.controls.target.set(...at);
    this.dirty = true;
  }

  /** Arrows for the anchor's axes (x red, y green, z blue; 5 cm): for placing regions. */
  showAnchorAxes(a: RegionAnchor): void {
    const o = new THREE.Vector3(...a.position);
    [0xff4040, 0x40ff40, 0x4080ff].forEach((c, i) => {
      this.scene.add(new THREE.ArrowHelper(new THREE.Vector3(...a.axes[i]), o, 0.05, c, 0.012, 0.008));
    });
    this.dirty = true;
  }

  setAnatomy(meshes: AnatomyMesh[]): void {
    for (const c of [...this.anatomy.children]) {
      this.anatomy.remove(c);
      const m = c as THREE.Mesh;
      m.geometry.dispose();
      (m.material as THREE.Material).dispose();
    }
    for (const am of meshes) {
      // without a GPU, the big translucent muscle surfaces cost the most: leave them out
      if (this.software && (am.kind === "muscle" || am.kind === "ligament")) continue;
      const geom = decodeMesh(am.data);
      const style = KIND_STYLE[am.kind] ?? { opacity: 0.6 };
      const mat = new THREE.MeshStandardMaterial({
        color: new THREE.Color(am.colour),
        roughness: 0.6,
        transparent: style.opacity < 1,
        opacity: style.opacity,
        depthWrite: style.opacity >= 0.9,
        side: style.opacity >= 0.9 ? THREE.FrontSide : THREE.DoubleSide,
      });
      const mesh = new THREE.Mesh(geom, mat);
      mesh.name = am.name;
      mesh.renderOrder = style.opacity >= 0.9 ? 0 : 5;
      this.anatomy.add(mesh);
    }
    this.dirty = true;
  }

  /** The live image plane: 4 corners in the case frame (mm), the skin edge first
   *  (top-left, top-right, bottom-right, bottom-left as the image shows them). */
  setPlane(corners: number[][], imageChanged: boolean): void {
    if (corners.length !== 4) return;
    const pos = this.plane.geometry.getAttribute("position") as THREE.BufferAttribute;
    const out = this.planeOutline.geometry.getAttribute("position") as THREE.BufferAttribute;
    corners.forEach((c, i) => {
      pos.setXYZ(i, c[0], c[1], c[2]);
      out.setXYZ(i, c[0], c[1], c[2]);
    });
    pos.needsUpdate = true;
    out.needsUpdate = true;
    this.plane.geometry.computeBoundingSphere();
    if (imageChanged) {
      const img = this.texture.image as HTMLCanvasElement;
      if (img.width !== this.texSize[0] || img.height !== this.texSize[1]) {
        // a texture keeps the size it was first uploaded with: a new size needs a new one
        const old = this.texture;
        this.texture = new THREE.CanvasTexture(img);
        this.texture.colorSpace = THREE.SRGBColorSpace;
        (this.plane.material as THREE.MeshBasicMaterial).map = this.texture;
        (this.plane.material as THREE.MeshBasicMaterial).needsUpdate = true;
        old.dispose();
        this.texSize = [img.width, img.height];
      }
      this.texture.needsUpdate = true;
    }
    // The probe stands on the skin edge, its footprint along the top of the image, its
    // handle pointing away from the depth direction.
    const tl = new THREE.Vector3(...(corners[0] as [number, number, number]));
    const tr = new THREE.Vector3(...(corners[1] as [number, number, number]));
    const bl = new THREE.Vector3(...(corners[3] as [number, number, number]));
    const x = tr.clone().sub(tl).normalize();
    const depth = bl.clone().sub(tl).normalize();
    const y = depth.clone().cross(x).normalize();
    const z = depth; // the probe's local -z is its handle: handle = -depth
    const m = new THREE.Matrix4().makeBasis(x, y, z);
    m.setPosition(tl.clone().add(tr).multiplyScalar(0.5));
    this.probe.matrixAutoUpdate = false;
    this.probe.matrix.copy(m);
    this.probe.matrixWorldNeedsUpdate = true;
    this.dirty = true;
  }

  setTarget(corners: number[][] | null, state: string, live: number[][] | null, showPath: boolean): void {
    if (!corners || corners.length !== 4) {
      this.target.visible = false;
      this.pathLine.visible = false;
      this.dirty = true;
      return;
    }
    const pos = this.target.geometry.getAttribute("position") as THREE.BufferAttribute;
    corners.forEach((c, i) => pos.setXYZ(i, c[0], c[1], c[2]));
    pos.needsUpdate = true;
    this.target.computeLineDistances();
    const colour = parseInt((STATE_COLOURS[state as TargetState["state"]] ?? "#ffffff").slice(1), 16);
    (this.target.material as THREE.LineDashedMaterial).color.setHex(colour);
    this.target.visible = true;
    if (live && showPath) {
      const mid = (q: number[][]) => [(q[0][0] + q[1][0]) / 2, (q[0][1] + q[1][1]) / 2, (q[0][2] + q[1][2]) / 2];
      const a = mid(live);
      const b = mid(corners);
      const lp = this.pathLine.geometry.getAttribute("position") as THREE.BufferAttribute;
      lp.setXYZ(0, a[0], a[1], a[2]);
      lp.setXYZ(1, b[0], b[1], b[2]);
      lp.needsUpdate = true;
      (this.pathLine.material as THREE.LineBasicMaterial).color.setHex(colour);
      this.pathLine.visible = true;
    } else {
      this.pathLine.visible = false;
    }
    this.dirty = true;
  }

  setSkinVisible(v: boolean): void {
    if (this.skin) this.skin.visible = v;
    this.dirty = true;
  }
}

/** The server's mesh: uint32 nverts, uint32 ntris, float32 xyz[nverts], uint32 ijk[ntris]
 *  (little-endian, case frame in mm). */
export function decodeMesh(buf: ArrayBuffer): THREE.BufferGeometry {
  const head = new Uint32Array(buf, 0, 2);
  const nv = head[0];
  const nt = head[1];
  const pos = new Float32Array(buf, 8, nv * 3);
  const idx = new Uint32Array(buf, 8 + nv * 12, nt * 3);
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  g.setIndex(new THREE.BufferAttribute(idx, 1));
  g.computeVertexNormals();
  return g;
}
