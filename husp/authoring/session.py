"""One case being edited: its base (image data, pad, probe), its document, the operations
an author applies, undo/redo, and validation with the case loader's messages.

Every operation is a dict {"op": NAME, ...} (OPS below, docs/authoring.md lists them): the
server passes the page's JSON through unchanged. An operation with bad arguments raises
EditError and changes nothing; one that makes the case invalid is applied (an author types
through invalid states) and the loader's message is shown next to the field until fixed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from husp.authoring.document import build_case, check, document_of
from husp.authoring.keyframes import contours_at
from husp.cases.engine import ImageEngine
from husp.cases.errors import CaseError
from husp.cases.format import STRUCTURE_KINDS, Case, Target
from husp.cases.geometry import ProbePose
from husp.rotations import matrix_to_euler_zyx

MAX_HISTORY = 200
POSE_KEYS = ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg")
DEFAULT_TOLERANCE_MM = 5.0
DEFAULT_TOLERANCE_DEG = 10.0
#: contour colours offered for new structures, in turn
PALETTE = ("#ffd166", "#06d6a0", "#ef476f", "#118ab2", "#f78c6b", "#b388eb", "#83d483")
_COLOUR_RE = re.compile(r"^#[0-9a-fA-F]{6}$")


class EditError(ValueError):
    """An operation the studio cannot apply (unknown structure, bad argument, ...)."""


@dataclass
class Snapshot:
    doc: dict
    base: Case


@dataclass
class EditSession:
    base: Case
    doc: dict
    #: the library entry this case was opened from (None: imported, not saved yet)
    source: Path | None = None
    version: int = 0
    undo_stack: list[Snapshot] = field(default_factory=list)
    redo_stack: list[Snapshot] = field(default_factory=list)
    saved_doc: dict | None = None
    _frames_engine: tuple | None = field(default=None, repr=False)
    _reslice_engine: tuple | None = field(default=None, repr=False)

    @classmethod
    def of(cls, case: Case, source: Path | None = None) -> EditSession:
        version = int(((case.provenance or {}).get("authoring") or {}).get("version") or 0)
        doc = document_of(case)
        return cls(case, doc, source, version, saved_doc=copy.deepcopy(doc) if source else None)

    # --- history ----------------------------------------------------------------------

    def apply(self, op: dict) -> None:
        if not isinstance(op, dict) or not isinstance(op.get("op"), str):
            raise EditError("an operation is an object with an 'op' name")
        fn = OPS.get(op["op"])
        if fn is None:
            raise EditError(f"unknown operation {op['op']!r} (known: {', '.join(sorted(OPS))})")
        doc = copy.deepcopy(self.doc)
        base = fn(self, doc, op)  # raises EditError before anything is kept
        self.undo_stack.append(Snapshot(self.doc, self.base))
        del self.undo_stack[:-MAX_HISTORY]
        self.redo_stack.clear()
        self.doc = doc
        if base is not None:
            self.base = base

    def undo(self) -> bool:
        if not self.undo_stack:
            return False
        self.redo_stack.append(Snapshot(self.doc, self.base))
        s = self.undo_stack.pop()
        self.doc, self.base = s.doc, s.base
        return True

    def redo(self) -> bool:
        if not self.redo_stack:
            return False
        self.undo_stack.append(Snapshot(self.doc, self.base))
        s = self.redo_stack.pop()
        self.doc, self.base = s.doc, s.base
        return True

    # --- what the page sees -------------------------------------------------------------

    def problems(self) -> list[dict]:
        """The loader's message for the document as it stands ([] when it is a valid case),
        as {file, field, message}."""
        try:
            check(self.doc, self.base)
        except CaseError as e:
            return [{"file": e.file, "field": e.field, "message": e.message, "text": str(e)}]
        return []

    def build(self) -> Case:
        return build_case(self.doc, self.base, self.version + 1)

    def contours_on(self, frame: int) -> dict[str, list]:
        """Every structure's polylines on one frame (keyframe or interpolated), and whether
        it is a keyframe there."""
        out = {}
        for name, keys in self.doc["keyframes"].items():
            ik = {int(f): v for f, v in keys.items()}
            lines = contours_at(ik, frame)
            if lines:
                out[name] = {
                    "polylines": [np.round(line, 2).tolist() for line in lines],
                    "keyframe": frame in ik,
                }
        return out

    @property
    def dirty(self) -> bool:
        return self.doc != self.saved_doc

    def _engine(self) -> ImageEngine:
        """The trainee's image engine on the frames (what they show where), once per base."""
        if self.base.frames is None:
            raise EditError("this case has no frames")
        if self._frames_engine is None or self._frames_engine[0] is not self.base:
            self._frames_engine = (self.base, ImageEngine(self.base, source="frame"))
        return self._frames_engine[1]

    def reslice(self, pose: ProbePose) -> np.ndarray:
        """The volume resliced at `pose` (the trainee's reslice image there); EditError for a
        case without a volume."""
        if self.base.volume is None:
            raise EditError("this case has no volume to reslice")
        if self._reslice_engine is None or self._reslice_engine[0] is not self.base:
            self._reslice_engine = (self.base, ImageEngine(self.base, source="reslice"))
        return self._reslice_engine[1].render(pose).pixels

    def sweep(self) -> list[list[float]]:
        """Each frame's recorded pose on the pad, [x_mm, y_mm, yaw_deg] (the pad shows the
        sweep)."""
        if self.base.frames is None:
            return []
        e = self._engine()
        yaws = [matrix_to_euler_zyx(r)[2] for r in e.frame_rotations]
        return [
            [round(float(p[0]), 2), round(float(p[1]), 2), round(y, 2)]
            for p, y in zip(e.frame_positions, yaws, strict=True)
        ]

    def frame_pose(self, n: int) -> ProbePose:
        """The pose on the pad that frame n was recorded at."""
        frames = self.base.frames
        if frames is None or not 0 <= n < frames.count:
            raise EditError(f"no frame {n}")
        p = self._engine().frame_pose(n)
        return ProbePose(*(round(float(getattr(p, k)), 3) for k in POSE_KEYS))


