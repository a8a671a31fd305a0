"""The outlines' extents (husp.cases.contours.label_extents) stand for the traced outlines
where the outlines are not drawn: the same structures in view, and the same bounding box,
so the frame's target (state, missing structures, box) is the one tracing gave."""

import numpy as np
from scipy import ndimage

from husp.cases import ProbePose
from husp.cases.contours import label_extents, trace_labels
from husp.cases.format import Structure
from husp.server.library import LiveCase
from tests.cases_fixtures import tiny_case

STRUCTURES = [Structure(f"s{k}", "muscle", "#ffffff", k) for k in range(1, 6)]


def blobs(rng, h, w):
    """A label image of a few irregular blobs, some touching the border, some tiny."""
    lab = np.zeros((h, w), np.uint8)
    for k in range(1, 5):  # label 5 never appears
        if k == 1:  # scattered pixels and pairs
            mask = rng.random((h, w)) < 0.02
        else:  # smooth blobs of a few sizes
            mask = ndimage.gaussian_filter(rng.random((h, w)), 3) > 0.56 - 0.01 * k
        lab[mask] = k
    lab[rng.integers(0, h), rng.integers(0, w)] = 3  # a lone pixel
    return lab


def box(lines) -> list[float]:
    p = np.concatenate(lines)
    return [*p.min(axis=0), *p.max(axis=0)]


def test_extents_are_the_traced_outlines_bounding_boxes():
    rng = np.random.default_rng(21)
    for _ in range(20):
        h, w = rng.integers(20, 120, 2)
        lab = blobs(rng, int(h), int(w))
        traced = {c.structure: c for c in trace_labels(lab, STRUCTURES)}
        extents = {c.structure: c for c in label_extents(lab, STRUCTURES)}
        assert set(traced) == set(extents) and "s5" not in extents
        for name, c in traced.items():
            assert np.allclose(box(c.polylines), box(extents[name].polylines), atol=1e-9), name


def test_the_frames_target_is_the_same_as_with_traced_outlines():
    live = LiveCase(tiny_case())
    target = live.case.targets[0]
    rng = np.random.default_rng(22)
    seen = set()
    for _ in range(30):
        tp = target.pose
        pose = ProbePose(tp.x_mm + rng.uniform(-6, 6), tp.y_mm + rng.uniform(-6, 6),
                         *rng.uniform(-8, 8, 2), rng.uniform(-10, 10))  # fmt: skip
        _, meta = live.frame(pose, contours=False)
        img = live.engine.render(pose)
        traced = live.engine.trace(
            live.engine.label_image(img.image_to_recording, *img.pixels.shape[::-1]),
            live.required,
        )
        want = live.target_state(pose, traced, None)
        assert meta["target"] == want
        seen.add((want["state"], bool(want["structures_missing"]), want["box"] is None))
    assert len(seen) >= 2  # in view and out of view both happened


def test_the_compiled_banded_extents_are_find_objects():
    """The compiled label boxes, cut into bands of rows taken one a core, join into
    find_objects' boxes: a structure that spans the bands' seam, one in one band only, one
    absent, in 8 and 16 bits, images large enough to be banded."""
    from husp.cases import bands, kernel

    if not kernel.available():
        import pytest

        pytest.skip("the compiled kernels are not built")
    rng = np.random.default_rng(23)
    for dtype, (h, w) in ((np.uint8, (400, 300)), (np.uint16, (333, 257)), (np.uint8, (7, 9))):
        lab = blobs(rng, h, w).astype(dtype)
        lab[h - 3 :, w // 2] = 5  # only in the last band (blobs has no 5)
        assert len(bands.edges(h, h * w)) == (1 if h < 20 else bands.WORKERS)
        fast = label_extents(lab, STRUCTURES, engine="fast")
        ref = label_extents(lab, STRUCTURES, engine="reference")
        assert [c.structure for c in fast] == [c.structure for c in ref]
        assert "s5" in [c.structure for c in fast]
        for a, b in zip(fast, ref, strict=True):
            assert np.array_equal(a.polylines[0], b.polylines[0]), (dtype, a.structure)
