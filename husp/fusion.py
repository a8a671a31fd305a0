"""Python binding of the C dual EKF (firmware/fusion/, docs/fusion.md) through ctypes.

There is one implementation of the filter, in C; this module only moves data in and out:

    from husp.fusion import FusionParams, DualEKF, run_recording
    ekf = DualEKF(FusionParams())          # defaults come from husp_fusion_default_params
    ekf.start(acc0, mag0)
    flags = ekf.update(gyr, acc, mag, dt)  # rad/s, m/s^2, uT (probe frame), s
    roll, pitch, yaw = ekf.euler           # rad
    res = run_recording(gyr, acc, mag, dt)  # (N, 3) arrays in, the loop runs in C
    res.euler, res.quat, res.flags, res.bias
    FusionParams(variant="improved", improved={"features": 0, "rest_time": 3.0})
                                           # the improved variant's own parameters

The shared library is build/firmware/libhusp_fusion.so (`make firmware`), or the file
named by $HUSP_FUSION_LIB.
"""

from __future__ import annotations

import ctypes
import dataclasses
import enum
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from husp.paths import firmware_build_dir

_c_float3 = ctypes.c_float * 3


class FusionLibraryError(RuntimeError):
    """The C fusion library is missing or does not match this binding."""


class Flag(enum.IntFlag):
    """Status bits returned by each update (HUSP_FLAG_* in husp_fusion.h)."""

    NONE = 0
    NOT_STARTED = 1 << 0
    GYRO_INVALID = 1 << 1
    ACC_REJECTED = 1 << 2
    MAG_REJECTED = 1 << 3
    MAG_MISSING = 1 << 4
    GIMBAL = 1 << 5
    STATE_RESET = 1 << 6
    DT_INVALID = 1 << 7
    LEARNING_REF = 1 << 8
    BAD_ARG = 1 << 9
    YAW_REINIT = 1 << 10
    NUMERIC = 1 << 11
    IMP_REST = 1 << 16  # improved variant: at rest, gyro bias learnt this step
    IMP_MAG_DISTURBED = 1 << 17  # improved variant: field norm/dip off, no heading correction


VARIANTS = {"paper": 0, "improved": 1}
_VARIANT_NAMES = {i: k for k, i in VARIANTS.items()}

#: The improved variant's steps (HUSP_IMP_* in husp_improved_params.h), the bits of
#: FusionParams.improved["features"], in the order of the ablation.
IMPROVED_FEATURES = {
    "bias3": 1 << 0,
    "exact": 1 << 1,
    "midstamp": 1 << 2,
    "acc_adapt": 1 << 3,
    "rest_acc": 1 << 4,
    "mag_gate": 1 << 5,
    "mag_heading": 1 << 6,
    "gyro_err": 1 << 7,
    "acc_lpf": 1 << 8,
}
IMPROVED_ALL = (1 << 9) - 1

_IMPROVED_FLOATS = (
    "rest_gyro_th", "rest_acc_th", "rest_time", "rest_tau", "bias_tau", "bias_max",
    "acc_sd_min", "acc_k_norm", "acc_k_gyro", "mag_norm_th", "mag_dip_th", "heading_sd",
    "gyro_sd_min", "gyro_k_rate", "acc_lpf_tau", "yaw_rate_sd", "rate_ref",
)  # fmt: skip


class _CImproved(ctypes.Structure):
    """Mirror of HuspImprovedParams (husp_improved_params.h)."""

    _fields_ = [("features", ctypes.c_uint32)] + [(n, ctypes.c_float) for n in _IMPROVED_FLOATS]


