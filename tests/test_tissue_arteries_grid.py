"""At no pressure the beating frame's arteries are counted on the label image's every second
row and column (husp.tissue.deform): only those samples are resliced, and they give the
very circles arteries_in finds on the whole label image."""

import numpy as np
import pytest

from husp.cases import ProbePose, kernel
from husp.cases.engine import ImageEngine
from husp.tissue import pulsation
from tests.tissue_fixtures import femoral_case

pytestmark = pytest.mark.skipif(not kernel.available(), reason="compiled kernels not built")


def test_the_grids_arteries_are_the_whole_label_images():
    case = femoral_case()
    engine = ImageEngine(case, kernels="fast")
    tissue = engine.tissue
    rng = np.random.default_rng(11)
    found = 0
    for _ in range(12):
        tp = case.targets[0].pose
        dx, dy = rng.uniform(-6, 6, 2)
        roll, pitch = rng.uniform(-10, 10, 2)
        pose = ProbePose(tp.x_mm + dx, tp.y_mm + dy, roll, pitch, tp.yaw_deg + rng.uniform(-20, 20))
        plane = engine.plane(pose)
        engine._label_cache = None
        got = tissue.arteries_shown(engine, plane, 0.0)
        assert engine._label_cache is None  # the whole label image was not resliced
        whole = engine.label_image(plane, engine.width_px, engine.height_px)
        assert got == pulsation.arteries_in(whole, tissue.artery_labels)
        found += len(got)
    assert found >= 6  # the poses saw arteries (the circles were compared, not empty lists)
