"""The right lateral ankle (the anterior talofibular ligament from the lateral malleolus to
the talus) as a label volume.

Frame, sources and conventions: husp/phantom/anatomy.py and docs/phantom.md (§ Ankle,
lateral). Foot slightly plantar-flexed and inverted: x posterior -> anterior, y proximal ->
distal, z depth. Cases in cases.toml, teaching text in teaching/.
"""

from __future__ import annotations

from husp.phantom.anatomy import Phantom, StructureDef, build_phantom
from husp.phantom.shapes import Band, Ellipsoid, Layer, Tube

ANKLE_LATERAL_EXTENT_MM = (44.0, 50.0, 22.0)
TIP_X, TIP_Y = 13.0, 30.0  # the lateral malleolus's tip
LANDMARKS = {"malleolus tip": (TIP_X, TIP_Y, 0.0)}


def structures() -> list[StructureDef]:
    """Superficial -> deep: skin, thin fat; the lateral malleolus just under them (left),
    the talus in front (right) and between them, ~6 mm above the tip, the anterior
    talofibular ligament; the peroneal tendons behind the malleolus, extensor digitorum
    brevis distal and anterior."""
    skin = StructureDef("skin", "skin", [Layer(0.0, 1.2, 0.05)])
    fat = StructureDef("subcutaneous fat", "fat", [Layer(1.2, 3.2, 0.25)])  # [judgement]
    edb = StructureDef(
        "extensor digitorum brevis",
        "muscle",
        [Tube([(30, 36, 7.0, 8, 3), (50, 38, 7.5, 9, 3.5)], cap_mm=8)],
        pennation_deg=10,
    )
    pb = StructureDef(
        "peroneus brevis tendon",
        "tendon",
        [Tube([(0, 5, 7.0, 2.5, 1.8), (50, 7, 8.5, 2.5, 1.6)])],
    )
    pl = StructureDef(
        "peroneus longus tendon",
        "tendon",
        [Tube([(0, 3, 10.5, 2.2, 2.0), (50, 5, 11.5, 2.0, 1.8)])],
    )
    fibula = StructureDef(
        "fibula",
        "bone",
        [Tube([(0, 10, 12, 8, 7), (20, 12, 11, 7, 6.5), (TIP_Y, 13, 11.5, 5, 5)], cap_mm=8)],
        description="Lateral malleolus",
    )
    talus = StructureDef(
        "talus",
        "bone",
        [Ellipsoid((32.0, 28.0, 17.0), (13.0, 14.0, 9.0))],
        description="Talus: lateral body and neck",
    )
    # ATFL: thickness 2.2 mm, width 7.6 mm, length 21.5 mm (MRI, J Exp Orthop 2021;8:94);
    # 15-19 mm by ultrasound in neutral (J Exp Orthop 2019;6:24, Wiad Lek 2024). A band
    # with its fibres along x, ~6 mm above the malleolus's tip
    atfl = StructureDef(
        "anterior talofibular ligament",
        "ligament",
        [Band((23.0, TIP_Y - 6, 7.6), (10.5, 3.8, 1.1))],
        description="Anterior talofibular ligament",
    )
    return [skin, fat, edb, pb, pl, fibula, talus, atfl]


def phantom(spacing_mm: float) -> Phantom:
    return build_phantom(
        "lateral ankle (ATFL)", ANKLE_LATERAL_EXTENT_MM, structures(), LANDMARKS, spacing_mm
    )
