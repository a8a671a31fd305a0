"""Import still images (PNG) or DICOM ultrasound with a CSV table of poses.

The CSV has a header row and one row per frame:

    image,frame,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,mm_per_px,timestamp_s
    img/0001.png,,12.5,0,0,0,0,90,0.1,0.0
    us.dcm,3,13.0,0,0,0,0,90,,0.033

- `image`: path relative to the CSV (PNG or DICOM); `frame`: frame of a multi-frame DICOM
  (default 0).
- The pose of the probe in the recording frame: contact point (`x_mm`, `y_mm`, `z_mm`) and
  Z-Y-X Euler angles of R_R<-b (the probe frame of docs/case-format.md). The image's
  pixels are placed by T_b<-image = image_to_probe_matrix(W, mm_per_px): column 0 on the
  probe's -y side, row 0 at the skin.
- Instead of the pose columns, a column `image_to_reference` may hold the 16 numbers
  (row-major) of the PLUS-style pixel -> mm matrix.
- `mm_per_px` may be left empty for DICOM files that carry their pixel size
  (SequenceOfUltrasoundRegions PhysicalDeltaX/Y, or PixelSpacing).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from tqdm import tqdm

from husp.cases.errors import CaseError
from husp.cases.format import Frames
from husp.cases.geometry import image_to_probe_matrix
from husp.cases.importers.plus_sequence import ImportReport
from husp.cases.importers.sequence_file import parse_matrix
from husp.rotations import euler_zyx_to_matrix

POSE_COLUMNS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")


def _grey_uint8(a: np.ndarray, where: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim == 3:
        a = a[..., :3].mean(axis=-1) if a.shape[-1] in (3, 4) else a[..., 0]
    if a.ndim != 2:
        raise CaseError(where, None, f"not a 2-D image (shape {a.shape})")
    if a.dtype == np.uint8:
        return a
    a = a.astype(np.float64)
    if a.max() <= 1.0:  # PNG read as floats 0..1
        return np.clip(a * 255.0, 0, 255).round().astype(np.uint8)
    lo, hi = a.min(), a.max()
    return np.clip((a - lo) * (255.0 / (hi - lo) if hi > lo else 0), 0, 255).astype(np.uint8)


def _read_png(path: Path) -> np.ndarray:
    import matplotlib.image

    try:
        return _grey_uint8(matplotlib.image.imread(path), path.name)
    except (OSError, ValueError, SyntaxError) as e:
        raise CaseError(path.name, None, f"cannot read image: {e}") from e


def _read_dicom(path: Path, frame: int) -> tuple[np.ndarray, float | None]:
    import pydicom
    from pydicom.errors import InvalidDicomError

    try:
        ds = pydicom.dcmread(path)
        px = ds.pixel_array
    except (InvalidDicomError, OSError, ValueError, AttributeError, RuntimeError) as e:
        raise CaseError(path.name, None, f"cannot read DICOM pixels: {e}") from e
    nframes = int(getattr(ds, "NumberOfFrames", 1) or 1)
    rgb = str(getattr(ds, "PhotometricInterpretation", "MONOCHROME2")).startswith(("RGB", "YBR"))
    if nframes > 1:
        if not 0 <= frame < nframes:
            raise CaseError(path.name, "NumberOfFrames", f"frame {frame} of {nframes}")
        px = px[frame]
    elif frame != 0:
        raise CaseError(path.name, "NumberOfFrames", f"single frame, asked for frame {frame}")
    if rgb and px.ndim != 3:
        raise CaseError(path.name, "PhotometricInterpretation", "RGB without 3 channels")
    spacing = None
    regions = getattr(ds, "SequenceOfUltrasoundRegions", None)
    if regions:
        r = regions[0]
        units = int(getattr(r, "PhysicalUnitsXDirection", 3))
        dx = float(getattr(r, "PhysicalDeltaX", 0) or 0)
        if units == 3 and dx > 0:  # DICOM code 3 = centimetres
            spacing = dx * 10.0
    if spacing is None and getattr(ds, "PixelSpacing", None):
        spacing = float(ds.PixelSpacing[0])
    return _grey_uint8(px, path.name), spacing


def _num(row: dict, key: str, where: str, lineno: int, default=None) -> float | None:
    v = (row.get(key) or "").strip()
    if not v:
        if default is None:
            raise CaseError(where, f"line {lineno}.{key}", "is required")
        return default
    try:
        x = float(v)
    except ValueError as e:
        raise CaseError(where, f"line {lineno}.{key}", f"not a number: {v!r}") from e
    if not np.isfinite(x):
        raise CaseError(where, f"line {lineno}.{key}", "must be finite")
    return x


def import_stills(csv_path: str | Path, progress: bool = True) -> tuple[Frames, ImportReport]:
    csv_path = Path(csv_path)
    where = csv_path.name
    try:
        with open(csv_path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise CaseError(where, None, f"cannot read CSV: {e}") from e
    if not rows:
        raise CaseError(where, None, "no rows (header + one row per frame)")
    cols = set(rows[0])
    if "image" not in cols:
        raise CaseError(where, "image", "column is required")
    use_matrix = "image_to_reference" in cols
    if not use_matrix and not set(POSE_COLUMNS) <= cols:
        raise CaseError(
            where, None, f"needs columns {', '.join(POSE_COLUMNS)} or image_to_reference"
        )
    rep = ImportReport(source=where, frames_in_file=len(rows), orientation="as stored")
    pixels, mats, stamps = [], [], []
    shape = None
    for i, row in enumerate(tqdm(rows, desc=f"import {where}", unit="img", disable=not progress)):
        lineno = i + 2
        rel = (row.get("image") or "").strip()
        ipath = csv_path.parent / rel
        if not rel or not ipath.is_file():
            raise CaseError(where, f"line {lineno}.image", f"file {rel!r} not found")
        frame = int(_num(row, "frame", where, lineno, default=0.0))
        if ipath.suffix.lower() == ".png":
            img, dicom_spacing = _read_png(ipath), None
        else:
            img, dicom_spacing = _read_dicom(ipath, frame)
        if shape is None:
            shape = img.shape
        elif img.shape != shape:
            raise CaseError(where, f"line {lineno}.image", f"size {img.shape} differs from {shape}")
        if use_matrix:
            m = parse_matrix(row["image_to_reference"], where, f"line {lineno}.image_to_reference")
        else:
            s = _num(row, "mm_per_px", where, lineno, default=dicom_spacing or -1.0)
            if s <= 0:
                raise CaseError(where, f"line {lineno}.mm_per_px", "required (> 0) for this image")
            p = [_num(row, k, where, lineno) for k in POSE_COLUMNS]
            t = np.eye(4)
            t[:3, :3] = euler_zyx_to_matrix(p[3], p[4], p[5])
            t[:3, 3] = p[:3]
            m = t @ image_to_probe_matrix(img.shape[1], s)
        pixels.append(img)
        mats.append(m)
        stamps.append(_num(row, "timestamp_s", where, lineno, default=float(i)))
    rep.frames_imported = len(pixels)
    rep.chain = "pose table (CSV)"
    frames = Frames(
        np.stack(pixels), np.stack(mats), np.asarray(stamps), np.arange(len(pixels), dtype=np.int64)
    )
    return frames, rep
