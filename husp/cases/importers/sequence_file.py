"""Read PLUS sequence files: MetaIO (.mha, .mhd + .raw, zlib or not) and NRRD (.seq.nrrd,
.igs.nrrd). Both give a `SequenceFile`: the pixel frames as stored, the orientation code,
the pixel spacing and the per-frame fields (`Seq_Frame0000_ProbeToTrackerTransform`, its
`...TransformStatus`, `..._Timestamp`, `..._ImageStatus`, ...).

MetaIO as PLUS writes it: a text header of ``Key = Value`` lines ending with
``ElementDataFile = LOCAL`` (pixels follow in the same file) or ``= NAME`` (pixels in NAME,
beside the header); ``DimSize = W H N``, x fastest; ``CompressedData = True`` means one zlib
stream of ``CompressedDataSize`` bytes. NRRD as PLUS writes it: ``sizes: W H N``, ``kinds:
domain domain list``, per-frame fields as ``key:=value`` pairs.
"""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from husp.cases.errors import CaseError

_FRAME_RE = re.compile(r"^Seq_Frame(\d+)_(.+)$")
_MET_TYPES = {
    "MET_UCHAR": np.uint8,
    "MET_CHAR": np.int8,
    "MET_USHORT": np.uint16,
    "MET_SHORT": np.int16,
    "MET_UINT": np.uint32,
    "MET_INT": np.int32,
    "MET_FLOAT": np.float32,
    "MET_DOUBLE": np.float64,
}
MAX_HEADER_BYTES = 64 * 1024 * 1024


@dataclass
class SequenceFile:
    path: Path
    pixels: np.ndarray | None  # (N, H, W) as stored in the file (no reorientation); None
    orientation: str | None  # UltrasoundImageOrientation, e.g. "MF", "MFA", "UN"; None if absent
    spacing: tuple[float, float]  # ElementSpacing of the frame axes (mm/px), 1 1 in PLUS files
    frame_fields: dict[int, dict[str, str]]  # frame index -> field name -> value
    header: dict[str, str] = field(default_factory=dict)
    frame_count_declared: int = 0


def read_sequence_file(path: str | Path) -> SequenceFile:
    path = Path(path)
    if not path.is_file():
        raise CaseError(str(path), None, "no such file")
    with open(path, "rb") as f:
        magic = f.read(8)
    if magic.startswith(b"NRRD"):
        return _read_nrrd(path)
    return _read_metaio(path)


def _split_frame_fields(items) -> tuple[dict[str, str], dict[int, dict[str, str]]]:
    header: dict[str, str] = {}
    frames: dict[int, dict[str, str]] = {}
    for key, value in items:
        m = _FRAME_RE.match(key)
        if m:
            frames.setdefault(int(m.group(1)), {})[m.group(2)] = value.strip()
        else:
            header[key] = value.strip()
    return header, frames


