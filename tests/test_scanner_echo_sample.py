"""The echo model's volumes sampled at once, in power (husp_echo_sample.c via
husp.cases.kernel.echo_sample, docs/image-engine.md §2d stage 1), on the plain plane and
through a sampling map, against the numpy reference (husp.scanner.echo_sample: scipy's
reslice of each volume's power, coded back): within float rounding of a threshold, inside,
beyond the grid and at points that are not finite; a one-voxel bright sheet keeps its power
between voxel centres, which the codes' own trilinear mean did not; and the scanner's stage
1 under a map takes each code from its own volume."""

import numpy as np
import pytest

from husp.cases import kernel
from husp.cases.engine import ImageEngine
from husp.cases.format.echo import (
    amplitude_to_code,
    code_power_thresholds,
    code_to_power_lut,
    power_to_code,
)
from husp.cases.reslice import plane_to_index, reslice
from husp.cases.volume import Volume
from husp.scanner.beyond import inside_data
from husp.scanner.echo_sample import EchoSampler
from husp.scanner.state import ConsoleSettings, ScanState
from husp.tissue.warp import warped_reslice
from tests.scanner_fixtures import echo_case

pytestmark = pytest.mark.skipif(not kernel.available(), reason="render kernels not built")

SHAPE = (30, 64, 80)


def textured_volumes(n: int = 3) -> list[Volume]:
    rng = np.random.default_rng(4)
    geo = (np.array([-3.0, -6.4, 0.0]), [0.1, 0.1, 0.1], np.eye(3))
    return [Volume(rng.integers(0, 256, SHAPE, dtype=np.uint8), *geo) for _ in range(n)]


def a_plane() -> np.ndarray:
    """Image pixel (u, v, 0, 1) -> recording mm: a tilted, rotated plane of 0.04 mm pixels."""
    c, s = np.cos(0.3), np.sin(0.3)
    m = np.eye(4)
    m[:3, 0] = 0.04 * np.array([0.1, c, s * 0.2])
    m[:3, 1] = 0.04 * np.array([0.05, -s * 0.2, c])
    m[:3, 3] = [-2.5, -6.0, 0.3]
    return m