# --- the operations: each edits `doc` in place (a copy), may return a new base -------------


def _arg(op: dict, key: str, kinds, required: bool = True, default=None):
    if key not in op or op[key] is None:
        if required:
            raise EditError(f"{op['op']}: '{key}' is required")
        return default
    v = op[key]
    if isinstance(v, bool) and bool not in (kinds if isinstance(kinds, tuple) else (kinds,)):
        raise EditError(f"{op['op']}: '{key}' has the wrong type")
    if not isinstance(v, kinds):
        raise EditError(f"{op['op']}: '{key}' has the wrong type")
    if isinstance(v, float) and not math.isfinite(v):
        raise EditError(f"{op['op']}: '{key}' must be finite")
    return v


def _index(op: dict, key: str, items: list) -> int:
    i = _arg(op, key, int)
    if not 0 <= i < len(items):
        raise EditError(f"{op['op']}: no {key.removesuffix('_index')} number {i}")
    return i


def _structure(doc: dict, op: dict) -> str:
    name = _arg(op, "structure", str)
    if name not in {s["name"] for s in doc["structures"]}:
        raise EditError(f"{op['op']}: no structure {name!r}")
    return name


def _frame(session: EditSession, op: dict) -> int:
    n = _arg(op, "frame", int)
    count = session.base.frames.count if session.base.frames is not None else 0
    if not 0 <= n < count:
        raise EditError(f"{op['op']}: frame {n} is not one of the case's {count} frames")
    return n


def op_set(session, doc, op):
    """set: a header field (id, title, description, body_region, side) to a string."""
    key = _arg(op, "field", str)
    if key not in ("id", "title", "description", "body_region", "side"):
        raise EditError(f"set: unknown field {key!r}")
    doc[key] = _arg(op, "value", str, required=False, default="")


def op_set_teaching(session, doc, op):
    key = _arg(op, "key", str)
    if key not in doc["teaching"]:
        raise EditError(f"set_teaching: unknown text {key!r} (anatomy, reading, mistakes)")
    doc["teaching"][key] = _arg(op, "text", str, required=False, default="")


def op_add_structure(session, doc, op):
    names = {s["name"] for s in doc["structures"]}
    name = _arg(op, "name", str, required=False) or _new_name("structure", names)
    if name in names:
        raise EditError(f"add_structure: there is already a structure {name!r}")
    kind = _arg(op, "kind", str, required=False, default="other")
    colour = (
        _arg(op, "colour", str, required=False) or PALETTE[len(doc["structures"]) % len(PALETTE)]
    )
    doc["structures"].append({"name": name, "kind": kind, "colour": colour, "description": ""})
    doc["keyframes"].setdefault(name, {})


