"""The compiled grid search for the nearest frame finds the frame brute force finds, on
frames spread, swept along a line, clustered, and heaped in one spot (the tree then)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from husp.cases import kernel
from husp.cases.nearest import MAX_CELL_FRAMES, FrameIndex, pose_distance

pytestmark = pytest.mark.skipif(
    not kernel.available(), reason=f"render kernels not built ({kernel.library_path()})"
)


def rotations(rng, n, spread_deg=30):
    return Rotation.from_euler("ZYX", rng.uniform(-spread_deg, spread_deg, (n, 3)),
                               degrees=True).as_matrix()  # fmt: skip


def layouts(rng):
    n = 3000
    spread = np.column_stack([rng.uniform(-40, 40, n), rng.uniform(-30, 30, n), np.zeros(n)])
    t = np.linspace(0, 60, n)  # a sweep: along x, a little wobble, z from the skin
    sweep = np.column_stack([t, 0.3 * np.sin(t), 0.2 * np.cos(3 * t)])
    centres = rng.uniform(-30, 30, (5, 3)) * [1, 1, 0]
    clusters = centres[rng.integers(0, 5, n)] + rng.normal(0, 0.5, (n, 3)) * [1, 1, 0.1]
    return {"spread": spread, "sweep": sweep, "clusters": clusters}


@pytest.mark.parametrize("weight", [0.5, 0.0, 3.0])
def test_grid_search_matches_brute_force(weight):
    rng = np.random.default_rng(31)
    for name, pos in layouts(rng).items():
        rot = rotations(rng, len(pos))
        grid = FrameIndex(pos, rot, deg_weight_mm=weight, index="grid")
        tree = FrameIndex(pos, rot, deg_weight_mm=weight, index="kdtree")
        assert grid.kind == "grid" and tree.kind == "kdtree"
        # queries inside, at the edges and far outside the frames (a pad position beyond)
        qp = np.column_stack([rng.uniform(-90, 90, 80), rng.uniform(-70, 70, 80),
                              rng.uniform(-1, 1, 80)])  # fmt: skip
        qr = rotations(rng, 80, 40)
        for p, r in zip(qp, qr, strict=True):
            brute = pose_distance(pos, rot, p, r, weight)
            i, d = grid.nearest(p, r)
            j, e = tree.nearest(p, r)
            assert d == pytest.approx(brute.min(), abs=1e-9), name
            assert brute[i] == pytest.approx(brute.min(), abs=1e-9), name  # a tie may differ
            assert e == pytest.approx(d, abs=1e-9)


def test_frames_heaped_in_one_spot_use_the_tree():
    rng = np.random.default_rng(32)
    n = MAX_CELL_FRAMES + 100
    pos = np.zeros((n, 3))  # a fan sweep: the probe tilted in one place
    rot = rotations(rng, n)
    index = FrameIndex(pos, rot)
    assert index.kind == "kdtree"
    i, d = index.nearest([0.0, 0.0, 0.0], rot[17])
    assert i == 17 and d == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="heaped in one spot"):
        FrameIndex(pos, rot, index="grid")


def test_a_few_frames_in_one_spot_and_bad_input():
    rng = np.random.default_rng(33)
    pos = np.zeros((1, 3))
    rot = rotations(rng, 1)
    index = FrameIndex(pos, rot, index="grid")
    assert index.nearest([5.0, -3.0, 0.0], np.eye(3))[0] == 0
    with pytest.raises(ValueError, match="query pose must be finite"):
        index.nearest([np.nan, 0.0, 0.0], np.eye(3))
    with pytest.raises(ValueError, match="unknown frame index"):
        FrameIndex(pos, rot, index="octree")
    with pytest.raises(ValueError, match="finite"):
        FrameIndex(np.full((1, 3), np.inf), rot)
