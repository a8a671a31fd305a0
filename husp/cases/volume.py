"""A scalar volume on a regular grid in the recording frame, and its NRRD / MetaIO files.

Index order is (i, j, k) = (x fastest, as stored on disk), so ``data.shape == (nx, ny, nz)``.
A voxel index maps to millimetres in the recording frame by
``p = origin + directions @ (spacing * [i, j, k])`` where the columns of ``directions`` are
unit vectors (the NRRD "space directions" are those columns scaled by the spacing).
"""

from __future__ import annotations

import bz2
import posixpath
import zlib
from dataclasses import dataclass
from pathlib import Path

import nrrd
import numpy as np

from husp.cases.errors import CaseError
from husp.cases.files import MAX_FILE_BYTES, CaseFiles, DirFiles, check_relpath, inflate

NRRD_SPACE = "left-posterior-superior"  # what PLUS's MetaIO "RAI" means; Slicer reads it


@dataclass
class Volume:
    data: np.ndarray  # (nx, ny, nz)
    origin: np.ndarray  # (3,) mm, centre of voxel (0, 0, 0)
    spacing: np.ndarray  # (3,) mm
    directions: np.ndarray  # (3, 3), columns = unit axis vectors in the recording frame

    def __post_init__(self):
        self.origin = np.asarray(self.origin, dtype=float).reshape(3)
        self.spacing = np.asarray(self.spacing, dtype=float).reshape(3)
        self.directions = np.asarray(self.directions, dtype=float).reshape(3, 3)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.data.shape[:3])

    def index_to_recording(self) -> np.ndarray:
        """4x4: voxel index (i, j, k, 1) -> recording mm."""
        t = np.eye(4)
        t[:3, :3] = self.directions * self.spacing[None, :]
        t[:3, 3] = self.origin
        return t

    def recording_to_index(self) -> np.ndarray:
        return np.linalg.inv(self.index_to_recording())

    def validate(self, file: str) -> None:
        if self.data.ndim != 3 or min(self.data.shape) < 1:
            raise CaseError(file, "sizes", f"must be a 3-D volume, got shape {self.data.shape}")
        if not np.all(np.isfinite(self.origin)):
            raise CaseError(file, "space origin", "must be finite")
        if not np.all(self.spacing > 0) or not np.all(np.isfinite(self.spacing)):
            raise CaseError(file, "space directions", "spacing must be finite and > 0")
        if abs(abs(np.linalg.det(self.directions)) - 1.0) > 1e-3:
            raise CaseError(file, "space directions", "axes must be orthogonal")


def read_nrrd_volume(path: Path) -> Volume:
    """A NRRD file named by the user (a detached data file must lie in its folder)."""
    path = Path(path).resolve()
    with DirFiles(path.parent) as files:
        return read_nrrd_member(files, path.name)


# NRRD type names (pynrrd's table) -> numpy kind and size; 'block' is not a volume
_NRRD_TYPES = {
    **dict.fromkeys(["signed char", "int8", "int8_t"], "i1"),
    **dict.fromkeys(["uchar", "unsigned char", "uint8", "uint8_t"], "u1"),
    **dict.fromkeys(
        ["short", "short int", "signed short", "signed short int", "int16", "int16_t"], "i2"
    ),
    **dict.fromkeys(["ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"], "u2"),
    **dict.fromkeys(["int", "signed int", "int32", "int32_t"], "i4"),
    **dict.fromkeys(["uint", "unsigned int", "uint32", "uint32_t"], "u4"),
    **dict.fromkeys(
        [
            "longlong",
            "long long",
            "long long int",
            "signed long long",
            "signed long long int",
            "int64",
            "int64_t",
        ],
        "i8",
    ),  # fmt: skip
    **dict.fromkeys(
        ["ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"], "u8"
    ),
    "float": "f4",
    "double": "f8",
}
NRRD_MAX_HEADER = 1 << 20


