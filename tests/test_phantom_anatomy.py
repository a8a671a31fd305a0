"""The phantom's anatomy matches the reference dimensions and depths (docs/phantom.md)."""

import numpy as np
import pytest

from husp.phantom import anatomy
from husp.phantom.regions.knee import anatomy as knee_anatomy
from husp.phantom.regions.thigh import anatomy as thigh_anatomy
from husp.phantom.regions.wrist import anatomy as wrist_anatomy

DS = 0.25


@pytest.fixture(scope="module")
def wrist():
    return wrist_anatomy.phantom(DS)


@pytest.fixture(scope="module")
def thigh():
    return thigh_anatomy.phantom(DS)


def _sax(ph, name, y_mm):
    j = int(round((y_mm - ph.grid.origin_mm[1]) / DS))
    return ph.labels[:, j, :] == ph.structure(name).label


def _area(mask):
    return mask.sum() * DS * DS


def _extent(mask, axis):
    idx = np.nonzero(mask.any(axis=1 - axis))[0]
    return (idx.max() - idx.min() + 1) * DS, idx.min() * DS


def test_structure_table(wrist, thigh):
    for ph in (wrist, thigh):
        labels = [s.label for s in ph.structures]
        assert labels == list(range(1, len(labels) + 1))
        assert all(s.kind in anatomy.KINDS and s.colour.startswith("#") for s in ph.structures)
        present = set(np.unique(ph.labels).tolist())
        assert set(labels) <= present, "every structure is in the label volume"


def test_median_nerve_csa_and_shape(wrist):
    crease = _sax(wrist, "median nerve", wrist_anatomy.WRIST_CREASE_Y)
    assert 7.0 <= _area(crease) <= 13.0  # 9.3 +- 1.6 mm2 at the wrist (§2)
    width, _ = _extent(crease, 0)
    thick, top = _extent(crease, 1)
    assert 2.5 <= width / thick <= 3.7  # flattening ratio (§2)
    forearm = _sax(wrist, "median nerve", 20.0)
    assert 4.8 <= _area(forearm) <= 7.8  # 6.3 +- 1.5 mm2 (§2)
    # just under the retinaculum at the crease
    ret = _sax(wrist, "flexor retinaculum", wrist_anatomy.WRIST_CREASE_Y)
    cols = crease.any(axis=1)
    assert ret[cols].any(), "the retinaculum roofs the nerve"


def test_ulnar_nerve_and_radial_artery(wrist):
    assert 3.8 <= _area(_sax(wrist, "ulnar nerve", wrist_anatomy.WRIST_CREASE_Y)) <= 6.4  # 5.1+-1.3
    ra = _sax(wrist, "radial artery", 30.0)
    w, _ = _extent(ra, 0)
    h, top = _extent(ra, 1)
    assert 2.2 <= w <= 3.0 and 1.8 <= h <= 2.6  # 2.6 x 2.2 mm (§2)
    assert 3.0 <= top <= 6.4  # 4.7 +- 1.7 mm deep (§2)


def test_carpal_tunnel_depth_and_radius(wrist):
    y = wrist_anatomy.WRIST_CREASE_Y
    x = int(26.5 / DS)
    ret = np.nonzero(_sax(wrist, "flexor retinaculum", y)[x])[0]
    floor = np.nonzero(_sax(wrist, "lunate", y)[x])[0]
    ap = (floor.min() - ret.max() - 1) * DS
    assert 9.0 <= ap <= 12.5  # carpal tunnel AP 10.4 +- 1.1 mm (§2)
    pq = np.nonzero(_sax(wrist, "pronator quadratus", 25.0)[int(31 / DS)])[0]
    assert 12.0 <= pq.min() * DS <= 14.0  # starts 1.30 cm below the skin (§2)
    assert 10.5 <= (pq.max() - pq.min() + 1) * DS <= 13.0  # 1.19 cm thick
    radius = np.nonzero(_sax(wrist, "radius", 25.0)[int(25 / DS)])[0]
    assert 23.0 <= radius.min() * DS <= 27.0  # volar cortex ~2.5 cm (§2, derived)


