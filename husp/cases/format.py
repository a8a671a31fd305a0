"""The case format (docs/case-format.md is the contract): load, validate, save.

A case is a directory (or a .zip / .tar / .tar.gz of one) holding ``case.json`` and the
files it names. ``load_case`` validates every field and every file before it returns, so a
case is either loaded whole or not at all (CaseError naming file and field).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from husp.cases.errors import CaseError
from husp.cases.files import (
    ARCHIVE_ERRORS,
    MAX_FILE_BYTES,
    MAX_JSON_BYTES,
    MAX_NPZ_MEMBERS,
    MAX_TEXT_BYTES,
    STEP,
    CaseFiles,
    check_relpath,
    open_case_files,
)
from husp.cases.geometry import ProbePose
from husp.cases.volume import Volume, read_nrrd_member, write_nrrd_volume

FORMAT_VERSION = 1
MANIFEST = "case.json"
MAX_LABEL = 2**31 - 1
STRUCTURE_KINDS = (
    "skin",
    "fat",
    "muscle",
    "tendon",
    "ligament",
    "nerve",
    "artery",
    "vein",
    "bone",
    "cartilage",
    "fluid",
    "other",
)
SIDES = ("left", "right", "none")
_ID_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")
_COLOUR_RE = re.compile(r"^#[0-9a-fA-F]{6}$")


@dataclass
class Frames:
    """Tagged frames: images in MF orientation and where each lies in the recording frame."""

    pixels: np.ndarray  # (N, H, W) uint8; row 0 at the skin, columns along probe +y
    image_to_recording: np.ndarray  # (N, 4, 4): pixel (col, row, 0, 1) -> recording mm
    timestamps_s: np.ndarray | None = None  # (N,)
    source_index: np.ndarray | None = None  # (N,) frame number in the original recording

    @property
    def count(self) -> int:
        return int(self.pixels.shape[0])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def width(self) -> int:
        return int(self.pixels.shape[2])


@dataclass
class PadMapping:
    """How the pad stands for the skin: T_R<-P and the pad's usable rectangle."""

    pad_to_recording: np.ndarray  # (4, 4) rigid
    x_range_mm: tuple[float, float]
    y_range_mm: tuple[float, float]
    #: the body's directions for the pad's +x, -x, +y, -y (AXIS_WORDS), e.g. "proximally";
    #: None: the app says forward / back / to the right / to the left
    axis_words: dict[str, str] | None = None


AXIS_WORDS = ("plus_x", "minus_x", "plus_y", "minus_y")


def _axis_words(pad_f: _Fields) -> dict[str, str] | None:
    """pad.axis_words: optional; if given, all four words, each a short non-empty string."""
    w = pad_f.obj_("axis_words", required=False)
    if w is None:
        return None
    extra = sorted(set(w.obj) - set(AXIS_WORDS))
    if extra:
        raise w.err(extra[0], f"unknown key (allowed: {', '.join(AXIS_WORDS)})")
    words = {k: w.str(k) for k in AXIS_WORDS}
    for k, v in words.items():
        if len(v) > 60 or not v.isprintable():
            raise w.err(k, "must be a short phrase (at most 60 printable characters)")
    return words


@dataclass
class ProbeGeometry:
    """The linear probe's image: width and depth (mm) and the rendered pixel size."""

    width_mm: float
    depth_mm: float
    mm_per_px: float

    @property
    def width_px(self) -> int:
        return int(round(self.width_mm / self.mm_per_px)) + 1

    @property
    def height_px(self) -> int:
        return int(round(self.depth_mm / self.mm_per_px)) + 1


@dataclass
class Structure:
    name: str
    kind: str
    colour: str  # "#rrggbb"
    label: int | None = None  # value in the label volume
    description: str = ""


@dataclass
class Target:
    id: str
    title: str
    pose: ProbePose
    tolerance_mm: float
    tolerance_deg: float
    required_structures: list[str] = field(default_factory=list)
    description: str = ""

    def as_dict(self) -> dict:
        """The target as case.json writes it (and the server sends it)."""
        return {
            "id": self.id,
            "title": self.title,
            "description": self.description,
            "pose": self.pose.as_dict(),
            "tolerance_mm": self.tolerance_mm,
            "tolerance_deg": self.tolerance_deg,
            "required_structures": list(self.required_structures),
        }


