"""The shoulder, elbow and ankle regions (issue 12 part 4): each builds with the real builder
into cases whose targets are reachable (the engine says 'at' at each target pose, with every
required structure in the image), and their anatomy holds the cited figures
(docs/phantom.md §2) on the label volume."""

import numpy as np
import pytest

from husp.cases import load_case
from husp.phantom import build, library

NEW_REGIONS = ["shoulder", "elbow-medial", "elbow-lateral", "ankle-posterior", "ankle-lateral"]


def test_the_curriculum_has_enough_cases_and_targets():
    assert set(NEW_REGIONS) <= set(library.REGIONS)
    assert len(library.CASES) >= 8
    assert sum(len(c.targets) for c in library.CASES) >= 18


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("curriculum")
    regions = {n: library.REGIONS[n] for n in NEW_REGIONS}
    cases = [c for c in library.CASES if c.region in regions]
    mp = pytest.MonkeyPatch()
    mp.setattr(library, "REGIONS", regions)
    mp.setattr(library, "CASES", cases)
    try:
        build.build_all(out, spacing_mm={n: 0.5 for n in NEW_REGIONS}, progress=False)
    finally:
        mp.undo()
    return out, cases


@pytest.mark.parametrize("region", NEW_REGIONS)
def test_every_target_is_reachable_with_its_structures_in_view(built, region):
    from husp.cases.engine import ImageEngine

    out, cases = built
    for spec in (c for c in cases if c.region == region):
        case = load_case(out / spec.id)
        assert case.body_region == region and case.side == "right"
        for text in (case.teaching.anatomy, case.teaching.reading, case.teaching.mistakes):
            assert len(text) > 400
        engine = ImageEngine(case)
        for t in case.targets:
            seen = {c.structure for c in engine.contours(t.pose)}
            assert set(t.required_structures) <= seen, (case.id, t.id, seen)
            assert engine.check_target(t.pose, t).state == "at", (case.id, t.id)


def _phantom(region, spacing=0.2):
    return library.REGIONS[region].phantom(spacing)


def _extent_along(mask, axis, spacing):
    """The largest run of the mask along `axis` (mm), over the other two axes."""
    return mask.sum(axis=axis).max() * spacing


def test_shoulder_tendons_have_their_cited_thickness():
    ph = _phantom("shoulder", 0.2)
    # supraspinatus 5.6 mm (men) / 4.9 mm (women): Karthikeyan 2014
    ssp = ph.mask("supraspinatus tendon")
    assert 4.8 <= _extent_along(ssp[:, 70:90, :], 2, 0.2) <= 6.0
    # subscapularis 4.4 / 3.8 mm
    ssc = ph.mask("subscapularis tendon")
    assert 3.6 <= _extent_along(ssc[230:240, :, :], 2, 0.2) <= 4.6
    # the groove: the biceps tendon's centre lies below the tops of both tuberosities
    bone = ph.mask("humerus")
    col = lambda x: np.argmax(bone[int(x / 0.2), int(55 / 0.2), :]) * 0.2  # noqa: E731
    lhb = ph.mask("long head of biceps tendon")[:, int(55 / 0.2), :]
    rows = np.nonzero(lhb.any(axis=0))[0] * 0.2
    centre = (rows.min() + rows.max()) / 2
    assert col(21) < centre and col(40) < centre and col(30.5) > rows.max()


def test_elbow_and_ankle_structures_have_their_cited_size():
    nerve = _phantom("elbow-medial").mask("ulnar nerve")[:, int(30 / 0.2), :]
    assert 5.6 <= nerve.sum() * 0.04 <= 9.0  # CSA 7.3 +- 1.7 mm2 at the epicondyle
    cet = _phantom("elbow-lateral").mask("common extensor tendon")
    assert 4.0 <= _extent_along(cet[:, int(16 / 0.2), :], 1, 0.2) <= 5.0  # 4.6 mm at the humerus
    ach = _phantom("ankle-posterior", 0.25).mask("Achilles tendon")[:, int(42 / 0.25), :]
    assert 3.9 <= ach.any(axis=0).sum() * 0.25 <= 4.6  # 4.24 +- 0.24 mm thick
    assert 24 <= ach.sum() * 0.0625 <= 36  # CSA ~30 mm2
    atfl = _phantom("ankle-lateral").mask("anterior talofibular ligament")
    assert 1.8 <= _extent_along(atfl, 2, 0.2) <= 2.6  # 2.2 mm thick
    assert 18 <= _extent_along(atfl, 0, 0.2) <= 22  # 21.5 mm long (MRI)
