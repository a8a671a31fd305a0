"""Below the case's data the deepest tissue goes on (husp.scanner.beyond.extend_below,
docs/image-engine.md §2d stage 1): each column's last row inside repeated below it, in
place, against a loop over the columns written out; columns never inside, inside to the
bottom, and an image wholly inside are left as they were."""

import numpy as np

from husp.scanner.beyond import extend_below


def by_columns(inside: np.ndarray, img: np.ndarray) -> np.ndarray:
    out = img.copy()
    for c in range(inside.shape[1]):
        rows = np.nonzero(inside[:, c])[0]
        if rows.size:
            out[rows[-1] + 1 :, c] = img[rows[-1], c]
    return out


def test_each_columns_last_row_inside_goes_on_below_it():
    rng = np.random.default_rng(3)
    h, w = 60, 40
    last = rng.integers(-1, h, w)  # -1: a column never inside; h - 1: inside to the bottom
    last[:3] = (-1, h - 1, 0)
    inside = np.arange(h)[:, None] <= last[None, :]
    inside[:5, 7] = False  # a column that enters the data below the top
    codes = rng.integers(0, 256, (h, w), dtype=np.uint8)
    amps = rng.uniform(0, 2, (h, w)).astype(np.float32)
    before = codes.copy()
    want = [by_columns(inside, codes), by_columns(inside, amps)]
    extend_below(inside, codes, amps)
    assert np.array_equal(codes, want[0]) and np.array_equal(amps, want[1])
    assert not np.array_equal(codes, before)  # rows below the data did change


def test_an_image_wholly_inside_is_left_as_it_was():
    img = np.arange(12, dtype=np.uint8).reshape(3, 4)
    extend_below(np.ones((3, 4), bool), img)
    assert np.array_equal(img, np.arange(12).reshape(3, 4))