@dataclass
class Teaching:
    anatomy: str
    reading: str
    mistakes: str


@dataclass
class Fibres:
    """Fibre directions of anisotropic tissue (case-format.md §5a): `direction` (nx, ny, nz, 3)
    int8, unit vectors x127 in the recording frame (sign free: a fibre is an axis), zero
    where the tissue is not fibrous; voxel (i, j, k) is at `index_to_recording @ (i, j, k, 1)`.
    `dynamic_range_db` is the dB span of the volume's grey levels 0..255 (so that a change of
    echo amplitude can be turned into grey levels)."""

    direction: np.ndarray
    index_to_recording: np.ndarray
    dynamic_range_db: float = 60.0

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.direction.shape[:3])


@dataclass
class Case:
    id: str
    title: str
    body_region: str
    side: str
    pad: PadMapping
    probe: ProbeGeometry
    structures: list[Structure]
    targets: list[Target]
    teaching: Teaching
    frames: Frames | None = None
    volume: Volume | None = None
    labels: Volume | None = None
    polygons: dict[int, dict[str, list[np.ndarray]]] | None = None  # frame -> name -> lines
    fibres: Fibres | None = None  # optional: fibre directions for anisotropy (reslice)
    preferred_source: str = "reslice"  # 'frame' | 'reslice'
    description: str = ""
    provenance: dict = field(default_factory=dict)
    path: Path | None = None

    def structure(self, name: str) -> Structure:
        for s in self.structures:
            if s.name == name:
                return s
        raise KeyError(name)

    def summary(self) -> str:
        lines = [f"case {self.id!r}: {self.title}", f"  region: {self.body_region} ({self.side})"]
        if self.frames is not None:
            f = self.frames
            lines.append(f"  frames: {f.count} x {f.height}x{f.width} px")
        if self.volume is not None:
            v = self.volume
            lines.append(
                f"  volume: {v.shape} voxels at {'x'.join(f'{s:g}' for s in v.spacing)} mm"
            )
        if self.labels is not None:
            lines.append(f"  labels: {self.labels.shape}, values {sorted(_label_values(self))}")
        lines.append(
            f"  probe: {self.probe.width_mm:g} x {self.probe.depth_mm:g} mm at "
            f"{self.probe.mm_per_px:g} mm/px; source preferred: {self.preferred_source}"
        )
        lines.append(
            "  structures: " + (", ".join(f"{s.name} ({s.kind})" for s in self.structures) or "-")
        )
        for t in self.targets:
            lines.append(
                f"  target {t.id}: {t.title} at x={t.pose.x_mm:g} y={t.pose.y_mm:g} mm "
                f"yaw={t.pose.yaw_deg:g} deg (±{t.tolerance_mm:g} mm, ±{t.tolerance_deg:g} deg)"
            )
        return "\n".join(lines)


def _label_values(case: Case) -> set[int]:
    return {int(v) for v in np.unique(case.labels.data)} if case.labels is not None else set()


# ---------------------------------------------------------------------------- loading


