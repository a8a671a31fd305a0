"""The formed image's numpy steps in bands of rows (husp.scanner.banded, docs/image-engine.md
§2d "Cost"): each the same values, bit for bit, as the one call on the whole image it
replaces, on images large enough to be cut into bands (husp.cases.bands), and bad input a
clear error."""

import numpy as np
import pytest

from husp.cases import bands
from husp.scanner import banded

H, W = 301, 257  # over bands.MIN_BAND_PIXELS: two bands on two cores


def complex_image(seed: int, shape=(H, W)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(np.complex64)


def test_the_images_are_cut_into_bands():
    assert len(bands.edges(H, H * W)) == min(2, bands.WORKERS)


def test_take_is_np_takes_for_each_table():
    rng = np.random.default_rng(1)
    codes = rng.integers(0, 256, (H, W), dtype=np.uint8)
    labels = rng.integers(0, 9, (H, W), dtype=np.uint8)
    lut = rng.uniform(0, 2, 256).astype(np.float32)
    alpha = rng.uniform(0, 1, 9).astype(np.float32)
    bone = rng.integers(0, 2, 9).astype(bool)
    got = banded.take([(lut, codes), (alpha, labels), (bone, labels)])
    for out, (t, i) in zip(got, [(lut, codes), (alpha, labels), (bone, labels)], strict=True):
        want = np.take(t, i)
        assert out.dtype == want.dtype and np.array_equal(out, want)


def test_take_refuses_an_index_outside_its_table_and_images_of_two_shapes():
    labels = np.full((H, W), 9, np.uint8)
    with pytest.raises(ValueError, match="outside a table of 9"):
        banded.take([(np.zeros(9, np.float32), labels)])
    with pytest.raises(ValueError, match="shape|index images"):
        banded.take([(np.zeros(256), labels), (np.zeros(256), labels[:-1])])


@pytest.mark.parametrize("dy, dx", [(0, 0), (17, 5), (H - 1, W - 1), (150, 0)])
def test_add_rolled_is_the_field_plus_the_rolled_period(dy, dx):
    field, period = complex_image(2), complex_image(3)
    kept = field.copy()
    got = banded.add_rolled(field, period, dy, dx, 0.37)
    want = field + np.roll(period, (-dy, -dx), (0, 1)) * np.float32(0.37)
    assert np.array_equal(got, want)
    assert np.array_equal(field, kept)  # the kept field is left as it was
    with pytest.raises(ValueError, match="period"):
        banded.add_rolled(field, period[:-1], 0, 0, 1.0)


def test_scale_rows_is_the_field_times_the_amplitude_and_row_norm():
    field = complex_image(4)
    rng = np.random.default_rng(5)
    amp = rng.uniform(0, 3, (H, W)).astype(np.float32)
    norm = rng.uniform(0.5, 2, (H, 1)).astype(np.float32)
    want = field * (amp * norm)
    assert np.array_equal(banded.scale_rows(field, amp, norm), want)
    with pytest.raises(ValueError, match="scale rows"):
        banded.scale_rows(field, amp[:, :-1], norm)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_noise_added_to_a_kept_field_is_the_frames_noise(engine):
    from husp.cases import kernel
    from husp.scanner.receiver_noise import ReceiverNoise

    if engine == "fast" and not kernel.available():
        pytest.skip("render kernels not built")
    noise, field = ReceiverNoise(engine), complex_image(6, (120, 300))
    for frame in (0, 1, 7):
        want = field + noise.frame(300, 120, 1.5, 4.0, 11, frame, 0.02)
        assert np.array_equal(noise.added_to(field, 1.5, 4.0, 11, frame, 0.02), want)


def test_multiply_is_the_product():
    field = complex_image(7)
    amp = np.random.default_rng(8).uniform(0, 3, (H, W)).astype(np.float32)
    got = banded.multiply(field, amp)
    assert got.dtype == np.complex64 and np.array_equal(got, field * amp)
    with pytest.raises(ValueError, match="multiply"):
        banded.multiply(field, amp[:-1])


def test_rows_holding_is_each_values_span_of_rows():
    """Values split across the two bands, one in a single row, one in the first band only,
    zeros and negatives left out: np.unique and each value's first and last row."""
    corr = np.zeros((H, W), np.float32)
    corr[10:40, 5:9] = 1.6
    corr[250:260, 100] = 1.6  # the same value in the other band: one span over both
    corr[150, 7] = 0.8  # one row, at the bands' cut
    corr[20:30, 200:] = 2.5
    corr[5, 5] = -1.0
    got = banded.rows_holding(corr)
    assert list(got) == [float(np.float32(x)) for x in (0.8, 1.6, 2.5)]
    for v, (first, last) in got.items():
        rows = np.nonzero((corr == np.float32(v)).any(axis=1))[0]
        assert (first, last) == (rows[0], rows[-1])
    assert banded.rows_holding(np.zeros((H, W), np.float32)) == {}
