"""The plain reslice frame in one hand-off (husp.cases.plain_frame): the grey image, the
label image and the anisotropy of a band made by one core give, bit for bit, what
reslice() then Anisotropy.apply() give one after the other, and the engine's frame at rest
is made that way (its labels kept for the target check)."""

import numpy as np
import pytest

from husp.cases import ProbePose, kernel
from husp.cases.anisotropy import Anisotropy
from husp.cases.engine import ImageEngine
from husp.cases.plain_frame import plain_frame
from husp.cases.reslice import reslice
from husp.scanner.state import ScanState
from tests.cases_fixtures import tendon_case
from tests.tissue_fixtures import femoral_case

pytestmark = pytest.mark.skipif(not kernel.available(), reason="compiled kernels not built")


def one_by_one(case, an, plane, w, h):
    grey = reslice(case.volume, plane, w, h, order=1, engine="fast")
    lab = reslice(case.labels, plane, w, h, order=0, engine="fast")
    return an.apply(grey, lab, plane, engine="fast"), lab, grey


def test_one_hand_off_is_the_kernels_one_after_the_other():
    shaded = 0
    for case in (tendon_case(), femoral_case()):
        engine = ImageEngine(case, kernels="fast")
        an = Anisotropy(case.structures, case.fibres, labels=case.labels)
        w, h = engine.width_px, engine.height_px
        rng = np.random.default_rng(5)
        tp = case.targets[0].pose
        for _ in range(6):  # tilted and turned: the beam off the fibres' perpendicular
            dx, dy = rng.uniform(-2, 2, 2)
            roll, pitch = rng.uniform(-12, 12, 2)
            yaw = tp.yaw_deg + rng.uniform(-30, 30)
            pose = ProbePose(tp.x_mm + dx, tp.y_mm + dy, roll, pitch, yaw)
            plane = engine.plane(pose)
            px, lab = plain_frame(case.volume, case.labels, an, plane, w, h, "fast")
            ref_px, ref_lab, grey = one_by_one(case, an, plane, w, h)
            assert np.array_equal(lab, ref_lab)
            assert np.array_equal(px, ref_px)
            shaded += int((px != grey).sum())
    assert shaded > 1000  # the anisotropy darkened pixels: a frame without it would differ


def test_the_engine_at_rest_renders_it_and_keeps_its_labels():
    case = femoral_case()
    engine = ImageEngine(case, kernels="fast")
    pose = case.targets[0].pose
    img = engine.render(pose, ScanState(t_s=0.0))  # end-diastole, no force: the plain frame
    ref_px, ref_lab, _ = one_by_one(case, engine.anisotropy, img.image_to_recording,
                                    engine.width_px, engine.height_px)  # fmt: skip
    assert np.array_equal(img.pixels, ref_px)
    lab = engine.labels_of(img)
    assert np.array_equal(lab, ref_lab)
    assert lab is engine._label_cache[1]  # the render's own: no second reslice


def test_no_one_pass_where_a_kernel_cannot_take_it():
    case = tendon_case()
    engine = ImageEngine(case, kernels="fast")
    plane = engine.plane(case.targets[0].pose)
    an = engine.anisotropy
    assert plain_frame(case.volume, case.labels, an, plane, 8, 8, "reference") is None
    wide = type(case.labels)(case.labels.data.astype(np.uint16), case.labels.origin,
                             case.labels.spacing, case.labels.directions)  # fmt: skip
    assert plain_frame(case.volume, wide, None, plane, 8, 8, "fast") is None