def _finite(v: int | float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer too large for a float
        return False


class _Fields:
    """Typed access to a JSON object that raises CaseError naming the field path."""

    def __init__(self, file: str, obj, path: str = ""):
        self.file, self.obj, self.path = file, obj, path
        if not isinstance(obj, dict):
            raise CaseError(file, path or "(top level)", "must be an object")

    def _name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.obj and self.obj[key] is not None

    def err(self, key: str, message: str) -> CaseError:
        return CaseError(self.file, self._name(key), message)

    def get(self, key: str, required: bool = True, default=None):
        if key not in self.obj or self.obj[key] is None:
            if required:
                raise self.err(key, "is required")
            return default
        return self.obj[key]

    def str(self, key: str, required: bool = True, default: str = "") -> str:
        v = self.get(key, required, default)
        if not isinstance(v, str):
            raise self.err(key, "must be a string")
        if not _is_text(v):
            raise self.err(key, "must be text (a \\u escape of a lone surrogate is not)")
        if required and not v.strip():
            raise self.err(key, "must not be empty")
        return v

    def num(self, key: str, required: bool = True, default: float = 0.0, positive=False):
        v = self.get(key, required, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise self.err(key, "must be a finite number")
        if positive and v <= 0:
            raise self.err(key, "must be > 0")
        return float(v)

    def obj_(self, key: str, required: bool = True) -> _Fields | None:
        v = self.get(key, required)
        return None if v is None else _Fields(self.file, v, self._name(key))

    def list(self, key: str, required: bool = True) -> list:
        v = self.get(key, required, [])
        if not isinstance(v, list):
            raise self.err(key, "must be a list")
        return v

    def child(self, key: str, index: int) -> _Fields:
        return _Fields(self.file, self.obj[key][index], f"{self._name(key)}[{index}]")


def _is_text(v: str) -> bool:
    try:
        v.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _numbers(v) -> np.ndarray | None:
    """A JSON list (of lists) of numbers as a float array, or None when it is not one
    (strings, booleans, ragged lists, integers too large for a float are not)."""
    try:
        a = np.asarray(v)
    except (ValueError, TypeError, OverflowError, RecursionError):
        return None
    if a.dtype.kind not in "iuf":
        return None
    return a.astype(float)


def _matrix4(f: _Fields, key: str) -> np.ndarray:
    v = f.get(key)
    m = _numbers(v)
    if m is None:
        raise f.err(key, "must be a 4x4 matrix of numbers (list of 4 rows)")
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise f.err(key, "must be a 4x4 matrix of finite numbers (list of 4 rows)")
    if not np.allclose(m[3], [0, 0, 0, 1]):
        raise f.err(key, "last row must be [0, 0, 0, 1]")
    r = m[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0:
        raise f.err(key, "must be rigid (rotation part orthonormal, det +1)")
    return m


def _range(f: _Fields, key: str) -> tuple[float, float]:
    v = f.get(key)
    if (
        not isinstance(v, list)
        or len(v) != 2
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(_finite(x) for x in v)
        or not v[0] < v[1]
    ):
        raise f.err(key, "must be [min, max] with min < max (mm)")
    return float(v[0]), float(v[1])


def _pose(f: _Fields) -> ProbePose:
    return ProbePose(
        x_mm=f.num("x_mm"),
        y_mm=f.num("y_mm"),
        roll_deg=f.num("roll_deg", required=False),
        pitch_deg=f.num("pitch_deg", required=False),
        yaw_deg=f.num("yaw_deg", required=False),
    )


def _member(files: CaseFiles, f: _Fields, key: str, required: bool = True) -> str | None:
    """A file named by the manifest: relative, inside the case, a regular file."""
    rel = f.str(key, required=required, default="") if required or f.has(key) else ""
    if not rel:
        return None
    clean = check_relpath(rel)
    if clean is None:
        raise f.err(key, f"must be a path relative to the case directory, got {rel!r}")
    problem = files.problem(clean)
    if problem == "not found in the case":
        raise f.err(key, f"file {rel!r} not found in the case")
    if problem is not None:
        raise f.err(key, f"file {rel!r} {problem}")
    return clean


def load_case(path: str | Path) -> Case:
    """Load and validate a case directory or archive (.zip, .tar, .tar.gz, .tgz).

    The case is untrusted input (docs/case-format.md §9): whatever its files hold, this
    returns a Case or raises CaseError, reads nothing outside the case and stays within
    the size limits of husp.cases.files."""
    return _load(Path(path), data=True)


def load_manifest(path: str | Path) -> Case:
    """The case without its image data: case.json and the teaching texts validated, every
    named file checked to be a regular file of the case, but frames, volumes, labels,
    polygons and fibres not read (they are None). Cheap: what a library lists."""
    return _load(Path(path), data=False)


def _load(path: Path, data: bool) -> Case:
    try:
        with open_case_files(path) as files:
            case = _load_files(files, path, data)
    except MemoryError:
        raise CaseError(str(path), None, "too large to load in memory") from None
    case.path = path
    return case


def _parse_json(text: bytes, file: str):
    """Strict JSON: UTF-8, no NaN/Infinity, no number too large for a float, bounded nesting."""

    def constant(name):
        raise ValueError(f"{name} is not allowed")

    def number(s):
        v = float(s)
        if not math.isfinite(v):
            raise ValueError(f"number {s[:20]} is too large")
        return v

    try:
        return json.loads(text.decode("utf-8"), parse_constant=constant, parse_float=number)
    except RecursionError:
        raise CaseError(file, None, "not valid JSON: nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, UnicodeDecodeError, too many int digits
        raise CaseError(file, None, f"not valid JSON: {e}") from None


def _load_files(files: CaseFiles, shown: Path, data: bool = True) -> Case:
    problem = files.problem(MANIFEST)
    if problem == "not found in the case":
        raise CaseError(str(shown / MANIFEST), None, "not found: a case needs a case.json")
    if problem is not None:
        raise CaseError(MANIFEST, None, problem)
    raw = _parse_json(files.read(MANIFEST, MAX_TEXT_BYTES), MANIFEST)
    m = _Fields(MANIFEST, raw)

    version = m.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise m.err("format_version", "must be an integer")
    if version > FORMAT_VERSION or version < 1:
        raise m.err(
            "format_version", f"{version} is not supported (this reader: 1..{FORMAT_VERSION})"
        )

    case_id = m.str("id")
    if not _ID_RE.fullmatch(case_id) or len(case_id) > 200:
        raise m.err("id", "must be lower-case letters, digits, '_', '-', '.'")
    side = m.str("side")
    if side not in SIDES:
        raise m.err("side", f"must be one of {', '.join(SIDES)}")

    pad_f = m.obj_("pad")
    pad = PadMapping(
        pad_to_recording=_matrix4(pad_f, "pad_to_recording"),
        x_range_mm=_range(pad_f, "x_range_mm"),
        y_range_mm=_range(pad_f, "y_range_mm"),
        axis_words=_axis_words(pad_f),
    )
    probe_f = m.obj_("probe")
    probe = ProbeGeometry(
        width_mm=probe_f.num("width_mm", positive=True),
        depth_mm=probe_f.num("depth_mm", positive=True),
        mm_per_px=probe_f.num("mm_per_px", positive=True),
    )
    # compared as floats first: a tiny mm_per_px must not overflow int(round(...))
    if probe.width_mm / probe.mm_per_px > 4095 or probe.depth_mm / probe.mm_per_px > 4095:
        raise probe_f.err("mm_per_px", "gives an image larger than 4096 px")

    src = m.obj_("image_source")
    frames_path = _member(files, src, "frames", required=False)
    volume_path = _member(files, src, "volume", required=False)
    labels_path = _member(files, src, "labels", required=False)
    polygons_path = _member(files, src, "polygons", required=False)
    fibres_path = _member(files, src, "fibres", required=False)
    if frames_path is None and volume_path is None:
        raise src.err("frames", "a case needs frames, a volume, or both")
    preferred = src.str("preferred", required=False, default="")
    if not preferred:
        preferred = "reslice" if volume_path is not None else "frame"
    if preferred not in ("frame", "reslice"):
        raise src.err("preferred", "must be 'frame' or 'reslice'")
    if preferred == "reslice" and volume_path is None:
        raise src.err("preferred", "'reslice' needs a volume")
    if preferred == "frame" and frames_path is None:
        raise src.err("preferred", "'frame' needs frames")

    if fibres_path is not None and labels_path is None:
        raise src.err("fibres", "needs image_source.labels (which pixels are fibrous)")
    frames = volume = labels = fibres = None
    if data:
        frames = _read_frames(files, frames_path) if frames_path else None
        volume = read_nrrd_member(files, volume_path) if volume_path else None
        labels = read_nrrd_member(files, labels_path) if labels_path else None
        if labels is not None and not np.issubdtype(labels.data.dtype, np.integer):
            raise CaseError(labels_path, "type", "a label volume must hold integers")
        fibres = _read_fibres(files, fibres_path) if fibres_path else None

    structures = []
    names = set()
    for i in range(len(m.list("structures"))):
        s = m.child("structures", i)
        name = s.str("name")
        if name in names:
            raise s.err("name", f"duplicate structure name {name!r}")
        names.add(name)
        kind = s.str("kind")
        if kind not in STRUCTURE_KINDS:
            raise s.err("kind", f"must be one of {', '.join(STRUCTURE_KINDS)}")
        colour = s.str("colour")
        if not _COLOUR_RE.match(colour):
            raise s.err("colour", "must be '#rrggbb'")
        label = s.get("label", required=False)
        if label is not None:
            if isinstance(label, bool) or not isinstance(label, int) or not 0 < label <= MAX_LABEL:
                raise s.err("label", f"must be an integer 1 .. {MAX_LABEL} (0 is background)")
            if labels_path is None:
                raise s.err("label", "needs image_source.labels (a label volume)")
            if labels is not None and label > np.iinfo(labels.data.dtype).max:
                raise s.err("label", f"does not fit the label volume's {labels.data.dtype}")
            if any(x.label == label for x in structures):
                raise s.err("label", f"label {label} is used by two structures")
        structures.append(
            Structure(name, kind, colour, label, s.str("description", required=False))
        )

    polygons = None
    if data and polygons_path:
        polygons = _read_polygons(files, polygons_path, names, frames)

    targets = []
    ids = set()
    for i in range(len(m.list("targets"))):
        t = m.child("targets", i)
        tid = t.str("id")
        if tid in ids:
            raise t.err("id", f"duplicate target id {tid!r}")
        ids.add(tid)
        req = t.list("required_structures", required=False)
        for j, n in enumerate(req):
            if not isinstance(n, str) or n not in names:
                raise CaseError(
                    MANIFEST,
                    f"{t.path}.required_structures[{j}]",
                    f"unknown structure {n!r}",
                )
        pose = _pose(t.obj_("pose"))
        targets.append(
            Target(
                id=tid,
                title=t.str("title"),
                pose=pose,
                tolerance_mm=t.num("tolerance_mm", positive=True),
                tolerance_deg=t.num("tolerance_deg", positive=True),
                required_structures=list(req),
                description=t.str("description", required=False),
            )
        )

    te = m.obj_("teaching")
    teaching = Teaching(
        anatomy=_read_text(files, te, "anatomy"),
        reading=_read_text(files, te, "reading"),
        mistakes=_read_text(files, te, "mistakes"),
    )

    prov = m.get("provenance", required=False, default={})
    if not isinstance(prov, dict):
        raise m.err("provenance", "must be an object")

    return Case(
        id=case_id,
        title=m.str("title"),
        body_region=m.str("body_region"),
        side=side,
        pad=pad,
        probe=probe,
        structures=structures,
        targets=targets,
        teaching=teaching,
        frames=frames,
        volume=volume,
        labels=labels,
        polygons=polygons,
        fibres=fibres,
        preferred_source=preferred,
        description=m.str("description", required=False),
        provenance=prov,
        path=shown,
    )


def _read_text(files: CaseFiles, f: _Fields, key: str) -> str:
    rel = _member(files, f, key)
    try:
        text = files.read(rel, MAX_TEXT_BYTES).decode("utf-8")
    except UnicodeDecodeError as e:
        raise f.err(key, f"{rel} is not UTF-8 text") from e
    if not text.strip():
        raise f.err(key, f"{rel} is empty")
    return text


def _read_npz(
    files: CaseFiles, rel: str, what: str, required: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """The arrays of a case's .npz archive, with the required keys present. Read by this
    function, not np.load: each member's .npy header is checked against the member's size
    before anything is allocated, and only plain numeric arrays are accepted."""
    data = files.read(rel, MAX_FILE_BYTES)
    arrays: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            infos = [i for i in z.infolist() if i.filename.endswith(".npy")]
            if len(infos) > MAX_NPZ_MEMBERS:
                raise CaseError(rel, None, f"more than {MAX_NPZ_MEMBERS} arrays")
            for info in infos:
                key = info.filename[: -len(".npy")]
                if info.flag_bits & 0x1:
                    raise CaseError(rel, key, "is encrypted")
                if info.file_size > MAX_FILE_BYTES:
                    raise CaseError(rel, key, f"over the limit of {MAX_FILE_BYTES} bytes")
                with z.open(info) as f:
                    arrays[key] = _read_npy(f, info.file_size, rel, key)
    except ARCHIVE_ERRORS as e:
        raise CaseError(rel, None, f"cannot read {what} archive: {e}") from None
    for key in required:
        if key not in arrays:
            raise CaseError(rel, key, "is required")
    return arrays


def _read_npy(f, size: int, rel: str, key: str) -> np.ndarray:
    fmt = np.lib.format
    try:
        version = fmt.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(f)
        else:
            raise CaseError(rel, key, f".npy version {version} is not supported")
    except Exception as e:  # numpy parses the header with ast and tokenize: many kinds
        raise CaseError(rel, key, f"not a .npy array: {e}") from None
    if dtype.hasobject or dtype.kind not in "biuf" or dtype.fields is not None:
        raise CaseError(rel, key, f"must be a plain numeric array, got {dtype}")
    count = math.prod(shape)
    nbytes = count * dtype.itemsize
    if nbytes != size - f.tell():
        raise CaseError(rel, key, f"its header says {nbytes} bytes, it holds {size - f.tell()}")
    buf = np.empty(nbytes, np.uint8)  # not zeroed: no long hold of the GIL
    view, got = memoryview(buf), 0
    while got < nbytes:  # in pieces: a worker thread reading it leaves the event loop be
        n = f.readinto(view[got : got + STEP])
        if not n:
            raise CaseError(rel, key, "truncated")
        got += n
    return buf.view(dtype).reshape(shape, order="F" if fortran else "C")


def _read_frames(files: CaseFiles, rel: str) -> Frames:
    name = rel
    arrays = _read_npz(files, rel, "frames", ("pixels", "image_to_recording"))
    px = arrays["pixels"]
    if px.dtype != np.uint8 or px.ndim != 3 or min(px.shape) < 1:
        raise CaseError(name, "pixels", f"must be uint8 (N, H, W), got {px.dtype} {px.shape}")
    n = px.shape[0]
    m = np.asarray(arrays["image_to_recording"])
    if m.shape != (n, 4, 4) or not np.issubdtype(m.dtype, np.floating):
        raise CaseError(name, "image_to_recording", f"must be float (N={n}, 4, 4), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise CaseError(name, "image_to_recording", "must be finite")
    cu, cv = m[:, :3, 0], m[:, :3, 1]
    nu, nv = np.linalg.norm(cu, axis=1), np.linalg.norm(cv, axis=1)
    bad = np.flatnonzero((nu <= 0) | (nv <= 0))
    if bad.size:
        raise CaseError(name, f"image_to_recording[{bad[0]}]", "zero pixel spacing")
    cos = np.abs(np.sum(cu * cv, axis=1)) / (nu * nv)
    bad = np.flatnonzero(cos > 0.2)  # calibrations carry some shear (PLUS: ~3°)
    if bad.size:
        raise CaseError(
            name, f"image_to_recording[{bad[0]}]", "column and row axes more than 12° off square"
        )
    ts = arrays.get("timestamps_s")
    if ts is not None and (
        ts.shape != (n,) or ts.dtype.kind not in "iuf" or not np.all(np.isfinite(ts))
    ):
        raise CaseError(name, "timestamps_s", f"must be (N={n},) finite")
    si = arrays.get("source_index")
    if si is not None and (si.shape != (n,) or not np.issubdtype(si.dtype, np.integer)):
        raise CaseError(name, "source_index", f"must be integer (N={n},)")
    return Frames(px, m.astype(float), ts, si)


def _read_fibres(files: CaseFiles, rel: str) -> Fibres:
    name = rel
    arrays = _read_npz(files, rel, "fibres", ("direction", "index_to_recording"))
    d = arrays["direction"]
    if d.dtype != np.int8 or d.ndim != 4 or d.shape[3] != 3 or min(d.shape) < 1:
        raise CaseError(name, "direction", f"must be int8 (nx, ny, nz, 3), got {d.dtype} {d.shape}")
    m = np.asarray(arrays["index_to_recording"])
    if m.shape != (4, 4) or not np.issubdtype(m.dtype, np.floating) or not np.all(np.isfinite(m)):
        raise CaseError(name, "index_to_recording", "must be a finite float 4x4")
    if not np.allclose(m[3], [0, 0, 0, 1]) or abs(np.linalg.det(m[:3, :3])) < 1e-9:
        raise CaseError(name, "index_to_recording", "must be affine and invertible")
    dr = arrays.get("dynamic_range_db", np.array(60.0))
    if dr.shape != () or dr.dtype.kind not in "iuf" or not np.isfinite(dr) or float(dr) <= 0:
        raise CaseError(name, "dynamic_range_db", "must be a number > 0")
    return Fibres(d, m.astype(float), float(dr))


def _read_polygons(files: CaseFiles, rel: str, names: set[str], frames: Frames | None):
    name = rel
    if frames is None:
        raise CaseError(name, None, "per-frame polygons need image_source.frames")
    raw = _parse_json(files.read(rel, MAX_JSON_BYTES), name)
    if not isinstance(raw, dict) or not isinstance(raw.get("frames"), dict):
        raise CaseError(name, "frames", "must be an object {frame index: {structure: lines}}")
    out: dict[int, dict[str, list[np.ndarray]]] = {}
    for key, per in raw["frames"].items():
        if not re.fullmatch(r"[0-9]{1,12}", key) or int(key) >= frames.count:
            raise CaseError(name, f"frames.{key}", f"must be a frame index < {frames.count}")
        if not isinstance(per, dict):
            raise CaseError(name, f"frames.{key}", "must be an object {structure: lines}")
        out[int(key)] = {}
        for sname, lines in per.items():
            if sname not in names:
                raise CaseError(name, f"frames.{key}.{sname}", "unknown structure")
            arrs = []
            for li, line in enumerate(lines if isinstance(lines, list) else [None]):
                a = _numbers(line)
                if a is None:
                    a = np.zeros((0,))
                if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2 or not np.all(np.isfinite(a)):
                    raise CaseError(
                        name, f"frames.{key}.{sname}[{li}]", "must be a list of >= 2 [col, row]"
                    )
                arrs.append(a)
            out[int(key)][sname] = arrs
    return out


# ---------------------------------------------------------------------------- saving


def save_case(case: Case, out_dir: str | Path, overwrite: bool = False) -> Path:
    """Write `case` as a case directory (validated by loading it back before it is moved into
    place, so a failed save leaves no half-written case)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not overwrite and any(out_dir.iterdir()):
        raise CaseError(str(out_dir), None, "exists and is not empty (use overwrite)")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        # mkdtemp makes the folder 0700; a published case is as readable as any new
        # folder would be (the umask's choice), so the app and other users can read it
        tmp.chmod(0o777 & ~_umask())
        _write_dir(case, tmp)
        load_case(tmp)  # never publish a case we cannot read back
        if out_dir.exists():
            shutil.rmtree(out_dir)
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def _umask() -> int:
    """The process umask, read without changing it where Linux tells it (os.umask can only
    be read by setting it, which would race with other threads creating files)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def case_manifest(case: Case) -> dict:
    """The case.json content for `case` (file names as save_case writes them)."""
    src: dict = {"preferred": case.preferred_source}
    if case.frames is not None:
        src["frames"] = "frames.npz"
    if case.volume is not None:
        src["volume"] = "volume.nrrd"
    if case.labels is not None:
        src["labels"] = "labels.nrrd"
    if case.polygons is not None:
        src["polygons"] = "polygons.json"
    if case.fibres is not None:
        src["fibres"] = "fibres.npz"
    return {
        "format_version": FORMAT_VERSION,
        "id": case.id,
        "title": case.title,
        "description": case.description,
        "body_region": case.body_region,
        "side": case.side,
        "pad": {
            "pad_to_recording": np.asarray(case.pad.pad_to_recording).round(9).tolist(),
            "x_range_mm": list(case.pad.x_range_mm),
            "y_range_mm": list(case.pad.y_range_mm),
            **({"axis_words": dict(case.pad.axis_words)} if case.pad.axis_words else {}),
        },
        "probe": {
            "width_mm": case.probe.width_mm,
            "depth_mm": case.probe.depth_mm,
            "mm_per_px": case.probe.mm_per_px,
        },
        "image_source": src,
        "structures": [
            {
                k: v
                for k, v in {
                    "name": s.name,
                    "kind": s.kind,
                    "colour": s.colour,
                    "label": s.label,
                    "description": s.description or None,
                }.items()
                if v is not None
            }
            for s in case.structures
        ],
        "targets": [t.as_dict() for t in case.targets],
        "teaching": {
            "anatomy": "teaching/anatomy.md",
            "reading": "teaching/reading.md",
            "mistakes": "teaching/mistakes.md",
        },
        "provenance": case.provenance,
    }


def _write_dir(case: Case, d: Path) -> None:
    (d / "teaching").mkdir(parents=True, exist_ok=True)
    for key in ("anatomy", "reading", "mistakes"):
        (d / "teaching" / f"{key}.md").write_text(getattr(case.teaching, key), encoding="utf-8")
    if case.frames is not None:
        f = case.frames
        arrays = {
            "pixels": np.ascontiguousarray(f.pixels, dtype=np.uint8),
            "image_to_recording": np.asarray(f.image_to_recording, dtype=np.float64),
        }
        if f.timestamps_s is not None:
            arrays["timestamps_s"] = np.asarray(f.timestamps_s, dtype=np.float64)
        if f.source_index is not None:
            arrays["source_index"] = np.asarray(f.source_index, dtype=np.int64)
        with open(d / "frames.npz", "wb") as fh:
            np.savez_compressed(fh, **arrays)
    if case.volume is not None:
        write_nrrd_volume(d / "volume.nrrd", case.volume)
    if case.labels is not None:
        write_nrrd_volume(d / "labels.nrrd", case.labels)
    if case.fibres is not None:
        fb = case.fibres
        with open(d / "fibres.npz", "wb") as fh:
            np.savez_compressed(
                fh,
                direction=np.ascontiguousarray(fb.direction, dtype=np.int8),
                index_to_recording=np.asarray(fb.index_to_recording, dtype=np.float64),
                dynamic_range_db=np.float64(fb.dynamic_range_db),
            )
    if case.polygons is not None:
        poly = {
            "frames": {
                str(k): {n: [np.asarray(a).tolist() for a in lines] for n, lines in v.items()}
                for k, v in case.polygons.items()
            }
        }
        (d / "polygons.json").write_text(json.dumps(poly), encoding="utf-8")
    text = json.dumps(case_manifest(case), indent=2, ensure_ascii=False)
    (d / MANIFEST).write_text(text + "\n", encoding="utf-8")


def pack_case(case_dir: str | Path, archive: str | Path) -> Path:
    """Pack a case directory into one .zip (load_case reads it back)."""
    case_dir, archive = Path(case_dir), Path(archive)
    load_case(case_dir)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for top, dirs, names in os.walk(case_dir):  # symbolic links are not packed
            dirs[:] = sorted(d for d in dirs if not os.path.islink(os.path.join(top, d)))
            for n in sorted(names):
                p = Path(top, n)
                if not p.is_symlink() and p.is_file():
                    z.write(p, p.relative_to(case_dir).as_posix())
    archive.write_bytes(buf.getvalue())
    return archive