def _new_name(stem: str, taken: set[str]) -> str:
    n = 1
    while f"{stem} {n}" in taken:
        n += 1
    return f"{stem} {n}"


def op_update_structure(session, doc, op):
    """Rename (the contours and the targets' required structures follow), change the kind,
    colour or description."""
    i = _index(op, "index", doc["structures"])
    s = doc["structures"][i]
    if "name" in op:
        new = _arg(op, "name", str)
        old = s["name"]
        if new != old:
            if new in {x["name"] for x in doc["structures"]}:
                raise EditError(f"rename: there is already a structure {new!r}")
            doc["keyframes"][new] = doc["keyframes"].pop(old, {})
            for t in doc["targets"]:
                req = t.get("required_structures") or []
                t["required_structures"] = [new if r == old else r for r in req]
            s["name"] = new
    for key in ("kind", "colour", "description"):
        if key in op:
            s[key] = _arg(op, key, str)


def op_remove_structure(session, doc, op):
    i = _index(op, "index", doc["structures"])
    name = doc["structures"].pop(i)["name"]
    doc["keyframes"].pop(name, None)
    for t in doc["targets"]:
        t["required_structures"] = [r for r in t.get("required_structures") or [] if r != name]


def op_add_target(session, doc, op):
    """A target at a pose given, at the live probe pose (the server puts it in as `pose`),
    or at the pose a frame was recorded at (`frame`)."""
    if op.get("frame") is not None:
        pose = session.frame_pose(_frame(session, op)).as_dict()
    else:
        pose = _pose(op)
    ids = {t["id"] for t in doc["targets"]}
    n = len(doc["targets"]) + 1
    while f"target-{n}" in ids:
        n += 1
    doc["targets"].append(
        {
            "id": f"target-{n}",
            "title": _arg(op, "title", str, required=False) or f"Target {n}",
            "description": "",
            "pose": pose,
            "tolerance_mm": DEFAULT_TOLERANCE_MM,
            "tolerance_deg": DEFAULT_TOLERANCE_DEG,
            "required_structures": [],
        }
    )