def read_nrrd_member(files: CaseFiles, rel: str) -> Volume:
    """A 3-D NRRD volume of a case, read under the case's trust rules: the header is parsed
    by pynrrd, the data by this reader, which checks the sizes the header declares against
    the bytes there are before it reads, bounds every skip and decompression, and opens a
    detached data file only through `files` (relative, inside the header's folder)."""
    data = files.read(rel, MAX_FILE_BYTES)
    if not data.startswith(b"NRRD"):
        raise CaseError(rel, None, "cannot read NRRD: not a NRRD file (no NRRD magic)")
    lines, end = [], None
    pos = 0
    while pos < min(len(data), NRRD_MAX_HEADER):
        nl = data.find(b"\n", pos, NRRD_MAX_HEADER)
        line = data[pos : (nl + 1 if nl >= 0 else min(len(data), NRRD_MAX_HEADER))]
        pos += len(line)
        text = line.decode("ascii", "ignore").rstrip()
        if lines and text == "":
            end = pos
            break
        lines.append(text)
        if nl < 0:
            break
    if end is None and len(data) > NRRD_MAX_HEADER:
        raise CaseError(rel, None, f"cannot read NRRD: header longer than {NRRD_MAX_HEADER} bytes")
    try:
        header = nrrd.read_header(lines)
    except Exception as e:  # pynrrd's field parsers (regex, shlex, numpy) raise many kinds
        raise CaseError(rel, None, f"cannot read NRRD: {e}") from None

    def field(*names, default=None):
        for n in names:
            if n in header:
                return header[n]
        return default

    if end is None and field("data file", "datafile") is None:
        raise CaseError(rel, None, "cannot read NRRD: no blank line after the header (truncated?)")
    for req in ("type", "dimension", "sizes", "encoding"):
        if req not in header:
            raise CaseError(rel, req, "is required")
    if header["dimension"] != 3:
        raise CaseError(rel, "dimension", f"must be 3, got {header['dimension']}")
    sizes = [int(n) for n in np.asarray(header["sizes"]).reshape(-1)]
    if len(sizes) != 3 or min(sizes) < 1:
        raise CaseError(rel, "sizes", f"must be three sizes >= 1, got {sizes}")
    code = _NRRD_TYPES.get(str(header["type"]))
    if code is None:
        raise CaseError(rel, "type", f"unsupported type {header['type']!r}")
    encoding = str(header["encoding"]).lower()
    if encoding not in ("raw", "gzip", "gz", "bzip2", "bz2", "ascii", "text", "txt"):
        raise CaseError(rel, "encoding", f"unsupported encoding {header['encoding']!r}")
    dtype = np.dtype(code)
    if dtype.itemsize > 1 and encoding not in ("ascii", "text", "txt"):
        endian = field("endian")
        if endian not in ("little", "big"):
            raise CaseError(rel, "endian", "must be 'little' or 'big' for this type")
        dtype = dtype.newbyteorder("<" if endian == "little" else ">")
    count = sizes[0] * sizes[1] * sizes[2]
    nbytes = count * dtype.itemsize
    if nbytes > MAX_FILE_BYTES:
        raise CaseError(rel, "sizes", f"{nbytes} bytes of data, over the limit of {MAX_FILE_BYTES}")
    line_skip = field("line skip", "lineskip", default=0)
    byte_skip = field("byte skip", "byteskip", default=0)
    if not 0 <= line_skip:
        raise CaseError(rel, "line skip", "must be >= 0")
    if not -1 <= byte_skip <= MAX_FILE_BYTES:
        raise CaseError(rel, "byte skip", f"must be -1 .. {MAX_FILE_BYTES}")

    data_file = field("data file", "datafile")
    if data_file is not None:
        parts = str(data_file).split()
        if len(parts) != 1 or parts[0] == "LIST":
            raise CaseError(rel, "data file", "only one data file is supported")
        name = check_relpath(parts[0])
        if name is None:
            raise CaseError(
                rel, "data file", f"must be a relative path in the header's folder: {parts[0]!r}"
            )
        folder = posixpath.dirname(rel)
        src_name = posixpath.join(folder, name) if folder else name
        src = memoryview(files.read(src_name, MAX_FILE_BYTES))
    else:
        src_name = rel
        src = memoryview(data)[end:]

    off = _skip_lines(src, line_skip)
    if off < 0:
        raise CaseError(rel, "line skip", f"skips past the end of {src_name}")
    src = src[off:]

    if encoding == "raw":
        start = len(src) - nbytes if byte_skip == -1 else byte_skip
        if start < 0 or len(src) - start != nbytes:
            held = len(src) - max(start, 0)
            raise CaseError(rel, "sizes", f"say {nbytes} bytes of data, {src_name} holds {held}")
        arr = np.frombuffer(src, dtype=dtype, count=count, offset=start)
    elif encoding in ("gzip", "gz", "bzip2", "bz2"):
        want = nbytes + max(byte_skip, 0)
        dec = (
            zlib.decompressobj(zlib.MAX_WBITS | 16)
            if encoding in ("gzip", "gz")
            else (bz2.BZ2Decompressor())
        )
        limit = MAX_FILE_BYTES + 1 if byte_skip == -1 else want + 1
        try:
            out = inflate(dec, src, limit)
        except (zlib.error, OSError, EOFError, ValueError) as e:
            raise CaseError(rel, None, f"cannot read NRRD: corrupt {encoding} data: {e}") from None
        if len(out) >= limit:
            raise CaseError(rel, "sizes", f"the data decompress to more than {limit - 1} bytes")
        if byte_skip == -1:
            if len(out) < nbytes:
                raise CaseError(rel, "sizes", f"say {nbytes} bytes, the data hold {len(out)}")
            out = out[len(out) - nbytes :]
        elif len(out) != want:
            raise CaseError(
                rel, "sizes", f"say {nbytes} bytes, the data hold {len(out) - max(byte_skip, 0)}"
            )
        else:
            out = out[byte_skip:]
        arr = np.frombuffer(out, dtype=dtype, count=count)
    else:  # ascii: numbers separated by white space
        try:
            tokens = bytes(src).decode("ascii").split()
            if len(tokens) != count:
                raise CaseError(rel, "sizes", f"say {count} values, the data hold {len(tokens)}")
            vals = np.array(tokens, dtype=np.float64)
        except (UnicodeDecodeError, ValueError) as e:
            raise CaseError(rel, None, f"cannot read NRRD: bad ascii data: {e}") from None
        info = np.finfo(dtype) if dtype.kind == "f" else np.iinfo(dtype)
        if not np.all(np.isfinite(vals)) or vals.min() < info.min or vals.max() > info.max:
            raise CaseError(rel, None, f"cannot read NRRD: ascii values outside {dtype}")
        arr = vals.astype(dtype)
    arr = arr.reshape(sizes, order="F")
    if not arr.dtype.isnative:
        arr = arr.astype(arr.dtype.newbyteorder("="))

    sd = header.get("space directions")
    try:
        if sd is None:
            spacing = np.asarray(header.get("spacings", [1.0, 1.0, 1.0]), dtype=float)
            if spacing.shape != (3,):
                raise CaseError(rel, "spacings", "must be three numbers")
            directions = np.eye(3)
        else:
            sd = np.asarray(sd, dtype=float)
            if sd.shape != (3, 3) or not np.all(np.isfinite(sd)):
                raise CaseError(rel, "space directions", "must be three 3-vectors")
            spacing = np.linalg.norm(sd, axis=1)
            if np.any(spacing <= 0):
                raise CaseError(rel, "space directions", "a zero-length axis")
            directions = (sd / spacing[:, None]).T
        origin = np.asarray(header.get("space origin", [0.0, 0.0, 0.0]), dtype=float)
    except (TypeError, ValueError) as e:
        raise CaseError(rel, "space directions", f"must be numbers: {e}") from None
    if origin.shape != (3,):
        raise CaseError(rel, "space origin", "must be a 3-vector")
    space = header.get("space", NRRD_SPACE)
    if space in ("right-anterior-superior", "RAS"):  # bring RAS files into LPS
        flip = np.diag([-1.0, -1.0, 1.0])
        origin, directions = flip @ origin, flip @ directions
    vol = Volume(np.ascontiguousarray(arr), origin, spacing, directions)
    vol.validate(rel)
    return vol


