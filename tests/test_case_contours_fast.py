"""Tracing outlines without contourpy.contour_generator's per-call overhead gives the very
lines it gives, and the engine's last-trace cache never answers for a changed image."""

import contourpy
import numpy as np
from scipy import ndimage

from husp.cases.contours import trace_labels, trace_mask
from husp.cases.engine import ImageEngine
from tests.cases_fixtures import tendon_case


def reference_trace(mask: np.ndarray) -> list[np.ndarray]:
    """The outlines as contourpy's documented entry point draws them (padded mask, 0.5)."""
    padded = np.pad(mask.astype(np.float32), 1)
    gen = contourpy.contour_generator(z=padded, line_type=contourpy.LineType.Separate)
    h, w = mask.shape
    out = []
    for line in gen.lines(0.5):
        if len(line) >= 3:
            pts = np.asarray(line, dtype=np.float64) - 1.0
            out.append(np.clip(pts, 0.0, (w - 1.0, h - 1.0)))
    return out


def blobs(rng, shape=(90, 120), n=6):
    """Random blobs with holes, saddles (diagonal pixels) and pieces on the border."""
    noise = ndimage.gaussian_filter(rng.random(shape), 3)
    mask = noise > np.quantile(noise, 0.6)
    mask[rng.random(shape) < 0.01] ^= True  # lone pixels and diagonal contacts
    mask[:, :3] |= rng.random((shape[0], 1)) < 0.5  # along the left edge
    return mask


def test_trace_mask_gives_contourpys_lines():
    rng = np.random.default_rng(21)
    for _ in range(8):
        mask = blobs(rng)
        ours, ref = trace_mask(mask), reference_trace(mask)
        assert len(ours) == len(ref) > 3
        for a, b in zip(ours, ref, strict=True):
            assert np.array_equal(a, b)


def test_trace_labels_gives_each_structures_reference_lines():
    case = tendon_case()
    rng = np.random.default_rng(22)
    lab = np.where(blobs(rng), 1, 0) + 2 * (blobs(rng) & (rng.random((90, 120)) < 0.9))
    lab = np.where(lab == 3, 2, lab).astype(np.uint8)
    got = {c.structure: c.polylines for c in trace_labels(lab, case.structures)}
    assert set(got) == {"tendon", "fat"}
    for s in case.structures:
        ref = reference_trace(lab == s.label)
        assert len(got[s.name]) == len(ref)
        for a, b in zip(got[s.name], ref, strict=True):
            assert np.array_equal(a, b)


def test_engine_trace_cache_follows_the_label_image():
    engine = ImageEngine(tendon_case())
    rng = np.random.default_rng(23)
    lab = np.where(blobs(rng), 1, 0).astype(np.uint8)
    first = engine.trace(lab)
    again = engine.trace(lab.copy())  # the same labels (a new array): the kept answer
    assert [c.structure for c in again] == [c.structure for c in first]
    changed = lab.copy()
    changed[40:60, 50:80] = 2  # fat appears, part of the tendon goes
    after = engine.trace(changed)
    assert {c.structure for c in after} == {"tendon", "fat"}
    ref = reference_trace(changed == 1)
    tendon = next(c for c in after if c.structure == "tendon")
    assert len(tendon.polylines) == len(ref)
    assert all(np.array_equal(a, b) for a, b in zip(tendon.polylines, ref, strict=True))
    only_fat = engine.trace(changed, frozenset({"fat"}))  # another subset: not the kept one
    assert [c.structure for c in only_fat] == ["fat"]
