"""The case library as the server sees it: the cases in a folder, loaded on first use
through `husp.cases.load_case`, each with its image engine, target check and 3D meshes.

Everything sent to the page for the 3D view (anatomy meshes, image planes) is in the case's
PAD frame P (mm; x forward, y right, z into the skin; docs/case-format.md §2), so the page
only needs to know where the pad lies on the body (web/src/views/anchors.ts).
"""

import logging
import struct
import threading
from pathlib import Path

import numpy as np

from husp.rotations import wrap_deg

log = logging.getLogger("husp.server.library")

#: target states of husp.cases.engine.check_target -> the colour of the box on the image
BOX_COLOUR = {"at": "green", "close": "yellow", "far": "red"}
MESH_MAX_VOXELS = 56**3  # label volumes are downsampled to about this before marching cubes
MESH_SKIP_KINDS = {"skin", "fat"}  # sheets over the whole case: the body model shows the skin


class LiveCase:
    """One loaded case and the engine that renders it."""

    def __init__(self, case) -> None:
        from husp.cases.engine import ImageEngine

        self.case = case
        self.root = Path(case.path) if case.path else None
        self.engine = ImageEngine(case)
        self._meshes: dict[str, bytes] | None = None
        self._mesh_lock = threading.Lock()
        self.p_from_r = self.engine.recording_to_pad
        self.required = {n for t in case.targets for n in t.required_structures}

    @property
    def id(self) -> str:
        return self.case.id

    def summary(self) -> dict:
        c = self.case
        return {
            "id": c.id,
            "title": c.title,
            "body_region": c.body_region,
            "side": c.side,
            "description": c.description,
            "targets": len(c.targets),
        }

    def describe(self) -> dict:
        c = self.case
        return {
            **self.summary(),
            "pad": {
                "x_range_mm": list(c.pad.x_range_mm),
                "y_range_mm": list(c.pad.y_range_mm),
                "pad_to_recording": np.asarray(c.pad.pad_to_recording).round(6).tolist(),
                "axis_words": c.pad.axis_words,  # None: the page's generic words
            },
            "probe": {
                "width_mm": c.probe.width_mm,
                "depth_mm": c.probe.depth_mm,
                "mm_per_px": c.probe.mm_per_px,
            },
            "image_source": self.engine_source(),
            "structures": [
                {"name": s.name, "kind": s.kind, "colour": s.colour, "description": s.description}
                for s in c.structures
            ],
            "targets": [{**t.as_dict(), "plane": self.plane(t.pose)} for t in c.targets],
            "teaching": {
                "anatomy": c.teaching.anatomy,
                "reading": c.teaching.reading,
                "mistakes": c.teaching.mistakes,
            },
        }

    def engine_source(self) -> str:
        return self.engine.source

    def plane(self, pose, rendered=None) -> list[list[float]]:
        """The image plane's corners in the pad frame (mm): top-left, top-right (the skin
        line), bottom-right, bottom-left, as the image shows them. With `rendered`, the
        plane of the image actually shown (a nearest frame has its own)."""
        if rendered is not None:
            h, w = rendered.pixels.shape
            m = self.engine.recording_to_pad @ rendered.image_to_recording
        else:
            w, h = self.engine.width_px, self.engine.height_px
            m = self.engine.recording_to_pad @ self.engine.plane(pose)
        px = np.array([[0, 0, 0, 1], [w - 1, 0, 0, 1], [w - 1, h - 1, 0, 1], [0, h - 1, 0, 1]])
        return (m @ px.T).T[:, :3].round(3).tolist()

    def frame(self, pose, contours: bool, target_id: str | None = None) -> tuple[np.ndarray, dict]:
        """The image at `pose` (a husp.server.pose.Pose) and its metadata for the page."""
        from husp.cases.geometry import ProbePose

        pp = ProbePose(pose.x_mm, pose.y_mm, pose.roll_deg, pose.pitch_deg, pose.yaw_deg)
        img = self.engine.render(pp)
        # Tracing every outline is the costly part of a frame: all of them only when the page
        # shows them; otherwise just the targets' required structures (for the box, and for
        # green, which needs them in view).
        outlines = self.engine.contours(pp, img) if contours else self._required_outlines(img)
        meta: dict = {
            "spacing_mm": [img.mm_per_px, img.mm_per_px],
            "depth_mm": img.depth_mm,
            "width_mm": img.width_mm,
            "source": img.source,
            "frame_index": img.frame_index,
            "plane": self.plane(pp, img),
        }
        if contours:
            meta["contours"] = [
                {
                    "name": c.structure,
                    "kind": c.kind,
                    "color": c.colour,
                    "paths": [np.asarray(p).round(1).tolist() for p in c.polylines],
                }
                for c in outlines
            ]
        meta["target"] = self.target_state(pp, outlines, target_id)
        return img.pixels, meta

    def _required_outlines(self, img) -> list:
        """Outlines of the structures some target requires, in the image shown."""
        from husp.cases.contours import trace_labels
        from husp.cases.reslice import reslice

        case = self.case
        if not self.required:
            return []
        if case.labels is None or (img.source == "frame" and case.polygons is not None):
            return [c for c in self.engine.contours(None, img) if c.structure in self.required]
        h, w = img.pixels.shape
        lab = reslice(case.labels, img.image_to_recording, w, h, order=0)
        return trace_labels(lab, [s for s in case.structures if s.name in self.required])

    def target_state(self, pp, outlines: list, target_id: str | None) -> dict | None:
        """The box: the chosen target's state (or the nearest target's), and what remains."""
        targets = self.case.targets
        if not targets:
            return None
        chosen = [t for t in targets if t.id == target_id] or targets
        best = None
        for t in chosen:
            res = self.engine.check_target(pp, t, outlines)
            rank = (res.distance_mm / t.tolerance_mm) + (res.angle_deg / t.tolerance_deg)
            if best is None or rank < best[0]:
                best = (rank, t, res)
        _, t, res = best
        box = None
        for c in outlines:
            if c.structure not in t.required_structures:
                continue
            for path in c.polylines:
                p = np.asarray(path)
                lo, hi = p.min(axis=0), p.max(axis=0)
                b = [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]
                box = b if box is None else [
                    min(box[0], b[0]), min(box[1], b[1]), max(box[2], b[2]), max(box[3], b[3])
                ]  # fmt: skip
        if box is not None:  # a margin around the structure, as the original box had
            m = 3.0 / self.case.probe.mm_per_px
            box = [round(box[0] - m, 1), round(box[1] - m, 1), round(box[2] + m, 1),
                   round(box[3] + m, 1)]  # fmt: skip
        tp = t.pose
        return {
            "id": t.id,
            "name": t.title,
            "state": BOX_COLOUR[res.state],
            "distance_mm": round(float(res.distance_mm), 2),
            "angle_deg": round(float(res.angle_deg), 2),
            "tolerance": {"position_mm": t.tolerance_mm, "angle_deg": t.tolerance_deg},
            "structures_missing": list(res.missing),
            "delta": {
                "x_mm": round(tp.x_mm - pp.x_mm, 2),
                "y_mm": round(tp.y_mm - pp.y_mm, 2),
                "roll_deg": round(tp.roll_deg - pp.roll_deg, 2),
                "pitch_deg": round(tp.pitch_deg - pp.pitch_deg, 2),
                "yaw_deg": round(wrap_deg(tp.yaw_deg - pp.yaw_deg), 2),
            },
            "box": box,
            "plane": self.plane(tp),
        }

    # --- 3D anatomy ---------------------------------------------------------------

    def anatomy_index(self) -> dict:
        meshes = self._anatomy()
        return {
            "frame": "pad",
            "units": "mm",
            "meshes": [
                {"name": s.name, "kind": s.kind, "colour": s.colour, "url": f"anatomy/{i}.bin"}
                for i, s in enumerate(self.case.structures)
                if s.name in meshes
            ],
        }

    def anatomy_mesh(self, key: str) -> bytes | None:
        meshes = self._anatomy()
        try:
            s = self.case.structures[int(key)]
        except (ValueError, IndexError):
            return None
        return meshes.get(s.name)

    def _anatomy(self) -> dict[str, bytes]:
        with self._mesh_lock:
            if self._meshes is None:
                self._meshes = self._build_meshes()
            return self._meshes

    def _build_meshes(self) -> dict[str, bytes]:
        """Marching-cubes surfaces of each labelled structure, in the pad frame (mm)."""
        labels = self.case.labels
        if labels is None:
            return {}
        from skimage.measure import marching_cubes

        data = np.asarray(labels.data)
        step = max(1, int(np.ceil((data.size / MESH_MAX_VOXELS) ** (1 / 3))))
        sub = data[::step, ::step, ::step]
        to_r = labels.index_to_recording()
        to_p = self.p_from_r @ to_r
        out = {}
        for s in self.case.structures:
            if s.label is None or s.kind in MESH_SKIP_KINDS:
                continue
            mask = sub == s.label
            if mask.sum() < 8:
                continue
            # pad by one voxel so surfaces touching the volume's edge are closed
            m = np.pad(mask, 1).astype(np.float32)
            try:
                verts, faces, _, _ = marching_cubes(m, 0.5)
            except (ValueError, RuntimeError) as e:
                log.warning("%s: no surface for %s (%s)", self.id, s.name, e)
                continue
            idx = (verts - 1.0) * step
            pts = (to_p[:3, :3] @ idx.T).T + to_p[:3, 3]
            # faces are wound for the index frame; flip when the grid is left-handed in P
            if np.linalg.det(to_p[:3, :3]) < 0:
                faces = faces[:, ::-1]
            out[s.name] = encode_mesh(pts, faces)
        log.info("%s: %d anatomy meshes (label grid step %d)", self.id, len(out), step)
        return out


