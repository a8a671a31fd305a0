"""Import a PLUS tracked-ultrasound sequence into case frames.

Per frame, as PLUS does it: the images are brought into MF orientation (the orientation
the PLUS calibration refers to: columns increase towards the probe's marked side), the
transforms named in the frame's fields (``XToYTransform`` with ``XToYTransformStatus``)
and the configuration's static CoordinateDefinitions form a transform graph, and the
chain from Image to Reference is composed, e.g.

    ImageToReference = inv(ReferenceToTracker) · ProbeToTracker · ImageToProbe

applied to pixel coordinates (column, row, 0, 1); ImageToProbe holds the mm/px scale.
The case format stores frames marker-left (PLUS "UF": column 0 on the marked side, where
the screen shows the marker), so the MF frames are finally mirrored left-right and their
matrices composed with that mirror: M_UF = M_MF · F, F: u_MF = (W - 1) - u_UF.
A frame whose chain uses an INVALID transform is skipped and counted, as is a frame whose
ImageStatus is INVALID or which lacks a transform of the chain.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from husp.cases.errors import CaseError
from husp.cases.format import Frames
from husp.cases.importers.bmode_check import require_bmode
from husp.cases.importers.plus_config import PlusConfig, read_plus_config
from husp.cases.importers.sequence_file import SequenceFile, parse_matrix, read_sequence_file

ORIENTATIONS = ("MF", "MN", "UF", "UN")


@dataclass
class ImportReport:
    source: str
    frames_in_file: int = 0
    frames_imported: int = 0
    skipped_invalid_transform: int = 0
    skipped_invalid_image: int = 0
    skipped_missing_transform: int = 0
    chain: str = ""
    orientation: str = ""
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return dict(self.__dict__)

    def text(self) -> str:
        lines = [
            f"{self.source}: {self.frames_imported} of {self.frames_in_file} frames imported",
            f"  skipped: {self.skipped_invalid_transform} INVALID transform, "
            f"{self.skipped_invalid_image} INVALID image, "
            f"{self.skipped_missing_transform} missing transform",
            f"  orientation {self.orientation} -> marker-left (UF); chain: {self.chain}",
        ]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def to_mf(pixels: np.ndarray, code: str) -> np.ndarray:
    """Reorient (N, H, W) frames from PLUS orientation `code` (first two letters used:
    M/U = columns increase towards the Marked/Unmarked side, F/N = rows increase towards
    the Far/Near end) into MF."""
    if code[0] == "U":
        pixels = pixels[:, :, ::-1]
    if code[1] == "N":
        pixels = pixels[:, ::-1, :]
    return pixels


def mirror_columns(width: int) -> np.ndarray:
    """F (4x4): pixel (u, v, 0, 1) of a left-right mirrored image -> pixel of the original."""
    f = np.eye(4)
    f[0, 0] = -1.0
    f[0, 3] = width - 1.0
    return f


def _to_uint8(px: np.ndarray) -> np.ndarray:
    if px.ndim == 4:  # grey stored as RGB(A): require_bmode found the components equal
        px = px[..., 0]
    if px.dtype == np.uint8:
        return px
    lo, hi = float(np.min(px)), float(np.max(px))
    scale = 255.0 / (hi - lo) if hi > lo else 0.0
    return np.clip((px.astype(np.float64) - lo) * scale, 0, 255).round().astype(np.uint8)


def split_transform_name(name: str) -> tuple[str, str] | None:
    """'ToolToTracker' -> ('Tool', 'Tracker'): split at a 'To' that is neither at the start
    nor followed by a lower-case letter (as PLUS names transforms)."""
    for i in range(1, len(name) - 2):
        if name.startswith("To", i) and name[i + 2].isupper():
            return name[:i], name[i + 2 :]
    return None


def frame_transform_edges(seq: SequenceFile) -> set[tuple[str, str]]:
    """(From, To) of every per-frame transform the recording names (``XToYTransform``)."""
    edges: set[tuple[str, str]] = set()
    for fields in seq.frame_fields.values():
        for key in fields:
            if key.endswith("Transform"):
                pair = split_transform_name(key[: -len("Transform")])
                if pair:
                    edges.add(pair)
    return edges


def coordinate_frames(
    path: str | Path, config: str | Path | PlusConfig | None = None, image_frame: str = "Image"
) -> list[str]:
    """The coordinate frames a recording's transforms name (its per-frame transforms and the
    configuration's CoordinateDefinitions), sorted, without the image's own: the frames an
    author can place the frames in (``reference_frame``, ``husp import --reference``)."""
    seq = read_sequence_file(path)
    cfg = read_plus_config(config) if isinstance(config, (str, Path)) else config
    edges = frame_transform_edges(seq) | (set(cfg.transforms) if cfg else set())
    return sorted({x for e in edges for x in e} - {image_frame})


def _find_chain(edges: set[tuple[str, str]], start: str, goal: str) -> list[tuple[str, str, bool]]:
    """Shortest path start -> goal; each step (From, To, inverted?) over known edges."""
    adj: dict[str, list[tuple[str, tuple[str, str, bool]]]] = {}
    for a, b in edges:
        adj.setdefault(a, []).append((b, (a, b, False)))
        adj.setdefault(b, []).append((a, (a, b, True)))
    prev: dict[str, tuple[str, tuple[str, str, bool]] | None] = {start: None}
    q = deque([start])
    while q:
        n = q.popleft()
        if n == goal:
            break
        for m, step in adj.get(n, []):
            if m not in prev:
                prev[m] = (n, step)
                q.append(m)
    if goal not in prev:
        return []
    path = []
    n = goal
    while prev[n] is not None:
        n0, step = prev[n]
        path.append(step)
        n = n0
    return path[::-1]


def chain_text(chain: list[tuple[str, str, bool]]) -> str:
    parts = [f"inv({a}To{b})" if inv else f"{a}To{b}" for a, b, inv in chain]
    return "·".join(reversed(parts))


def _volume_as_slices(seq: SequenceFile, rep: ImportReport, code: str):
    """A 3-D image (Kinds = domain domain domain, no per-frame transforms): its slices become
    frames placed by the header geometry (Offset, ElementSpacing, TransformMatrix)."""
    h = seq.header
    name = seq.path.name
    try:
        sp = [float(v) for v in h.get("ElementSpacing", "1 1 1").split()]
        org = [float(v) for v in h.get("Offset", "0 0 0").split()]
        dm = np.asarray([float(v) for v in h.get("TransformMatrix", "1 0 0 0 1 0 0 0 1").split()])
        d = dm.reshape(3, 3).T  # MetaIO TransformMatrix is row-major with axes as rows
    except ValueError as e:
        raise CaseError(name, "ElementSpacing/Offset/TransformMatrix", "must be numbers") from e
    n = seq.pixels.shape[0]
    mats = np.zeros((n, 4, 4))
    mats[:, :3, 0] = d[:, 0] * sp[0]
    mats[:, :3, 1] = d[:, 1] * sp[1]
    mats[:, :3, 3] = np.asarray(org)[None] + np.arange(n)[:, None] * (d[:, 2] * sp[2])[None]
    mats[:, 3, 3] = 1.0
    rep.chain = "volume geometry (Offset, ElementSpacing, TransformMatrix)"
    rep.warnings.append("a 3-D image, not a sequence: its slices imported as frames")
    rep.frames_imported = n
    frames = Frames(
        pixels=np.ascontiguousarray(_to_uint8(seq.pixels)),
        image_to_recording=mats,
        timestamps_s=np.arange(n, dtype=float),
        source_index=np.arange(n, dtype=np.int64),
    )
    return frames, rep, seq, None


def import_plus_sequence(
    path: str | Path,
    config: str | Path | PlusConfig | None = None,
    image_frame: str = "Image",
    reference_frame: str | None = None,
    progress: bool = True,
) -> tuple[Frames, ImportReport, SequenceFile, PlusConfig | None]:
    """Read a PLUS sequence (+ optional device-set XML) into MF frames placed in Reference."""
    seq = read_sequence_file(path)
    name = Path(path).name
    cfg = read_plus_config(config) if isinstance(config, (str, Path)) else config
    rep = ImportReport(source=name, frames_in_file=seq.frame_count_declared)
    if seq.pixels is None or seq.pixels.shape[0] == 0:
        raise CaseError(
            name,
            "DimSize",
            f"has no image frames (tracking only: {seq.frame_count_declared} tracker samples)",
        )
    rep.warnings += require_bmode(seq)
    n = seq.pixels.shape[0]
    rep.frames_in_file = n

    code = (seq.orientation or "").upper()[:2]
    if not code:
        code = "MF"
        rep.warnings.append("no UltrasoundImageOrientation in the header; assumed MF")
    if code not in ORIENTATIONS:
        raise CaseError(
            name,
            "UltrasoundImageOrientation",
            f"{seq.orientation!r} is not one of MF, MN, UF, UN (with an optional 3rd letter)",
        )
    rep.orientation = seq.orientation or "MF (assumed)"

    # the transform graph: per-frame transforms named in the file + static ones from config
    frame_edges = frame_transform_edges(seq)
    kinds = seq.header.get("Kinds", seq.header.get("kinds", "")).split()
    if not frame_edges and len(kinds) == 3 and kinds[2] == "domain":
        return _volume_as_slices(seq, rep, code)
    static = dict(cfg.transforms) if cfg else {}
    edges = frame_edges | set(static)
    if reference_frame is None:
        reference_frame = (
            cfg.reconstruction.reference_frame if cfg and cfg.reconstruction else "Reference"
        )
    nodes = {x for e in edges for x in e}
    if image_frame not in nodes:
        probe = "Probe" if "Probe" in nodes else None
        default = seq.header.get("DefaultFrameTransformName", "")
        pair = split_transform_name(default[: -len("Transform")])
        if probe is None and default.endswith("Transform") and pair:
            probe = pair[0]
        if probe is None and frame_edges:
            probe = sorted(frame_edges)[0][0]
        if probe is None:
            probe = "Tracker"
        sx, sy = seq.spacing
        static[(image_frame, probe)] = np.diag([sx, sy, 1.0, 1.0])
        edges.add((image_frame, probe))
        nodes |= {image_frame, probe}
        rep.warnings.append(
            f"no {image_frame}To{probe} calibration (give --config XML); pixels placed with "
            f"ElementSpacing {sx:g} x {sy:g} mm"
        )
    chain = _find_chain(edges, image_frame, reference_frame)
    if reference_frame == image_frame or not chain:
        # a stepper's or tracker's own frame: the author picks the one to place frames in
        others = ", ".join(sorted(nodes - {image_frame}))
        why = (
            f"no transform reaches {reference_frame!r}"
            if reference_frame not in nodes
            else f"no chain of transforms from {image_frame} to {reference_frame!r}"
        )
        raise CaseError(
            name,
            None,
            f"{why}; the recording's coordinate frames are {others}: "
            "pick one with --reference NAME",
        )
    rep.chain = chain_text(chain) + f" = {image_frame}To{reference_frame}"

    mats, keep, stamps, index = [], [], [], []
    for k in tqdm(range(n), desc=f"import {name}", unit="frame", disable=not progress):
        fields = seq.frame_fields.get(k, {})
        if fields.get("ImageStatus", "OK").upper() != "OK":
            rep.skipped_invalid_image += 1
            continue
        m = np.eye(4)
        state = "ok"
        for a, b, inv in chain:
            if (a, b) in static and (a, b) not in frame_edges:
                t = static[(a, b)]
            else:
                text = fields.get(f"{a}To{b}Transform")
                if text is None:
                    state = "missing"
                    break
                if fields.get(f"{a}To{b}TransformStatus", "OK").upper() != "OK":
                    state = "invalid"
                    break
                t = parse_matrix(text, name, f"Seq_Frame{k:04d}_{a}To{b}Transform")
            if inv:
                try:
                    t = np.linalg.inv(t)
                except np.linalg.LinAlgError as e:
                    raise CaseError(name, f"Seq_Frame{k:04d}_{a}To{b}Transform", "singular") from e
            m = t @ m  # each step maps the previous frame's points onward
        if state == "missing":
            rep.skipped_missing_transform += 1
            continue
        if state == "invalid":
            rep.skipped_invalid_transform += 1
            continue
        mats.append(m)
        keep.append(k)
        try:
            stamps.append(float(fields.get("Timestamp", "nan")))
        except ValueError:
            stamps.append(float("nan"))
        index.append(k)
    if not keep:
        raise CaseError(
            name,
            None,
            f"no frame has a valid {image_frame}To{reference_frame} chain "
            f"({rep.skipped_invalid_transform} INVALID, {rep.skipped_missing_transform} missing)",
        )
    mf = to_mf(seq.pixels, code)[keep]
    pixels = _to_uint8(mf[:, :, ::-1])  # MF -> the case format's marker-left (UF)
    mats = [m @ mirror_columns(mf.shape[2]) for m in mats]
    ts = np.asarray(stamps)
    if not np.all(np.isfinite(ts)):
        ts = np.asarray(index, dtype=float)
        rep.warnings.append("frames without Timestamp; timestamps = frame numbers")
    rep.frames_imported = len(keep)
    frames = Frames(
        pixels=np.ascontiguousarray(pixels),
        image_to_recording=np.stack(mats),
        timestamps_s=ts,
        source_index=np.asarray(index, dtype=np.int64),
    )
    return frames, rep, seq, cfg