def _read_metaio(path: Path) -> SequenceFile:
    name = path.name
    raw = path.read_bytes()
    items, pos = [], 0
    data_file = None
    while True:
        end = raw.find(b"\n", pos)
        if end < 0 and pos < len(raw):  # last header line without a newline (.mhd)
            end = len(raw)
        if end < 0 or pos > MAX_HEADER_BYTES:
            raise CaseError(name, "ElementDataFile", "header has no ElementDataFile line")
        line = raw[pos:end].decode("latin-1").rstrip("\r")
        pos = end + 1
        if not line.strip():
            continue
        if "=" not in line:
            raise CaseError(name, None, f"not a MetaIO header line: {line[:60]!r}")
        key, value = (s.strip() for s in line.split("=", 1))
        items.append((key, value))
        if key == "ElementDataFile":
            data_file = value
            break
    header, frames = _split_frame_fields(items)
    if header.get("ObjectType", "Image") != "Image":
        raise CaseError(name, "ObjectType", "must be Image")
    dims = _ints(name, header, "DimSize")
    ndims = int(header.get("NDims", len(dims)))
    if len(dims) != ndims or ndims not in (2, 3):
        raise CaseError(name, "DimSize", f"must have NDims (2 or 3) values, got {dims}")
    w, h, n = (dims + [1])[:3]
    spacing = _floats(name, header, "ElementSpacing", default=[1.0] * ndims)
    orient = header.get("UltrasoundImageOrientation")
    seq = SequenceFile(path, None, orient, (spacing[0], spacing[1]), frames, header, n)
    if w * h * n == 0:
        return seq  # tracking only: the caller decides
    etype = header.get("ElementType")
    if etype not in _MET_TYPES:
        raise CaseError(name, "ElementType", f"unsupported element type {etype!r}")
    dtype = np.dtype(_MET_TYPES[etype])
    if header.get("BinaryDataByteOrderMSB", "False").lower() == "true":
        dtype = dtype.newbyteorder(">")
    channels = int(header.get("ElementNumberOfChannels", "1"))
    expected = w * h * n * channels * dtype.itemsize
    if data_file == "LOCAL":
        payload = raw[pos:]
        where = name
    elif data_file in ("LIST",) or "%" in data_file:
        raise CaseError(name, "ElementDataFile", f"{data_file!r} (file lists) is not supported")
    else:
        dpath = path.parent / data_file
        if not dpath.is_file():
            raise CaseError(name, "ElementDataFile", f"pixel file {data_file!r} not found")
        payload = dpath.read_bytes()
        where = dpath.name
    compressed = header.get("CompressedData", "False").lower() == "true"
    if compressed:
        csize = header.get("CompressedDataSize")
        if csize is not None and int(csize) > len(payload):
            raise CaseError(
                where,
                "CompressedDataSize",
                f"truncated: header says {int(csize)} compressed bytes, file holds {len(payload)}",
            )
        d = zlib.decompressobj()
        try:  # the whole stream, so zlib checks its Adler-32 at the end
            data = d.decompress(payload) + d.flush()
        except zlib.error as e:
            raise CaseError(where, "CompressedData", f"corrupt zlib stream: {e}") from e
        if not d.eof:
            raise CaseError(
                where,
                "CompressedData",
                f"truncated zlib stream: {len(data)} of {expected} bytes decompressed",
            )
        payload = data
    if len(payload) < expected:
        raise CaseError(
            where,
            "DimSize",
            f"pixel data is {len(payload)} bytes, DimSize {w}x{h}x{n}x{channels} "
            f"{etype} needs {expected}",
        )
    if len(payload) > expected and (data_file != "LOCAL" or compressed):
        raise CaseError(
            where, "DimSize", f"pixel file is {len(payload)} bytes, DimSize needs {expected}"
        )
    arr = np.frombuffer(payload, dtype=dtype, count=w * h * n * channels)
    arr = arr.reshape(n, h, w, channels) if channels > 1 else arr.reshape(n, h, w)
    seq.pixels = arr
    return seq


def _read_nrrd(path: Path) -> SequenceFile:
    import nrrd

    name = path.name
    try:
        data, header = nrrd.read(str(path), index_order="C")
    except (nrrd.NRRDError, OSError, ValueError, zlib.error, EOFError) as e:
        raise CaseError(name, None, f"cannot read NRRD: {e}") from e
    kinds = [str(k) for k in header.get("kinds", [])]
    fields = [(k, str(v)) for k, v in header.items() if isinstance(v, str)]
    hdr, frames = _split_frame_fields(fields)
    orient = hdr.get("ultrasound image orientation") or hdr.get("UltrasoundImageOrientation")
    # C order: data.shape = (N, H, W) for sizes W H N; a list axis last in 'sizes'.
    if data.ndim == 2:
        data = data[None]
    # a first axis of components (kinds: vector, RGB-color...) is last in C order: kept as
    # (N, H, W, C) like MetaIO's channels, for the B-mode check to judge
    channels = data.ndim == 4 and kinds and kinds[0] not in ("domain", "space")
    if data.ndim != 3 and not channels:
        raise CaseError(name, "dimension", f"expected frames W x H x N, got {data.shape}")
    sd = header.get("space directions")
    spacing = (1.0, 1.0)
    if sd is not None:
        sd = np.asarray(sd, dtype=float)
        rows = [r for r in sd if np.all(np.isfinite(r))]
        if len(rows) >= 2:
            spacing = (float(np.linalg.norm(rows[0])), float(np.linalg.norm(rows[1])))
    seq = SequenceFile(path, data, orient, spacing, frames, hdr, data.shape[0])
    if data.size == 0:
        seq.pixels = None
    return seq


def _ints(name, header, key) -> list[int]:
    try:
        return [int(v) for v in header[key].split()]
    except KeyError as e:
        raise CaseError(name, key, "is required") from e
    except ValueError as e:
        raise CaseError(name, key, f"must be integers, got {header[key]!r}") from e


def _floats(name, header, key, default=None) -> list[float]:
    if key not in header:
        return list(default)
    try:
        return [float(v) for v in header[key].split()]
    except ValueError as e:
        raise CaseError(name, key, f"must be numbers, got {header[key]!r}") from e


def parse_matrix(text: str, where: str, field_name: str) -> np.ndarray:
    try:
        vals = [float(v) for v in text.split()]
    except ValueError as e:
        raise CaseError(where, field_name, f"not a 4x4 matrix: {text[:60]!r}") from e
    if len(vals) != 16 or not np.all(np.isfinite(vals)):
        raise CaseError(where, field_name, f"needs 16 finite numbers, got {len(vals)}")
    return np.asarray(vals).reshape(4, 4)