def a_map(h: int, w: int, seed: int):
    """A pressed map: the pixel's place displaced smoothly and by pixel noise, the last rows
    pushed beyond the data, two points not finite."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    mu = u + 4.0 * np.sin(v / 23.0) + rng.normal(0, 0.4, (h, w))
    mv = v - 9.0 * np.exp(-(((u - w / 2) / 30.0) ** 2)) + rng.normal(0, 0.4, (h, w))
    mv[-10:] += 200.0
    mu[5, 5] = np.nan
    mv[7, 9] = np.nan
    return mu.astype(np.float32), mv.astype(np.float32)


def test_the_volumes_at_once_are_each_volume_sampled_in_power():
    vols, plane = textured_volumes(), a_plane()
    mu, mv = a_map(80, 120, 1)
    got = kernel.echo_sample([x.data for x in vols], plane_to_index(vols[0], plane), mu, mv)
    want = EchoSampler(vols, "reference").sample(plane, 120, 80, (mu, mv))
    lut = code_to_power_lut()
    for x, g, ref in zip(vols, got, want, strict=True):
        # the reference spelled out: scipy's map_coordinates of the power, coded back
        by_hand = power_to_code(warped_reslice(Volume(lut[x.data], x.origin, x.spacing,
                                                      x.directions), plane, mu, mv, order=1,
                                               engine="reference"))  # fmt: skip
        assert np.array_equal(ref, by_hand)
        assert np.abs(g.astype(int) - ref.astype(int)).max() <= 1  # float rounding
        assert np.mean(g == ref) > 0.999
        # not the codes' trilinear mean: on random codes the two differ almost everywhere
        in_db = warped_reslice(x, plane, mu, mv, order=1, engine="reference")
        assert np.mean(np.abs(g.astype(int) - in_db.astype(int)) > 1) > 0.5
    inside = got[0][:-10] > 0
    assert inside.mean() > 0.9  # mostly inside the grid: the sums were tested
    assert not got[0][-10:].any() and got[0][5, 5] == 0 and got[0][7, 9] == 0


def test_the_volumes_not_coded_come_as_their_amplitude():
    """`coded=1`: the first volume's codes as before, the others the amplitude of the sum in
    power (float32, no code): the reference's square root of scipy's sum, to float
    rounding, 0 beyond the grid and at points that are not finite."""
    vols, plane = textured_volumes(), a_plane()
    mu, mv = a_map(80, 120, 6)
    a = plane_to_index(vols[0], plane)
    got = kernel.echo_sample([x.data for x in vols], a, mu, mv, coded=1)
    want = EchoSampler(vols, "reference").sample(plane, 120, 80, (mu, mv), coded=1)
    all_coded = kernel.echo_sample([x.data for x in vols], a, mu, mv)
    assert got[0].dtype == np.uint8 and np.array_equal(got[0], all_coded[0])
    for g, ref in zip(got[1:], want[1:], strict=True):
        assert g.dtype == np.float32 and ref.dtype == np.float32
        np.testing.assert_allclose(g, ref, rtol=2e-5, atol=0)
        assert (g > 0).mean() > 0.8 and g[5, 5] == 0 and not g[-10:].any()
    with pytest.raises(ValueError, match="coded"):
        kernel.echo_sample([x.data for x in vols], a, mu, mv, coded=4)
    # the last summed in amplitude (a coherent echo): scipy's sum of the amplitudes
    got = kernel.echo_sample([x.data for x in vols], a, mu, mv, coded=1, in_amplitude=(2,))
    want = EchoSampler(vols, "reference").sample(plane, 120, 80, (mu, mv), coded=1,
                                                 in_amplitude=(2,))  # fmt: skip
    np.testing.assert_allclose(got[2], want[2], rtol=1e-4, atol=1e-30)  # float weights
    root_of_power = EchoSampler(vols, "reference").sample(plane, 120, 80, (mu, mv), coded=1)[2]
    inside = want[2] > 0
    assert np.mean(np.abs(want[2][inside] / root_of_power[inside] - 1) > 1e-3) > 0.9
    assert np.all(want[2][inside] <= root_of_power[inside] * (1 + 1e-5))  # the mean's bound
    for bad in ((0,), (3,)):
        with pytest.raises(ValueError, match="in_amplitude"):
            kernel.echo_sample([x.data for x in vols], a, mu, mv, coded=1, in_amplitude=bad)


def sheet_volume(level_db: float) -> Volume:
    """Muscle-like codes with one plane of voxels (z = 12) `level_db` over them: a septum or
    a sheath thinner than a voxel, as the echo model stores it."""
    data = np.full(SHAPE, 150, np.uint8)
    data[:, :, 12] = 150 + int(round(level_db / 0.5))
    return Volume(data, np.zeros(3), [0.1, 0.1, 0.1], np.eye(3))


@pytest.mark.parametrize("engine", ["fast", "reference"])
@pytest.mark.parametrize("level_db", [10.0, 20.0])
def test_a_thin_bright_sheet_keeps_its_power_between_voxel_centres(engine, level_db):
    """The sheet sampled on a plane across it, rows down the beam every 0.01 voxel over the
    two voxels about it: the mean power over the rows is what the volume stores there (the
    trilinear sum in power keeps it; the codes' rounding, +-0.25 dB a pixel, averages out),
    the sheet's own part within 5 % (measured 1.001 at 10 dB, 1.003 at 20 dB); the codes'
    own trilinear mean kept 0.65 of it at 10 dB, 0.41 at 20 dB (the logarithmic mean of
    two powers)."""
    vol = sheet_volume(level_db)
    plane = np.eye(4)
    plane[:3, 0] = [0.0, 0.1, 0.0]  # across the image: y, a voxel a pixel
    plane[:3, 1] = [0.0, 0.0, 0.001]  # down the beam: z, 0.01 voxel a row
    plane[:3, 3] = [1.0, 0.0, 1.1]  # rows from z = 11 to 13 voxels
    w, h = 40, 200
    codes = EchoSampler([vol], engine).sample(plane, w, h)[0]
    lut = code_to_power_lut().astype(np.float64)
    base, top = lut[150], lut[vol.data[0, 0, 12]]
    # the rows span two voxels: the sheet's one of (top - base) over the base's two
    want = (2.0 * base + (top - base)) / 2.0
    kept = lut[codes].mean() / want
    sheet_kept = (lut[codes].mean() - base) / (want - base)  # the sheet's own part
    in_codes = lut[np.rint(reslice(Volume(vol.data.astype(np.float32), vol.origin, vol.spacing,
                                          vol.directions), plane, w, h, order=1,
                                   engine="reference")).astype(int)]  # fmt: skip
    sheet_kept_in_db = (in_codes.mean() - base) / (want - base)
    print(f"{level_db} dB: the sheet's {sheet_kept:.3f}, in dB {sheet_kept_in_db:.3f}")
    assert abs(kept - 1.0) < 0.03, kept
    assert abs(sheet_kept - 1.0) < 0.05, sheet_kept
    assert sheet_kept_in_db < 0.7  # the test tells the two apart


def test_each_codes_power_is_coded_back_to_it():
    """power_to_code is the inverse of the scale (code 0 is no echo) and rounds as the
    build's amplitude_to_code does (the midpoints in dB), in the kernel as in numpy."""
    lut = code_to_power_lut()
    assert np.array_equal(power_to_code(lut), np.arange(256))
    t = code_power_thresholds()
    assert np.array_equal(power_to_code(t), np.arange(1, 256))
    below = np.nextafter(t, np.float32(0))
    assert np.array_equal(power_to_code(below), np.arange(255))
    rng = np.random.default_rng(5)
    amp = (10.0 ** rng.uniform(-4.4, 1.8, 10000)).astype(np.float32)
    assert np.abs(power_to_code(amp * amp).astype(int) - amplitude_to_code(amp)).max() <= 1
    assert np.mean(power_to_code(amp * amp) == amplitude_to_code(amp)) > 0.999


def test_stage_one_under_a_map_takes_each_code_from_its_volume():
    """Scanner.sample under a map, compiled (one pass) against the reference (scipy a
    volume): the diffuse and specular images (they differ: uniform tissue, a bone's top)."""
    case = echo_case()
    scan = ScanState(ConsoleSettings(gain_db=3.0), pressure_n=6.0, t_s=0.01)
    out = {}
    for k in ("fast", "reference"):
        engine = ImageEngine(case, synthesis="always", kernels=k)
        sc = engine.scanner
        plane = engine.plane(case.targets[0].pose)
        view = sc.view(scan.console)
        h, w = view.height_px, view.width_px
        mu, mv = a_map(h, w, 2)
        labels = warped_reslice(case.labels, plane, mu, mv, order=0, engine=k)
        out[k] = sc.sample(plane, view, labels, (mu, mv), None)
    for i in (0, 1):  # diffuse, specular amplitude
        f, r = out["fast"][i], out["reference"][i]
        assert np.mean(f == r) > 0.999 and np.allclose(f, r, rtol=0.07)
    assert not np.allclose(out["fast"][0], out["fast"][1])


def test_the_inside_mask_is_the_datas_own_test():
    """The pixels the one pass says lie in the grid are husp.scanner.beyond.inside_data's
    (what stage 1 extends the deepest tissue below): the points pushed past the data, those
    not finite, and no other."""
    vols, plane = textured_volumes(), a_plane()
    mu, mv = a_map(80, 120, 3)
    inside = np.empty(mu.shape, bool)
    kernel.echo_sample([x.data for x in vols], plane_to_index(vols[0], plane), mu, mv, inside)
    want = inside_data(vols[0], plane, mu.astype(np.float64), mv.astype(np.float64))
    assert np.array_equal(inside, want)
    assert not inside[-10:].any() and not inside[5, 5] and inside.mean() > 0.8
    with pytest.raises(ValueError, match="inside"):
        kernel.echo_sample([vols[0].data], np.eye(3, 4), mu, mv, np.empty((3, 3), bool))


def test_volumes_that_differ_are_refused():
    d, e, _ = (x.data for x in textured_volumes())
    assert kernel.echo_sample_supports([d, e])
    assert not kernel.echo_sample_supports([d, d[:, :-1]])  # another shape
    assert not kernel.echo_sample_supports([d, d.astype(np.uint16)])
    assert not kernel.echo_sample_supports([d] * 5)
    mu = np.zeros((4, 4), np.float32)
    with pytest.raises(ValueError, match="one shape and layout"):
        kernel.echo_sample([d, d[:, :-1]], np.eye(3, 4), mu, mu)
    with pytest.raises(ValueError, match="one \\(H, W\\) shape"):
        kernel.echo_sample([d], np.eye(3, 4), mu, mu[:3])


def test_the_plain_plane_at_once_is_each_volume_resliced_in_power():
    """The plain plane's three volumes in one pass (husp_echo_sample_rows_u8 without a map)
    against the reference (scipy's reslice of each one's power, coded back): within one
    code, mostly equal, the pixels beyond the grid filled and flagged outside."""
    vols = textured_volumes()
    plane = a_plane()
    plane[:3, 3] += [0.0, 0.0, -1.0]  # the top rows above the grid
    w, h = 120, 80
    inside = np.empty((h, w), bool)
    got = kernel.echo_sample_plane([x.data for x in vols], plane_to_index(vols[0], plane), w, h,
                                   inside)  # fmt: skip
    want = EchoSampler(vols, "reference").sample(plane, w, h)
    for g, ref in zip(got, want, strict=True):
        assert np.abs(g.astype(int) - ref.astype(int)).max() <= 1
        assert np.mean(g == ref) > 0.999
    u, v = np.arange(w, dtype=np.float64)[None, :], np.arange(h, dtype=np.float64)[:, None]
    assert np.array_equal(inside, inside_data(vols[0], plane, u, v))
    assert 0.02 < 1.0 - inside.mean() < 0.95 and not got[0][~inside].any()
