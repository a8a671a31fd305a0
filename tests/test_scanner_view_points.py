"""The sampling map carried onto a view's pixels (husp.scanner.view, docs/image-engine.md
§2d): the separable bilinear interpolation against scipy's map_coordinates (order 1, mode
"nearest"), which it replaced, on zoomed, deeper and path-above views and odd maps."""

import numpy as np
import pytest
from scipy import ndimage

from husp.cases import kernel
from husp.cases.format import ProbeGeometry
from husp.scanner.state import ConsoleSettings
from husp.scanner.view import bilinear_on_grid, view_of

PROBE = ProbeGeometry(width_mm=38.0, depth_mm=30.0, mm_per_px=0.25)


def reference_points(view, probe, map_u, map_v, rows_mm=None):
    """The former View.points_of: map_coordinates on the broadcast grid."""
    m0, s = probe.mm_per_px, view.mm_per_px
    h0, w0 = map_u.shape
    z = view.row_depths_mm() if rows_mm is None else np.asarray(rows_mm, dtype=np.float64)
    bu = (view.left_mm + s * np.arange(view.width_px)) / m0
    bv = z / m0
    grid = np.broadcast_arrays(bv[:, None], bu[None, :])
    du = map_u.astype(np.float64) - np.arange(w0)[None, :]
    dv = map_v.astype(np.float64) - np.arange(h0)[:, None]
    su = grid[1] + ndimage.map_coordinates(du, grid, order=1, mode="nearest")
    sv = grid[0] + ndimage.map_coordinates(dv, grid, order=1, mode="nearest")
    return (((su * m0 - view.left_mm) / s).astype(np.float32),
            ((sv * m0 - view.top_mm) / s).astype(np.float32))  # fmt: skip


def a_map(seed: int):
    """A pressed map: smooth displacement plus pixel-scale detail (bilinear's weights show)."""
    rng = np.random.default_rng(seed)
    h, w = PROBE.height_px, PROBE.width_px
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    du = 3.0 * np.sin(u / 17.0) * np.exp(-v / 60.0) + rng.normal(0, 0.3, (h, w))
    dv = -8.0 * np.exp(-(((u - w / 2) / 30.0) ** 2)) * (1 - v / h) + rng.normal(0, 0.3, (h, w))
    return (u + du).astype(np.float32), (v + dv).astype(np.float32)


@pytest.mark.parametrize(
    "console, rows_mm",
    [
        (ConsoleSettings(zoom=2), None),
        (ConsoleSettings(zoom=2.5, zoom_centre_mm=(5.0, 22.0)), None),
        (ConsoleSettings(depth_mm=60), None),  # below the base image: its last row goes on
        (ConsoleSettings(depth_mm=20, zoom=3), None),
        (ConsoleSettings(zoom=2, zoom_centre_mm=(19.0, 25.0)), np.linspace(0.1, 12.0, 40)),
    ],
)
@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_the_map_on_the_view_is_map_coordinates_bilinear(console, rows_mm, engine):
    if engine == "fast" and not kernel.available():
        pytest.skip("render kernels not built")
    view = view_of(PROBE, console)
    map_u, map_v = a_map(3)
    got = view.points_of(PROBE, map_u, map_v, rows_mm, engine=engine)
    ref = reference_points(view, PROBE, map_u, map_v, rows_mm)
    for g, r in zip(got, ref, strict=True):
        assert g.shape == r.shape and g.dtype == np.float32
        scale = max(1.0, float(np.max(np.abs(r))))
        assert np.max(np.abs(g - r)) <= 2e-7 * scale * 4  # a few float32 ulps
    if engine == "fast":  # the compiled pass is the numpy code's sums, operation for operation
        numpy = view.points_of(PROBE, map_u, map_v, rows_mm, engine="reference")
        for g, r in zip(got, numpy, strict=True):
            assert np.array_equal(g, r)


@pytest.mark.skipif(not kernel.available(), reason="render kernels not built")
def test_the_compiled_view_points_go_in_bands_and_refuse_odd_maps():
    """A view large enough for two bands of rows (husp.cases.bands) is the numpy code's too;
    maps of two shapes are a ValueError."""
    probe = ProbeGeometry(width_mm=38.0, depth_mm=45.0, mm_per_px=0.063)
    rng = np.random.default_rng(8)
    h, w = probe.height_px, probe.width_px
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    # float32, as the tissue's maps are (the kernel reads them so)
    map_u = (u + rng.normal(0, 0.5, (h, w))).astype(np.float32)
    map_v = (v + rng.normal(0, 0.5, (h, w))).astype(np.float32)
    view = view_of(probe, ConsoleSettings(zoom=2))
    fast = view.points_of(probe, map_u, map_v, engine="fast")
    numpy = view.points_of(probe, map_u, map_v, engine="reference")
    assert np.array_equal(fast[0], numpy[0]) and np.array_equal(fast[1], numpy[1])
    with pytest.raises(ValueError, match="view points"):
        kernel.view_points(map_u, map_v[:-1], np.arange(3.0), np.arange(4.0), 1, 1, 0, 0)


def test_the_grid_interpolation_clamps_at_the_edges_and_takes_one_row_images():
    img = np.arange(12, dtype=np.float64).reshape(3, 4)
    rows, cols = np.array([-1.0, 0.0, 0.5, 2.0, 7.0]), np.array([-3.0, 1.25, 3.0, 9.0])
    grid = np.broadcast_arrays(rows[:, None], cols[None, :])
    ref = ndimage.map_coordinates(img, grid, order=1, mode="nearest")
    assert np.allclose(bilinear_on_grid(img, rows, cols), ref, atol=1e-12)
    one = img[:1]
    ref1 = ndimage.map_coordinates(one, np.broadcast_arrays(rows[:, None], cols[None, :]),
                                   order=1, mode="nearest")  # fmt: skip
    assert np.allclose(bilinear_on_grid(one, rows, cols), ref1, atol=1e-12)