def _skip_lines(buf: memoryview, n: int) -> int:
    """The offset just after the n-th newline of buf, or -1 if it has fewer: one pass over
    the data however large n is."""
    step, start = 1 << 20, 0
    while n > 0 and start < len(buf):
        chunk = bytes(buf[start : start + step])
        k = chunk.count(b"\n")
        if k < n:
            n -= k
            start += len(chunk)
            continue
        i = -1
        for _ in range(n):
            i = chunk.find(b"\n", i + 1)
        return start + i + 1
    return start if n == 0 else -1


def write_nrrd_volume(path: Path, vol: Volume, compress: bool = True) -> None:
    header = {
        "type": _nrrd_type(vol.data.dtype),
        "dimension": 3,
        "space": NRRD_SPACE,
        "space directions": (vol.directions * vol.spacing[None, :]).T,
        "space origin": vol.origin,
        "kinds": ["domain", "domain", "domain"],
        "encoding": "gzip" if compress else "raw",
        "endian": "little",
    }
    nrrd.write(str(path), np.asarray(vol.data), header, index_order="F")


def write_mha_volume(path: Path, vol: Volume, compress: bool = True) -> None:
    """MetaIO .mha with the pixels inline; Offset/ElementSpacing/TransformMatrix as ITK reads
    them (TransformMatrix = the direction matrix, row-major)."""
    met = {
        np.dtype(np.uint8): "MET_UCHAR",
        np.dtype(np.int8): "MET_CHAR",
        np.dtype(np.uint16): "MET_USHORT",
        np.dtype(np.int16): "MET_SHORT",
        np.dtype(np.int32): "MET_INT",
        np.dtype(np.uint32): "MET_UINT",
        np.dtype(np.float32): "MET_FLOAT",
        np.dtype(np.float64): "MET_DOUBLE",
    }
    dt = np.dtype(vol.data.dtype).newbyteorder("=")
    if dt not in met:
        raise CaseError(Path(path).name, "ElementType", f"unsupported data type {dt}")
    raw = np.asarray(vol.data, dtype=dt.newbyteorder("<")).tobytes(order="F")
    payload = zlib.compress(raw, 6) if compress else raw
    nx, ny, nz = vol.shape
    lines = [
        "ObjectType = Image",
        "NDims = 3",
        "BinaryData = True",
        "BinaryDataByteOrderMSB = False",
        f"CompressedData = {'True' if compress else 'False'}",
    ]
    if compress:
        lines.append(f"CompressedDataSize = {len(payload)}")
    lines += [
        "TransformMatrix = " + " ".join(f"{v:.10g}" for v in vol.directions.T.reshape(-1)),
        "Offset = " + " ".join(f"{v:.10g}" for v in vol.origin),
        "CenterOfRotation = 0 0 0",
        "AnatomicalOrientation = RAI",
        "ElementSpacing = " + " ".join(f"{v:.10g}" for v in vol.spacing),
        f"DimSize = {nx} {ny} {nz}",
        f"ElementType = {met[dt]}",
        "ElementDataFile = LOCAL",
    ]
    with open(path, "wb") as f:
        f.write(("\n".join(lines) + "\n").encode("ascii"))
        f.write(payload)