def encode_mesh(verts: np.ndarray, faces: np.ndarray) -> bytes:
    """uint32 nverts, uint32 ntris, float32 xyz * nverts, uint32 ijk * ntris (LE)."""
    v = np.ascontiguousarray(verts, dtype="<f4")
    f = np.ascontiguousarray(faces, dtype="<u4")
    return struct.pack("<II", len(v), len(f)) + v.tobytes() + f.tobytes()


class CaseLibrary:
    """The cases under one folder (each a sub-folder or archive with a case.json)."""

    def __init__(self, root: Path | None) -> None:
        self.root = Path(root) if root else None
        self._paths: dict[str, Path] = {}
        self._loaded: dict[str, LiveCase] = {}
        self._summaries: dict[str, dict] = {}
        self._lock = threading.Lock()
        self.errors: dict[str, str] = {}
        self.scan()

    def scan(self) -> None:
        self._paths.clear()
        if self.root is None or not self.root.is_dir():
            return
        import json

        for p in sorted(self.root.iterdir()):
            manifest = p / "case.json"
            if p.is_dir() and manifest.is_file():
                try:
                    m = json.loads(manifest.read_text())
                    case_id = str(m["id"])
                except (OSError, ValueError, KeyError, TypeError) as e:
                    self.errors[p.name] = f"case.json unreadable: {e}"
                    log.warning("%s: case.json unreadable: %s", p, e)
                    continue
                self._paths[case_id] = p
                self._summaries[case_id] = {
                    "id": case_id,
                    "title": str(m.get("title", case_id)),
                    "body_region": str(m.get("body_region", "")),
                    "side": str(m.get("side", "")),
                    "description": str(m.get("description", "")),
                    "targets": len(m.get("targets", []) or []),
                }

    def ids(self) -> list[str]:
        return list(self._paths)

    def summaries(self) -> list[dict]:
        return [self._summaries[i] for i in self._paths]

    def get(self, case_id: str) -> LiveCase:
        with self._lock:
            live = self._loaded.get(case_id)
            if live is None:
                from husp.cases import load_case

                live = LiveCase(load_case(self._paths[case_id]))
                self._loaded[case_id] = live
            return live
