"""Fuzzing the case loader (Hypothesis): every file of the format and the archives, mutated
structurally (JSON nodes, NRRD header fields, .npz arrays of other dtypes and shapes) and
byte by byte. The property is the loader's contract for untrusted input: load_case returns
a Case or raises CaseError — never another exception, never a hang (pytest-timeout).

`make test` runs a short, derandomized run. A longer one (docs/case-format.md §9):

    HUSP_FUZZ_EXAMPLES=20000 .venv/bin/pytest -q tests/test_case_fuzz.py -p no:cacheprovider
"""

import io
import json
import os
import tarfile
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from husp.cases import CaseError, load_case, save_case
from tests.cases_fixtures import tiny_case

EXAMPLES = int(os.environ.get("HUSP_FUZZ_EXAMPLES", "60"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize="HUSP_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)


def _case_files() -> dict[str, bytes]:
    """A small valid case with every file of the format (frames, volume, labels, per-frame
    polygons, fibres, teaching) as {relative path: bytes}."""
    from husp.cases import Fibres

    case = tiny_case()
    case.polygons = {0: {"nerve": [np.array([[1.0, 2.0], [3.0, 4.0], [1.0, 2.0]])]}}
    d = np.zeros(case.labels.shape + (3,), np.int8)
    d[case.labels.data == 1] = (127, 0, 0)
    case.fibres = Fibres(d, case.labels.index_to_recording(), 60.0)
    with tempfile.TemporaryDirectory() as tmp:
        d = save_case(case, Path(tmp) / "c")
        return {p.relative_to(d).as_posix(): p.read_bytes() for p in d.rglob("*") if p.is_file()}


FILES = _case_files()
NAMES = sorted(FILES)

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
    | st.sampled_from(["../x", "/etc/passwd", "/dev/zero", "case.json", "frames.npz", ""]),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4),
    max_leaves=12,
)


@st.composite
def json_mutation(draw, text: bytes) -> bytes:
    tree = json.loads(text)
    node, key = tree, None
    for _ in range(draw(st.integers(0, 4))):  # walk down to a random node
        kids = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
        kids = [(k, v) for k, v in kids if isinstance(v, dict | list)] or kids
        if not kids or not isinstance(node, dict | list):
            break
        key, child = draw(st.sampled_from(kids))
        if not isinstance(child, dict | list):
            break
        node = child
    new = draw(json_values)
    if isinstance(node, dict) and node:
        k = key if key in node else draw(st.sampled_from(sorted(node)))
        if draw(st.booleans()):
            node[k] = new
        else:
            node.pop(k)
    elif isinstance(node, list) and node:
        node[draw(st.integers(0, len(node) - 1))] = new
    return json.dumps(tree).encode()


NRRD_VALUES = st.one_of(
    st.text(alphabet="0123456789-+.e () ,", max_size=24),
    st.sampled_from(
        ["99999999999", "-1", "-2", "1e400", "nan", "none", "(1,0,0) (0,1,0)", "LIST",
         "../x.raw", "/dev/zero", "case.json", "volume.nrrd", "gzip", "bzip2", "ascii", "hex",
         "raw", "block", "int16", "double", "big", "little", "right-anterior-superior"]
    ),
)  # fmt: skip
NRRD_FIELDS = "type dimension sizes encoding endian space spacings kinds".split() + [
    "space directions",
    "space origin",
    "line skip",
    "byte skip",
    "data file",
]


@st.composite
def nrrd_mutation(draw, data: bytes) -> bytes:
    head, sep, body = data.partition(b"\n\n")
    lines = head.split(b"\n")
    field = draw(st.sampled_from(NRRD_FIELDS)).encode()
    value = draw(NRRD_VALUES).encode()
    lines = [ln for ln in lines if not ln.startswith(field + b":")]
    if draw(st.booleans()):
        lines.insert(draw(st.integers(1, len(lines))), field + b": " + value)
    if draw(st.booleans()):
        body = body[: draw(st.integers(0, len(body)))]
    return b"\n".join(lines) + sep + body


DTYPES = ["u1", "i1", "<i2", ">f4", "<f8", "?", "<c8", "<U3", "<i8", "V4"]


@st.composite
def npz_mutation(draw, data: bytes) -> bytes:
    with np.load(io.BytesIO(data)) as z:
        arrays = dict(z)
    key = draw(st.sampled_from(sorted(arrays) + ["extra"]))
    shape = tuple(draw(st.lists(st.integers(0, 6), max_size=4)))
    dtype = np.dtype(draw(st.sampled_from(DTYPES)))
    if draw(st.booleans()) and key in arrays:
        arrays.pop(key)
    else:
        arrays[key] = np.zeros(shape, dtype)
    buf = io.BytesIO()
    (np.savez_compressed if draw(st.booleans()) else np.savez)(buf, **arrays)
    return buf.getvalue()


@st.composite
def byte_mutation(draw, data: bytes) -> bytes:
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "cut", "insert"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut":
            del data[at:]
        else:
            data[at:at] = draw(st.binary(max_size=16))
    return bytes(data)


@st.composite
def mutated_case(draw) -> dict[str, bytes]:
    files = dict(FILES)
    for _ in range(draw(st.integers(1, 2))):
        name = draw(st.sampled_from(NAMES))
        data = files[name]
        kinds = ["bytes"]
        if name.endswith(".json"):
            kinds.append("json")
        elif name.endswith(".nrrd"):
            kinds.append("nrrd")
        elif name.endswith(".npz"):
            kinds.append("npz")
        kind = draw(st.sampled_from(kinds))
        try:
            if kind == "json":
                data = draw(json_mutation(data))
            elif kind == "nrrd":
                data = draw(nrrd_mutation(data))
            elif kind == "npz":
                data = draw(npz_mutation(data))
            else:
                data = draw(byte_mutation(data))
        except Exception:  # an earlier mutation made it unreadable to the mutator (np.load,
            pass  # json): keep it as it is
        files[name] = data
    return files


def write_dir(files: dict[str, bytes], root: Path) -> Path:
    for rel, data in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
    return root


def check(path: Path) -> None:
    try:
        case = load_case(path)
    except CaseError as e:
        assert str(e) and ": " in str(e), repr(e)
    else:
        assert case.frames is not None or case.volume is not None


@pytest.mark.timeout(max(300, EXAMPLES // 10))
@FUZZ
@given(files=mutated_case())
def test_fuzzed_case_folders_load_or_raise_case_error(files):
    with tempfile.TemporaryDirectory() as tmp:
        check(write_dir(files, Path(tmp) / "c"))


@pytest.mark.timeout(max(300, EXAMPLES // 10))
@FUZZ
@given(files=mutated_case(), kind=st.sampled_from(["zip", "tar.gz", "tar"]), data=st.data())
def test_fuzzed_archives_load_or_raise_case_error(files, kind, data):
    buf = io.BytesIO()
    if kind == "zip":
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for rel, b in files.items():
                z.writestr("c/" + rel, b)
    else:
        with tarfile.open(fileobj=buf, mode="w:gz" if kind == "tar.gz" else "w") as t:
            for rel, b in files.items():
                info = tarfile.TarInfo("c/" + rel)
                info.size = len(b)
                t.addfile(info, io.BytesIO(b))
    blob = buf.getvalue()
    if data.draw(st.booleans()):
        blob = data.draw(byte_mutation(blob))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / f"c.{kind}"
        p.write_bytes(blob)
        check(p)