def write_volume(path: Path, vol: Volume) -> None:
    """By extension: .nrrd / .nhdr -> NRRD, .mha -> MetaIO."""
    name = str(path).lower()
    if name.endswith(".nrrd"):
        write_nrrd_volume(path, vol)
    elif name.endswith(".mha"):
        write_mha_volume(path, vol)
    else:
        raise CaseError(Path(path).name, None, "volume files must end in .nrrd or .mha")


def _nrrd_type(dtype) -> str:
    return {
        "uint8": "uint8",
        "int8": "int8",
        "uint16": "uint16",
        "int16": "int16",
        "uint32": "uint32",
        "int32": "int32",
        "float32": "float",
        "float64": "double",
    }[np.dtype(dtype).name]


def read_metaio_volume(path: Path) -> Volume:
    """A 3-D MetaIO image (.mha / .mhd) as a Volume (Offset, ElementSpacing, TransformMatrix)."""
    from husp.cases.importers.sequence_file import read_sequence_file

    path = Path(path)
    seq = read_sequence_file(path)
    if seq.pixels is None:
        raise CaseError(path.name, "DimSize", "holds no voxels")
    h = seq.header

    def vec(key, n, default):
        try:
            vals = [float(x) for x in h.get(key, default).split()]
        except ValueError as e:
            raise CaseError(path.name, key, "must be numbers") from e
        if len(vals) != n:
            raise CaseError(path.name, key, f"needs {n} values")
        return np.asarray(vals)

    spacing = vec("ElementSpacing", 3, "1 1 1")
    origin = vec("Offset", 3, h.get("Origin", h.get("Position", "0 0 0")))
    direction = vec("TransformMatrix", 9, "1 0 0 0 1 0 0 0 1").reshape(3, 3).T
    data = np.transpose(seq.pixels, (2, 1, 0))  # (nz, ny, nx) -> (nx, ny, nz)
    vol = Volume(np.ascontiguousarray(data), origin, spacing, direction)
    vol.validate(path.name)
    return vol


def read_volume(path: Path) -> Volume:
    name = str(path).lower()
    if name.endswith((".mha", ".mhd")):
        return read_metaio_volume(Path(path))
    return read_nrrd_volume(Path(path))