class _CParams(ctypes.Structure):
    """Mirror of HuspFusionParams (husp_fusion.h); checked against C's sizeof at load."""

    _fields_ = [
        ("variant", ctypes.c_int32),
        ("gyro_var", _c_float3),
        ("acc_var", _c_float3),
        ("mag_var", _c_float3),
        ("bias_var_rate", ctypes.c_float),
        ("gravity", ctypes.c_float),
        ("ref_field", _c_float3),
        ("learn_ref_samples", ctypes.c_uint32),
        ("init_tilt_var", ctypes.c_float),
        ("init_yaw_var", ctypes.c_float),
        ("init_bias", ctypes.c_float),
        ("init_bias_var", ctypes.c_float),
        ("gyro_range", ctypes.c_float),
        ("acc_range", ctypes.c_float),
        ("mag_range", ctypes.c_float),
        ("dt_max", ctypes.c_float),
        ("gimbal_cos", ctypes.c_float),
        ("improved", _CImproved),
    ]


class _CState(ctypes.Structure):
    """Mirror of HuspFusionState."""

    _fields_ = [
        ("euler", _c_float3),
        ("quat", ctypes.c_float * 4),
        ("tilt_x", _c_float3),
        ("tilt_P", ctypes.c_float * 9),
        ("bias", ctypes.c_float),
        ("heading_P", ctypes.c_float * 4),
        ("ref_field", _c_float3),
        ("yaw_rate", ctypes.c_float),
        ("flags", ctypes.c_uint32),
        ("started", ctypes.c_uint32),
        ("gimbal", ctypes.c_uint32),
        ("learn_remaining", ctypes.c_uint32),
        ("n_updates", ctypes.c_uint32),
        ("n_gyro_invalid", ctypes.c_uint32),
        ("n_acc_rejected", ctypes.c_uint32),
        ("n_mag_rejected", ctypes.c_uint32),
        ("n_mag_missing", ctypes.c_uint32),
        ("n_gimbal", ctypes.c_uint32),
        ("n_resets", ctypes.c_uint32),
        ("n_dt_invalid", ctypes.c_uint32),
        ("variant", ctypes.c_int32),
        ("gyro_bias", _c_float3),
        ("rest", ctypes.c_uint32),
        ("n_rest", ctypes.c_uint32),
        ("n_mag_disturbed", ctypes.c_uint32),
    ]


_lib: ctypes.CDLL | None = None
_lib_path: Path | None = None


def library_path() -> Path:
    """Where the binding looks for the C library: $HUSP_FUSION_LIB, else the host build."""
    env = os.environ.get("HUSP_FUSION_LIB")
    return Path(env) if env else firmware_build_dir() / "libhusp_fusion.so"


def load_library() -> ctypes.CDLL:
    """Load (once) and check libhusp_fusion.so; FusionLibraryError says what to do."""
    global _lib, _lib_path
    path = library_path()
    if _lib is not None and _lib_path == path:
        return _lib
    if not path.is_file():
        raise FusionLibraryError(
            f"C fusion library not found: {path}. Run `make firmware` in the repository "
            "(or point HUSP_FUSION_LIB at a libhusp_fusion.so)."
        )
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        raise FusionLibraryError(f"cannot load {path}: {e}") from e
    _declare(lib)
    for name, mirror in (("params", _CParams), ("state", _CState), ("improved", _CImproved)):
        c_size = (lib.husp_improved_sizeof_params() if name == "improved"
                  else getattr(lib, f"husp_fusion_sizeof_{name}")())  # fmt: skip
        if c_size != ctypes.sizeof(mirror):
            raise FusionLibraryError(
                f"{path}: sizeof(HuspFusion{name.title()}) is {c_size} in C but "
                f"{ctypes.sizeof(mirror)} in husp/fusion.py: rebuild (`make firmware`) or "
                "update the binding's mirror of the struct"
            )
    c_flags = {lib.husp_fusion_flag_name(b).decode(): 1 << b for b in range(32)
               if lib.husp_fusion_flag_name(b)}  # fmt: skip
    py_flags = {f.name: int(f) for f in Flag if f.value}
    if c_flags != py_flags:
        raise FusionLibraryError(
            f"{path}: the flag bits differ between C ({c_flags}) and husp/fusion.py "
            f"({py_flags}): rebuild (`make firmware`) or update the binding's Flag"
        )
    _lib, _lib_path = lib, path
    return lib


