"""The bands run over the pool (husp.cases.bands.run_parts): the results in the bands'
order, the first band in the calling thread and the others on the pool's, and an error in
the calling thread's band raised only after the other bands have ended."""

import threading
import time

import pytest

from husp.cases import bands

pytestmark = pytest.mark.skipif(bands.POOL is None, reason="one core: no pool")


def test_the_results_come_in_the_bands_order_the_first_from_the_calling_thread():
    parts = [(0, 10), (10, 20), (20, 30), (30, 40)]
    seen = {}

    def band(a: int, b: int):
        seen[a] = threading.get_ident()
        time.sleep(0.01 * (4 - a // 10))  # the later bands end first
        return (a, b)

    assert bands.run_parts(band, parts) == parts
    assert seen[0] == threading.get_ident()
    assert all(seen[a] != threading.get_ident() for a in (10, 20, 30))


def test_an_error_in_the_first_band_leaves_after_the_others_end():
    ended = []

    def band(a: int, b: int):
        if a == 0:
            raise RuntimeError("band 0")
        time.sleep(0.05)
        ended.append(a)

    with pytest.raises(RuntimeError, match="band 0"):
        bands.run_parts(band, [(0, 1), (1, 2)])
    assert ended == [1]  # the pool's band had ended: nothing writes on after the error
