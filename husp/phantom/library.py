"""The bundled cases, read from the region folders husp/phantom/regions/<region>/: each holds
the region's anatomy code (anatomy.py), its probe presets, the pad's words and its cases
with their targets (cases.toml), and the cases' teaching text (teaching/*.md). A region is
a folder: the loader finds every folder there with a cases.toml (docs/phantom.md, "Adding a
region").

Pad mapping (all cases): the pad's forward axis x_P points proximally (cephalad) along
the limb and its right axis y_P across it towards x_R (ulnar at the wrist, medial at the
thigh), so at yaw 0 the image is a short-axis view with the patient's right -- radial /
lateral for these right limbs -- at the screen's left (marker to the patient's right,
msk-reference §1), and at yaw +90 deg a long-axis view with proximal at the screen's left.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import ModuleType

import numpy as np

from husp.phantom.bmode import BModeParams, ParamError

REGIONS_DIR = Path(__file__).resolve().parent / "regions"
CASES_FILE = "cases.toml"
TEACHING_TEXTS = ("anatomy", "reading", "mistakes")  # teaching/<text>.md, as the case format
AXIS_WORDS = ("plus_x", "minus_x", "plus_y", "minus_y")
_NAME_RE = re.compile(r"^[a-z][a-z0-9_-]*$")
_ID_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")  # the case format's id rule
# a position: a landmark's name, optionally "+ mm" or "- mm"
_POS_RE = re.compile(
    r"^\s*(?P<name>[a-z][a-z0-9 _-]*?)\s*(?:(?P<sign>[+-])\s*(?P<mm>\d+(?:\.\d*)?))?\s*$"
)


class RegionError(ValueError):
    """A region folder that cannot be used: the file, the key and what is wrong."""

    def __init__(self, file: Path | str, where: str | None, message: str):
        self.file, self.where = str(file), where
        super().__init__(f"{file}: {where}: {message}" if where else f"{file}: {message}")


@dataclass
class TargetSpec:
    id: str
    title: str
    description: str
    x_r: float  # contact point in the recording (phantom) frame, mm
    y_r: float
    yaw_deg: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    tolerance_mm: float = 4.0
    tolerance_deg: float = 10.0
    required: list[str] = field(default_factory=list)


@dataclass
class CaseSpec:
    id: str
    title: str
    description: str
    region: str
    pad_origin_r: tuple[float, float]  # where the pad's origin lies in R (x, y), mm
    targets: list[TargetSpec]
    anatomy: str
    reading: str
    mistakes: str
    sweep_x_r: float = 30.0  # the short-axis sweep's track across the limb
    sweep_y_r: float = 50.0  # the long-axis sweep's track along the limb
    axis_words: dict[str, str] | None = None  # case.json pad.axis_words

    def pad_to_recording(self) -> np.ndarray:
        """T_R<-P: x_P -> -y_R (proximal), y_P -> +x_R, z_P -> z_R (rigid, det +1)."""
        t = np.eye(4)
        t[:3, :3] = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
        t[0, 3], t[1, 3] = self.pad_origin_r
        return t

    def pad_xy(self, x_r: float, y_r: float) -> tuple[float, float]:
        """The pad coordinates of a recording-frame point on the skin."""
        ox, oy = self.pad_origin_r
        return oy - y_r, x_r - ox


@dataclass
class Region:
    """One region folder, read: its phantom, presets and cases."""

    name: str  # the folder's name = the cases' body_region
    folder: Path
    module: ModuleType  # anatomy.py: phantom(spacing_mm) and LANDMARKS
    spacing_mm: float
    probe: dict  # ProbeGeometry's fields
    bmode: BModeParams
    cases: list[CaseSpec]
    order: int = 100

    @property
    def phantom(self) -> Callable:
        return self.module.phantom

    def files(self) -> list[Path]:
        """Every file the region's cases are made from (for the build's content hash)."""
        return sorted(
            p for p in self.folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
        )


# ---------------------------------------------------------------------------- loading


class _Table:
    """Typed access to one TOML table that raises RegionError naming the key."""

    def __init__(self, file: Path, obj, where: str, allowed: set[str]):
        self.file, self.obj, self.where = file, obj, where
        if not isinstance(obj, dict):
            raise RegionError(file, where, "must be a table")
        unknown = sorted(set(obj) - allowed)
        if unknown:
            known = ", ".join(sorted(allowed))
            raise RegionError(file, where, f"unknown key {unknown[0]!r} (allowed: {known})")

    def err(self, key: str, message: str) -> RegionError:
        return RegionError(self.file, f"{self.where}.{key}", message)

    def str(self, key: str, required: bool = True, default: str = "") -> str:
        if key not in self.obj:
            if required:
                raise self.err(key, "is required")
            return default
        v = self.obj[key]
        if not isinstance(v, str) or not v.strip():
            raise self.err(key, "must be a non-empty string")
        return v

    def num(self, key: str, default: float | None = None, positive: bool = False) -> float:
        if key not in self.obj:
            if default is None:
                raise self.err(key, "is required")
            return default
        v = self.obj[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise self.err(key, "must be a finite number")
        if positive and v <= 0:
            raise self.err(key, "must be > 0")
        return float(v)


def _position(t: _Table, key: str, axis: int, landmarks: dict, default: float | None = None):
    """A coordinate (mm, axis 0 = x, 1 = y): a number or "landmark [+|- mm]"."""
    v = t.obj.get(key)
    if not isinstance(v, str):
        return t.num(key, default)
    m = _POS_RE.match(v)
    if not m or m["name"] not in landmarks:
        known = ", ".join(repr(n) for n in landmarks) or "none"
        raise t.err(key, f"{v!r} is not a number nor 'landmark [+|- mm]' (landmarks: {known})")
    x = float(landmarks[m["name"]][axis])
    if m["sign"]:
        x = x + float(m["mm"]) if m["sign"] == "+" else x - float(m["mm"])
    return x


def _import_anatomy(folder: Path, name: str) -> ModuleType:
    path = folder / "anatomy.py"
    if not path.is_file():
        raise RegionError(folder, None, "a region folder needs an anatomy.py")
    if folder.parent == REGIONS_DIR:
        module = importlib.import_module(f"husp.phantom.regions.{name}.anatomy")
    else:  # a folder elsewhere (a region in the making, the tests)
        spec = importlib.util.spec_from_file_location(f"husp_region_{name}_anatomy", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    if not callable(getattr(module, "phantom", None)):
        raise RegionError(path, None, "must define phantom(spacing_mm) -> Phantom")
    landmarks = getattr(module, "LANDMARKS", {})
    if not isinstance(landmarks, dict):
        raise RegionError(path, "LANDMARKS", "must be a dict of name -> (x, y, z) mm")
    return module


def _teaching(folder: Path, t: _Table) -> dict[str, str]:
    rel = t.str("teaching", required=False, default="teaching")
    p = Path(rel)
    if p.is_absolute() or ".." in p.parts:
        raise t.err("teaching", f"must be a folder inside the region folder, got {rel!r}")
    texts = {}
    for name in TEACHING_TEXTS:
        f = folder / p / f"{name}.md"
        try:
            texts[name] = f.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise t.err("teaching", f"{rel}/{name}.md cannot be read: {e}") from e
        if not texts[name].strip():
            raise t.err("teaching", f"{rel}/{name}.md is empty")
    return texts


def _target(file: Path, obj, where: str, landmarks: dict) -> TargetSpec:
    allowed = {f.name for f in fields(TargetSpec)}
    t = _Table(file, obj, where, allowed)
    target_id = t.str("id")
    if not _ID_RE.match(target_id):
        raise t.err("id", "must be lower-case letters, digits, '_', '-', '.'")
    required = obj.get("required", [])
    if not isinstance(required, list) or not all(isinstance(s, str) and s for s in required):
        raise t.err("required", "must be a list of structure names")
    return TargetSpec(
        id=target_id,
        title=t.str("title"),
        description=t.str("description"),
        x_r=_position(t, "x_r", 0, landmarks),
        y_r=_position(t, "y_r", 1, landmarks),
        yaw_deg=t.num("yaw_deg", 0.0),
        roll_deg=t.num("roll_deg", 0.0),
        pitch_deg=t.num("pitch_deg", 0.0),
        tolerance_mm=t.num("tolerance_mm", 4.0, positive=True),
        tolerance_deg=t.num("tolerance_deg", 10.0, positive=True),
        required=list(required),
    )


def _axis_words(t: _Table) -> dict[str, str] | None:
    if "axis_words" not in t.obj:
        return None
    w = _Table(t.file, t.obj["axis_words"], f"{t.where}.axis_words", set(AXIS_WORDS))
    return {k: w.str(k) for k in AXIS_WORDS}


def load_region(folder: str | Path) -> Region:
    """Read one region folder (its cases.toml, teaching text and anatomy module)."""
    folder = Path(folder).resolve()
    name = folder.name
    file = folder / CASES_FILE
    if not _NAME_RE.match(name):
        raise RegionError(folder, None, "a region folder's name must be [a-z][a-z0-9_-]*")
    try:
        raw = tomllib.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise RegionError(file, None, f"cannot be read: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise RegionError(file, None, f"not valid TOML: {e}") from e
    top = _Table(file, raw, "(top level)", {"region", "cases"})
    if "region" not in raw:
        raise top.err("region", "is required")
    region_keys = {"order", "spacing_mm", "probe", "bmode", "axis_words"}
    r = _Table(file, raw["region"], "region", region_keys)
    order = raw["region"].get("order", 100)
    if isinstance(order, bool) or not isinstance(order, int):
        raise r.err("order", "must be an integer")
    probe_keys = ("width_mm", "depth_mm", "mm_per_px")
    probe_t = _Table(file, raw["region"].get("probe"), "region.probe", set(probe_keys))
    probe = {k: probe_t.num(k, positive=True) for k in probe_keys}
    bmode_raw = raw["region"].get("bmode", {})
    bmode_t = _Table(file, bmode_raw, "region.bmode", {f.name for f in fields(BModeParams)})
    for k, v in bmode_raw.items():
        if k == "seed" and (isinstance(v, bool) or not isinstance(v, int)):
            raise bmode_t.err(k, "must be an integer")
        bmode_t.num(k)
    try:
        bmode = BModeParams(**bmode_raw)
    except ParamError as e:
        raise bmode_t.err(e.key, e.message) from None
    words = _axis_words(r)
    module = _import_anatomy(folder, name)
    landmarks = module.__dict__.get("LANDMARKS", {})

    cases_raw = raw.get("cases")
    if not isinstance(cases_raw, list) or not cases_raw:
        raise top.err("cases", "must be a list of at least one [[cases]] table")
    case_keys = {
        "id", "title", "description", "pad_origin_r", "sweep_x_r", "sweep_y_r", "teaching",
        "targets",
    }  # fmt: skip
    cases = []
    for i, obj in enumerate(cases_raw):
        c = _Table(file, obj, f"cases[{i}]", case_keys)
        case_id = c.str("id")
        if not _ID_RE.match(case_id):
            raise c.err("id", "must be lower-case letters, digits, '_', '-', '.'")
        origin = obj.get("pad_origin_r")
        if isinstance(origin, str):  # a landmark: its x and y
            origin = [origin, origin]
        if not isinstance(origin, list) or len(origin) != 2:
            raise c.err("pad_origin_r", "must be a landmark or [x, y] (mm or landmarks)")
        xy = dict(zip("xy", origin, strict=True))
        o = _Table(file, xy, c.where + ".pad_origin_r", {"x", "y"})
        targets_raw = obj.get("targets")
        if not isinstance(targets_raw, list) or not targets_raw:
            raise c.err("targets", "must be a list of at least one [[cases.targets]] table")
        targets = [
            _target(file, t, f"cases[{i}].targets[{j}]", landmarks)
            for j, t in enumerate(targets_raw)
        ]
        text = _teaching(folder, c)
        cases.append(
            CaseSpec(
                id=case_id,
                title=c.str("title"),
                description=c.str("description"),
                region=name,
                pad_origin_r=(_position(o, "x", 0, landmarks), _position(o, "y", 1, landmarks)),
                targets=targets,
                anatomy=text["anatomy"],
                reading=text["reading"],
                mistakes=text["mistakes"],
                sweep_x_r=_position(c, "sweep_x_r", 0, landmarks, 30.0),
                sweep_y_r=_position(c, "sweep_y_r", 1, landmarks, 50.0),
                axis_words=words,
            )
        )
    return Region(
        name, folder, module, r.num("spacing_mm", positive=True), probe, bmode, cases, order
    )


def discover(root: str | Path = REGIONS_DIR) -> dict[str, Region]:
    """Every region folder under root (one with a cases.toml), in their `order` (then name).
    Case ids are unique across regions."""
    regions = [load_region(p) for p in sorted(Path(root).iterdir()) if (p / CASES_FILE).is_file()]
    regions.sort(key=lambda r: (r.order, r.name))
    seen: dict[str, str] = {}
    for r in regions:
        for c in r.cases:
            if c.id in seen:
                raise RegionError(
                    r.folder / CASES_FILE, c.id, f"case id already used by region {seen[c.id]!r}"
                )
            seen[c.id] = r.name
    return {r.name: r for r in regions}


REGIONS: dict[str, Region] = discover()
CASES: list[CaseSpec] = [c for r in REGIONS.values() for c in r.cases]