def test_femoral_triangle(thigh):
    y = thigh_anatomy.THIGH_CREASE_Y + 2
    art, vein, nerve = (
        _sax(thigh, n, y) for n in ("femoral artery", "femoral vein", "femoral nerve")
    )
    d, top = _extent(art, 1)
    assert 7.8 <= d <= 10.0  # CFA 7.8 (women) - 10.0 (men) mm (§2)
    assert 9.5 <= top <= 19.7  # 14.6 +- 5.1 mm deep (§2)
    assert 79 <= _area(vein) <= 149  # CFV CSA 114 +- 35 mm2 (§2)
    xs = [np.nonzero(m.any(axis=1))[0].mean() * DS for m in (nerve, art, vein)]
    assert xs[0] < xs[1] < xs[2], "nerve, artery, vein from lateral (x=0) to medial"
    assert 10.0 <= xs[1] - xs[0] <= 20.0  # nerve 1-2 cm lateral to the artery (§1 view 9)
    zn = np.nonzero(nerve.any(axis=0))[0].mean() * DS
    assert 20.0 <= zn <= 40.0  # nerve 2-4 cm deep (§2)
    fat = _sax(thigh, "subcutaneous fat", y)
    assert 6.3 <= fat.sum(axis=1).mean() * DS <= 14.5  # fat 1.04 +- 0.41 cm (§2)
    femur = np.nonzero(_sax(thigh, "femur", y).any(axis=0))[0]
    assert 35.0 <= femur.min() * DS <= 45.0  # femur cortex 3.5-4.5 cm (§2, derived)


def test_bifurcation(thigh):
    above = _sax(thigh, "profunda femoris artery", thigh_anatomy.THIGH_CREASE_Y + 2)
    below = _sax(thigh, "profunda femoris artery", thigh_anatomy.THIGH_BIFURCATION_Y + 15)
    assert not above.any() and below.any()


def test_knee_suprapatellar_layers():
    """Midline column just above the patella: tendon 6-7 mm thick a few mm deep, a trace of
    fluid (< 2 mm) in the recess, the femur deeper; over the trochlea 2-3 mm of cartilage;
    the patella's anterior surface ~5 mm under the skin; fibres along the tendon."""
    from husp.phantom.fibres import fibre_field

    ph = knee_anatomy.phantom(DS)
    g = ph.grid
    i = int(round((knee_anatomy.KNEE_MID_X - g.origin_mm[0]) / DS))

    def column(y_mm):
        j = int(round((y_mm - g.origin_mm[1]) / DS))
        return ph.labels[i, j, :]

    def span(col, name):
        z = np.nonzero(col == ph.structure(name).label)[0]
        return z.size * DS, g.origin_mm[2] + z.min() * DS if z.size else None

    col = column(knee_anatomy.KNEE_POLE_Y - 12)
    thick, top = span(col, "quadriceps tendon")
    assert 5.5 <= thick <= 7.0 and 5.0 <= top <= 7.5
    fluid, f_top = span(col, "suprapatellar recess")
    assert 0.5 <= fluid <= 2.0 and f_top > top + thick
    _, bone = span(col, "femur")
    assert bone > f_top + 3.0
    # cartilage over the lateral facet (its top, 9.5 mm lateral of the groove)
    j = int(round((knee_anatomy.KNEE_POLE_Y - 9 - g.origin_mm[1]) / DS))
    ii = int(round((knee_anatomy.KNEE_MID_X - 11 - g.origin_mm[0]) / DS))
    facet = ph.labels[ii, j, :]
    cart, c_top = span(facet, "femoral trochlear cartilage")
    _, b_top = span(facet, "femur")
    assert 2.0 <= cart <= 3.2 and b_top == pytest.approx(c_top + cart, abs=DS)
    _, p_top = span(column(knee_anatomy.KNEE_POLE_Y + 19), "patella")
    assert 4.0 <= p_top <= 6.0
    d, m = fibre_field(ph, 4)
    k = np.rint(np.linalg.inv(m) @ [knee_anatomy.KNEE_MID_X, 30.0, 9.2, 1.0]).astype(int)[:3]
    f = d[tuple(k)] / 127.0
    assert abs(f[1]) > 0.99  # the tendon's fibres run along the limb