def _declare(lib: ctypes.CDLL) -> None:
    P = ctypes.POINTER
    f32p, u32 = P(ctypes.c_float), ctypes.c_uint32
    lib.husp_fusion_sizeof_params.restype = ctypes.c_size_t
    lib.husp_fusion_sizeof_state.restype = ctypes.c_size_t
    lib.husp_fusion_sizeof_filter.restype = ctypes.c_size_t
    lib.husp_improved_sizeof_params.restype = ctypes.c_size_t
    lib.husp_fusion_default_params.argtypes = [P(_CParams)]
    lib.husp_fusion_default_params.restype = None
    lib.husp_fusion_variant_params.argtypes = [P(_CParams), ctypes.c_int32]
    lib.husp_fusion_variant_params.restype = None
    lib.husp_fusion_noise_from_rest.argtypes = [P(_CParams), ctypes.c_size_t, f32p, f32p, f32p]
    lib.husp_fusion_noise_from_rest.restype = ctypes.c_int
    lib.husp_fusion_init.argtypes = [ctypes.c_void_p, P(_CParams)]
    lib.husp_fusion_init.restype = ctypes.c_int
    lib.husp_fusion_params_check.argtypes = [P(_CParams)]
    lib.husp_fusion_params_check.restype = ctypes.c_char_p
    lib.husp_fusion_start.argtypes = [ctypes.c_void_p, f32p, f32p]
    lib.husp_fusion_start.restype = u32
    lib.husp_fusion_start_euler.argtypes = [ctypes.c_void_p, f32p]
    lib.husp_fusion_start_euler.restype = None
    lib.husp_fusion_update.argtypes = [ctypes.c_void_p, f32p, f32p, f32p, ctypes.c_float]
    lib.husp_fusion_update.restype = u32
    for name in ("husp_fusion_get_euler", "husp_fusion_get_quat"):
        getattr(lib, name).argtypes = [ctypes.c_void_p, f32p]
        getattr(lib, name).restype = None
    lib.husp_fusion_get_state.argtypes = [ctypes.c_void_p, P(_CState)]
    lib.husp_fusion_get_state.restype = None
    lib.husp_fusion_run.argtypes = [
        P(_CParams), ctypes.c_size_t, f32p, f32p, f32p, P(ctypes.c_uint8),
        f32p, ctypes.c_size_t, f32p, f32p, f32p, f32p, P(ctypes.c_uint32),
    ]  # fmt: skip
    lib.husp_fusion_run.restype = u32
    lib.husp_fusion_flag_name.argtypes = [ctypes.c_uint]
    lib.husp_fusion_flag_name.restype = ctypes.c_char_p


_defaults_cache: dict[str, dict[str, object]] = {}