def _pose(op: dict) -> dict:
    p = _arg(op, "pose", dict)
    out = {}
    for k in ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg"):
        v = p.get(k, 0.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise EditError(f"{op['op']}: pose.{k} must be a finite number")
        out[k] = round(float(v), 3)
    return out


def op_update_target(session, doc, op):
    """title, description, tolerance_mm, tolerance_deg (numbers, or null while the field is
    empty: the loader then says what is missing), required_structures, pose, or a new pose
    from the live probe / a frame."""
    i = _index(op, "index", doc["targets"])
    t = doc["targets"][i]
    for key in ("title", "description"):
        if key in op:
            t[key] = _arg(op, key, str)
    for key in ("tolerance_mm", "tolerance_deg"):
        if key in op:
            v = op[key]
            if v is not None and (
                isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
            ):
                raise EditError(f"update_target: {key} must be a number")
            if v is None:
                t.pop(key, None)
            else:
                t[key] = v
    if "required_structures" in op:
        req = _arg(op, "required_structures", list)
        if not all(isinstance(r, str) for r in req):
            raise EditError("update_target: required_structures must be names")
        t["required_structures"] = list(dict.fromkeys(req))
    if op.get("frame") is not None:
        t["pose"] = session.frame_pose(_frame(session, op)).as_dict()
    elif "pose" in op:
        t["pose"] = _pose(op)


def op_remove_target(session, doc, op):
    doc["targets"].pop(_index(op, "index", doc["targets"]))


def _polylines(op: dict) -> list:
    lines = _arg(op, "polylines", list)
    out = []
    for line in lines:
        a = np.asarray(line, dtype=object)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2:
            raise EditError(f"{op['op']}: a polyline is a list of at least two [col, row]")
        try:
            a = a.astype(float)
        except (TypeError, ValueError):
            raise EditError(f"{op['op']}: a polyline's points must be numbers") from None
        if not np.all(np.isfinite(a)):
            raise EditError(f"{op['op']}: a polyline's points must be finite")
        out.append(np.round(a, 2).tolist())
    return out


def op_set_keyframe(session, doc, op):
    """The polylines of a structure on a frame (drawn or edited on the page) become a
    keyframe; an empty list removes the keyframe."""
    name, n = _structure(doc, op), _frame(session, op)
    lines = _polylines(op)
    frames = session.base.frames
    for line in lines:
        a = np.asarray(line)
        if (
            (a < -0.5).any()
            or (a[:, 0] > frames.width - 0.5).any()
            or (a[:, 1] > frames.height - 0.5).any()
        ):
            raise EditError(
                f"set_keyframe: a point lies outside the {frames.width}x{frames.height} px frame"
            )
    keys = doc["keyframes"].setdefault(name, {})
    if lines:
        keys[str(n)] = lines
    else:
        keys.pop(str(n), None)


def op_copy_forward(session, doc, op):
    """The structure's contour on this frame (keyframe or interpolated) copied as keyframes
    onto the next `count` frames (default 1)."""
    name, n = _structure(doc, op), _frame(session, op)
    count = _arg(op, "count", int, required=False, default=1)
    keys = doc["keyframes"].setdefault(name, {})
    lines = contours_at({int(f): v for f, v in keys.items()}, n)
    if not lines:
        raise EditError(f"copy_forward: {name!r} has no contour on frame {n}")
    last = min(session.base.frames.count - 1, n + max(1, count))
    for f in range(n + 1, last + 1):
        keys[str(f)] = [np.round(line, 2).tolist() for line in lines]


def op_place_on_body(session, doc, op):
    """The recording put on the body (husp.cases.placement.place_on_body): the pad gets
    anatomical axes, the targets turn with it; region, side and the pad's words follow."""
    from husp.cases.placement import place_on_body

    region = _arg(op, "region", str)
    side = _arg(op, "side", str)
    sweep = _arg(op, "sweep", str)
    # the targets are the document's: they go through the placement with the case
    targets = [
        Target(str(i), "", ProbePose(**{k: float(t["pose"].get(k, 0.0)) for k in POSE_KEYS}), 1, 1)
        for i, t in enumerate(doc["targets"])
    ]
    try:
        base = place_on_body(
            dataclasses.replace(session.base, targets=targets), region, side, sweep
        )
    except (CaseError, ValueError) as e:
        raise EditError(f"place on body: {e}") from None
    for t, moved in zip(doc["targets"], base.targets, strict=True):
        t["pose"] = {k: round(float(getattr(moved.pose, k)), 3) for k in POSE_KEYS}
    doc["body_region"], doc["side"] = base.body_region, base.side
    doc["axis_words"] = dict(base.pad.axis_words) if base.pad.axis_words else None
    return dataclasses.replace(base, targets=session.base.targets)


def op_crop(session, doc, op):
    """The frames cut to a box (husp.cases.crop; `box` [x0, y0, x1, y1] px, or none for the
    content box found in the images): the keyframes move with the image."""
    from husp.cases.crop import content_box, crop_case

    if session.base.frames is None:
        raise EditError("crop: the case has no frames")
    box = op.get("box")
    if box is None:
        box = content_box(session.base)
    if not (
        isinstance(box, list | tuple) and len(box) == 4 and all(isinstance(v, int) for v in box)
    ):
        raise EditError("crop: box must be [x0, y0, x1, y1] whole pixels")
    x0, y0 = int(box[0]), int(box[1])
    try:
        base = crop_case(session.base, tuple(int(v) for v in box))
    except (CaseError, ValueError) as e:
        raise EditError(f"crop: {e}") from None
    for keys in doc["keyframes"].values():
        for f, lines in keys.items():
            keys[f] = [[[p[0] - x0, p[1] - y0] for p in line] for line in lines]
    return base


#: every operation by name (docs/authoring.md, "Operations")
OPS = {
    "set": op_set,
    "set_teaching": op_set_teaching,
    "add_structure": op_add_structure,
    "update_structure": op_update_structure,
    "remove_structure": op_remove_structure,
    "add_target": op_add_target,
    "update_target": op_update_target,
    "remove_target": op_remove_target,
    "set_keyframe": op_set_keyframe,
    "copy_forward": op_copy_forward,
    "place_on_body": op_place_on_body,
    "crop": op_crop,
}

__all__ = ["OPS", "STRUCTURE_KINDS", "EditError", "EditSession"]
