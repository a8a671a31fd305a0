"""The right lateral elbow (the common extensor tendon from the lateral epicondyle over the
radiocapitellar joint) as a label volume.

Frame, sources and conventions: husp/phantom/anatomy.py and docs/phantom.md (§ Elbow,
lateral). Here x runs posterior -> anterior, y proximal -> distal, z depth; elbow extended,
forearm pronated. Cases in cases.toml, teaching text in teaching/.
"""

from __future__ import annotations

from husp.phantom.anatomy import Phantom, StructureDef, build_phantom
from husp.phantom.shapes import Ellipsoid, Layer, Tube

ELBOW_LATERAL_EXTENT_MM = (44.0, 64.0, 25.0)
EPICONDYLE_X, EPICONDYLE_Y = 22.0, 18.0
LANDMARKS = {"lateral epicondyle": (EPICONDYLE_X, EPICONDYLE_Y, 0.0)}


def structures() -> list[StructureDef]:
    """Superficial -> deep along the tendon: skin, fat, the common extensor tendon from the
    lateral epicondyle distally over the radial collateral ligament, the capitellum, the
    joint line and the radial head; the extensor bellies distal to it, ECRL anterior and
    anconeus posterior."""
    xe = EPICONDYLE_X
    skin = StructureDef("skin", "skin", [Layer(0.0, 1.3, 0.05)])
    fat = StructureDef("subcutaneous fat", "fat", [Layer(1.3, [(0, 4.0), (64, 3.0)], 0.25)])
    ecrl = StructureDef(
        "extensor carpi radialis longus",
        "muscle",
        [Tube([(0, 37, 9, 8, 5), (64, 39, 10, 7, 6)], cap_mm=10)],
        pennation_deg=10,
    )
    anconeus = StructureDef(
        "anconeus",
        "muscle",
        [Tube([(22, 6, 10, 6, 4), (60, 8, 11, 7, 4)], cap_mm=8)],
        fibre_azimuth_deg=-33.0,
    )
    extensors = StructureDef(
        "extensor muscles",
        "muscle",
        [Tube([(36, xe, 8.5, 12, 4.5), (64, xe, 9.5, 13, 6)], cap_mm=10)],
        pennation_deg=12,
        description="Extensor carpi radialis brevis and extensor digitorum bellies",
    )
    # lateral epicondyle ~9.5 mm deep, sloping to the capitellum and the joint line [judgement]
    humerus = StructureDef(
        "humerus",
        "bone",
        [
            Tube([(0, xe, 24, 14, 14), (14, xe, 21, 12, 11.5), (30, xe, 23, 11, 11)], cap_mm=6),
            Ellipsoid((xe + 2, 36.0, 24.0), (11.0, 6.0, 11.5)),  # capitellum
        ],
        description="Lateral epicondyle and capitellum",
    )
    radius = StructureDef(
        "radius",
        "bone",
        [Tube([(43, xe + 2, 22, 10, 9.5), (64, xe + 2, 23, 9, 9)], cap_mm=3)],
        description="Radial head and neck",
    )
    rcl = StructureDef(
        "radial collateral ligament",
        "ligament",
        [Tube([(30, xe, 12.4, 6, 0.6), (46, xe, 13.2, 5.5, 0.6)], cap_mm=3)],
    )
    # common extensor tendon: 4.6 mm thick at the humerus, 3.55 mm over the joint, 3.2 mm at
    # the radius (dominant side; Surg Radiol Anat 2013;35:547), tapering distally
    cet = StructureDef(
        "common extensor tendon",
        "tendon",
        [
            Tube(
                [
                    (10, xe, 8.4, 7, 2.3),
                    (20, xe, 8.6, 7, 2.1),
                    (32, xe, 9.5, 6.5, 1.8),
                    (44, xe, 10.4, 6, 1.6),
                    (56, xe, 10.6, 5.5, 1.5),
                ],
                cap_mm=4,
            )
        ],
        description="Common extensor tendon (ECRB, EDC, EDM, ECU) from the lateral epicondyle",
        paratenon=True,  # no synovial sheath: a bright paratenon rim
    )
    return [skin, fat, ecrl, anconeus, extensors, humerus, radius, rcl, cet]


def phantom(spacing_mm: float) -> Phantom:
    return build_phantom(
        "lateral elbow (common extensor origin)",
        ELBOW_LATERAL_EXTENT_MM,
        structures(),
        LANDMARKS,
        spacing_mm,
    )