def c_defaults(variant: str = "paper") -> dict[str, object]:
    """husp_fusion_variant_params as a dict: the ONE source of the default values."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {sorted(VARIANTS)}, not {variant!r}")
    if variant not in _defaults_cache:
        c = _CParams()
        load_library().husp_fusion_variant_params(ctypes.byref(c), VARIANTS[variant])
        _defaults_cache[variant] = _from_c_struct(c)
    return _defaults_cache[variant]


def _from_c_struct(c: _CParams) -> dict[str, object]:
    out: dict[str, object] = {}
    for name, ctype in _CParams._fields_:
        v = getattr(c, name)
        if name == "variant":
            out[name] = _VARIANT_NAMES.get(int(v), str(int(v)))
        elif ctype is _CImproved:
            out[name] = {"features": int(v.features)} | {
                n: float(getattr(v, n)) for n in _IMPROVED_FLOATS
            }
        elif issubclass(ctype, ctypes.Array):
            out[name] = tuple(float(x) for x in v)
        else:
            out[name] = v if isinstance(v, int) else float(v)
    return out


Vec3 = tuple[float, float, float]


@dataclass
class FusionParams:
    """HuspFusionParams. A field left at None takes the C default of the chosen variant
    (husp_fusion_variant_params), so C is the one source of every default.

    Units: variances per sample and axis; gyro (rad/s)^2, accelerometer (m/s^2)^2,
    magnetometer uT^2; bias_var_rate (rad/s)^2/s; ref_field uT (NED); ranges in sensor
    units; angles rad. docs/fusion.md has the table with the defaults and their sources.
    """

    variant: str = "paper"
    gyro_var: Vec3 | None = None
    acc_var: Vec3 | None = None
    mag_var: Vec3 | None = None
    bias_var_rate: float | None = None
    gravity: float | None = None
    ref_field: Vec3 | None = None
    learn_ref_samples: int | None = None
    init_tilt_var: float | None = None
    init_yaw_var: float | None = None
    init_bias: float | None = None
    init_bias_var: float | None = None
    gyro_range: float | None = None
    acc_range: float | None = None
    mag_range: float | None = None
    dt_max: float | None = None
    gimbal_cos: float | None = None
    #: The improved variant's own parameters (HuspImprovedParams): a dict of those to
    #: change, e.g. {"features": 0} or {"rest_time": 3.0}; the others keep C's defaults.
    improved: dict | None = None

    def __post_init__(self):
        defaults = c_defaults(self.variant)
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "improved":
                given = dict(v or {})
                unknown = set(given) - set(defaults["improved"])
                if unknown:
                    raise ValueError(f"unknown improved-variant parameter(s): {sorted(unknown)}")
                self.improved = defaults["improved"] | given
            elif v is None:
                setattr(self, f.name, defaults[f.name])
            elif isinstance(defaults[f.name], tuple):
                setattr(self, f.name, tuple(float(x) for x in np.asarray(v, dtype=float).ravel()))

    def to_c(self) -> _CParams:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {sorted(VARIANTS)}, not {self.variant!r}")
        c = _CParams()
        for name, ctype in _CParams._fields_:
            v = getattr(self, name)
            if name == "variant":
                c.variant = VARIANTS[v]
            elif ctype is _CImproved:
                features = int(v["features"])
                if not 0 <= features <= IMPROVED_ALL:
                    raise ValueError(
                        f"improved features {features:#x} outside 0..{IMPROVED_ALL:#x}"
                    )
                c.improved = _CImproved(features, *(float(v[n]) for n in _IMPROVED_FLOATS))
            elif issubclass(ctype, ctypes.Array):
                vals = [float(x) for x in np.asarray(v, dtype=float).ravel()]
                if len(vals) != ctype._length_:
                    raise ValueError(f"{name} needs {ctype._length_} values, got {len(vals)}")
                setattr(c, name, ctype(*vals))
            elif ctype is ctypes.c_uint32:
                if int(v) < 0:
                    raise ValueError(f"{name} must be >= 0")
                setattr(c, name, int(v))
            else:
                setattr(c, name, float(v))
        bad = load_library().husp_fusion_params_check(ctypes.byref(c))
        if bad is not None:
            name = bad.decode()
            value = (self.improved[name.split(".", 1)[1]] if name.startswith("improved.")
                     else getattr(self, name))  # fmt: skip
            raise ValueError(f"FusionParams.{name} is not valid: {value!r}")
        return c

    @classmethod
    def from_c(cls, c: _CParams) -> FusionParams:
        return cls(**_from_c_struct(c))

    def with_rest_noise(self, gyr=None, acc=None, mag=None) -> FusionParams:
        """A copy whose per-axis variances are those of samples recorded at rest (the
        paper's method; husp_fusion_noise_from_rest). Each argument is (N, 3) or None."""
        arrays = [None if a is None else _as_n3(a, nm) for a, nm in
                  ((gyr, "gyr"), (acc, "acc"), (mag, "mag"))]  # fmt: skip
        lengths = {len(a) for a in arrays if a is not None}
        if len(lengths) != 1:
            raise ValueError("give at least one of gyr/acc/mag, all with the same length")
        c = self.to_c()
        rc = load_library().husp_fusion_noise_from_rest(
            ctypes.byref(c), lengths.pop(), *(_ptr(a) for a in arrays)
        )
        if rc != 0:
            raise ValueError("rest samples must be finite and at least 2")
        return FusionParams.from_c(c)


@dataclass
class FusionState:
    """HuspFusionState as numpy arrays (see husp_fusion.h for each field)."""

    euler: np.ndarray
    quat: np.ndarray
    tilt_x: np.ndarray
    tilt_P: np.ndarray
    bias: float
    heading_P: np.ndarray
    ref_field: np.ndarray
    yaw_rate: float
    flags: Flag
    started: bool
    gimbal: bool
    learn_remaining: int
    counters: dict[str, int]
    variant: str
    gyro_bias: np.ndarray  # (3,) rad/s, probe frame: the all-axis bias + yaw-rate bias x b
    rest: bool  # the improved variant detects rest


@dataclass
class FusionResult:
    """A recording through the filter: per sample euler (N, 3) rad [roll, pitch, yaw],
    quat (N, 4) q(b->n) = (w, x, y, z), flags (N,) uint32 (Flag bits), bias (N,) rad/s (the
    bias of the rate about the vertical: b, plus x · bias3 in the improved variant)."""

    euler: np.ndarray
    quat: np.ndarray
    flags: np.ndarray
    bias: np.ndarray

    @property
    def euler_deg(self) -> np.ndarray:
        return np.degrees(self.euler)


def _as_n3(a, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float32)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    return arr


def _vec(a, n: int, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float32).ravel()
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} values, got shape {np.shape(a)}")
    return arr


def _ptr(a: np.ndarray | None, ctype=ctypes.c_float):
    return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctype))


class DualEKF:
    """One dual-EKF instance (a HuspFusion in C memory owned by this object)."""

    def __init__(self, params: FusionParams | None = None):
        self._lib = load_library()
        self.params = params if params is not None else FusionParams()
        size = self._lib.husp_fusion_sizeof_filter()
        self._mem = (ctypes.c_double * ((size + 7) // 8))()  # 8-byte aligned
        self._f = ctypes.cast(self._mem, ctypes.c_void_p)
        self._lib.husp_fusion_init(self._f, ctypes.byref(self.params.to_c()))

    def start(self, acc, mag) -> Flag:
        """Initial attitude from one sample (and the reference field if learning)."""
        return Flag(self._lib.husp_fusion_start(
            self._f, _ptr(_vec(acc, 3, "acc")), _ptr(None if mag is None else _vec(mag, 3, "mag"))
        ))  # fmt: skip

    def start_euler(self, euler) -> None:
        """Start from a known attitude [roll, pitch, yaw] (rad)."""
        self._lib.husp_fusion_start_euler(self._f, _ptr(_vec(euler, 3, "euler")))

    def update(self, gyr, acc, mag, dt: float) -> Flag:
        """One step; mag None means no magnetometer sample this step."""
        return Flag(self._lib.husp_fusion_update(
            self._f, _ptr(_vec(gyr, 3, "gyr")), _ptr(_vec(acc, 3, "acc")),
            _ptr(None if mag is None else _vec(mag, 3, "mag")), float(dt),
        ))  # fmt: skip

    @property
    def euler(self) -> np.ndarray:
        out = np.zeros(3, dtype=np.float32)
        self._lib.husp_fusion_get_euler(self._f, _ptr(out))
        return out.astype(float)

    @property
    def quat(self) -> np.ndarray:
        out = np.zeros(4, dtype=np.float32)
        self._lib.husp_fusion_get_quat(self._f, _ptr(out))
        return out.astype(float)

    @property
    def bias(self) -> float:
        return self.state().bias

    def state(self) -> FusionState:
        c = _CState()
        self._lib.husp_fusion_get_state(self._f, ctypes.byref(c))

        def arr(name, shape=None):
            a = np.array(getattr(c, name), dtype=float)
            return a.reshape(shape) if shape else a

        counters = {n: int(getattr(c, n)) for n, _ in _CState._fields_ if n.startswith("n_")}
        return FusionState(
            euler=arr("euler"), quat=arr("quat"), tilt_x=arr("tilt_x"),
            tilt_P=arr("tilt_P", (3, 3)), bias=float(c.bias), heading_P=arr("heading_P", (2, 2)),
            ref_field=arr("ref_field"), yaw_rate=float(c.yaw_rate), flags=Flag(c.flags),
            started=bool(c.started), gimbal=bool(c.gimbal), learn_remaining=int(c.learn_remaining),
            counters=counters, variant=_VARIANT_NAMES.get(c.variant, str(c.variant)),
            gyro_bias=arr("gyro_bias"), rest=bool(c.rest),
        )  # fmt: skip


def run_recording(
    gyr,
    acc,
    mag,
    dt,
    params: FusionParams | None = None,
    *,
    mag_valid=None,
    init_euler=None,
    ref_field=None,
) -> FusionResult:
    """A whole recording through the C filter (husp_fusion_run).

    gyr, acc, mag: (N, 3) probe-frame rad/s, m/s^2, uT; mag may be None (no magnetometer).
    dt: a scalar or (N,) array, dt[k] being the step ending at sample k. mag_valid: (N,)
    bool, False where there is no magnetometer sample. init_euler: start attitude (rad)
    instead of starting from the first sample; ref_field: [H_N, H_E, H_D] uT overriding
    params.ref_field (and switching off learning)."""
    lib = load_library()
    params = params if params is not None else FusionParams()
    if ref_field is not None:
        params = dataclasses.replace(
            params, ref_field=tuple(_vec(ref_field, 3, "ref_field")), learn_ref_samples=0
        )
    g = _as_n3(gyr, "gyr")
    n = len(g)
    a = _as_n3(acc, "acc")
    if len(a) != n:
        raise ValueError("gyr and acc must have the same length")
    m = None
    if mag is not None:
        m = _as_n3(mag, "mag")
        if len(m) != n:
            raise ValueError("mag must have the same length as gyr")
    valid = None
    if mag_valid is not None:
        valid = np.ascontiguousarray(np.asarray(mag_valid).ravel() != 0, dtype=np.uint8)
        if valid.shape != (n,):
            raise ValueError(f"mag_valid must have {n} values")
    dts = np.ascontiguousarray(np.atleast_1d(np.asarray(dt, dtype=np.float32)).ravel())
    if len(dts) not in (1, n):
        raise ValueError(f"dt must be a scalar or have {n} values")
    init = None if init_euler is None else _vec(init_euler, 3, "init_euler")

    euler = np.zeros((n, 3), dtype=np.float32)
    quat = np.zeros((n, 4), dtype=np.float32)
    bias = np.zeros(n, dtype=np.float32)
    flags = np.zeros(n, dtype=np.uint32)
    rc = lib.husp_fusion_run(
        ctypes.byref(params.to_c()), n, _ptr(g), _ptr(a), _ptr(m), _ptr(valid, ctypes.c_uint8),
        _ptr(dts), len(dts), _ptr(init), _ptr(euler), _ptr(quat), _ptr(bias),
        _ptr(flags, ctypes.c_uint32),
    )  # fmt: skip
    if n and rc & Flag.BAD_ARG:
        raise ValueError("husp_fusion_run rejected its arguments")
    return FusionResult(euler=euler.astype(float), quat=quat.astype(float), flags=flags,
                        bias=bias.astype(float))  # fmt: skip
