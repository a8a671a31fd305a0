"""The right posteromedial elbow (the ulnar nerve in the cubital tunnel between the medial
epicondyle and the olecranon) as a label volume.

Frame, sources and conventions: husp/phantom/anatomy.py and docs/phantom.md (§ Elbow,
medial). Here x runs posterior -> anterior (olecranon -> medial epicondyle), y proximal ->
distal, z depth; elbow extended. Cases in cases.toml, teaching text in teaching/.
"""

from __future__ import annotations

from husp.phantom.anatomy import Phantom, StructureDef, build_phantom
from husp.phantom.shapes import Layer, Tube

ELBOW_MEDIAL_EXTENT_MM = (44.0, 60.0, 25.0)
TUNNEL_X, TUNNEL_Y = 22.0, 30.0  # the nerve between the epicondyle and the olecranon
LANDMARKS = {"cubital tunnel": (TUNNEL_X, TUNNEL_Y, 0.0)}


def structures() -> list[StructureDef]:
    """Superficial -> deep: skin, fat; the medial epicondyle (anterior, right of the screen)
    and the olecranon (posterior, left) under thin soft tissue; the cubital tunnel
    retinaculum (Osborne's ligament) bridging them; under it the ulnar nerve on the floor of
    the groove; triceps proximally, the two heads of flexor carpi ulnaris distally."""
    xt = TUNNEL_X
    skin = StructureDef("skin", "skin", [Layer(0.0, 1.3, 0.05)])
    fat = StructureDef("subcutaneous fat", "fat", [Layer(1.3, 3.5, 0.25)])  # [judgement]
    triceps = StructureDef(
        "triceps (medial head)",
        "muscle",
        [Tube([(0, 10, 9.5, 10, 5), (26, 9, 10.5, 7, 4)], cap_mm=8)],
        pennation_deg=10,
    )
    fcu = StructureDef(
        "flexor carpi ulnaris",
        "muscle",
        [Tube([(34, xt, 9.5, 12, 4.5), (60, xt, 10.0, 13, 5.5)], cap_mm=8)],
        pennation_deg=10,
    )
    # the medial epicondyle's hump 3-4 mm under the skin and the groove's floor (the back of
    # the medial trochlea) ~18 mm deep [judgement]
    humerus = StructureDef(
        "humerus",
        "bone",
        [
            Tube([(0, 34, 17, 10, 9), (30, 33, 13.5, 9.5, 7.0), (40, 32, 14, 6, 5)], cap_mm=8),
            Tube([(0, xt, 28, 16, 10), (44, xt, 30, 14, 9)], cap_mm=6),
        ],
        description="Medial epicondyle and the back of the trochlea",
    )
    ulna = StructureDef(
        "ulna",
        "bone",
        [Tube([(20, 9, 15.5, 9, 8.5), (44, 10, 16, 8, 8), (60, 12, 18, 7, 7)], cap_mm=6)],
        description="Olecranon",
    )
    retinaculum = StructureDef(
        "cubital tunnel retinaculum",
        "ligament",
        [Tube([(20, xt, 9.0, 9, 0.6), (40, xt, 9.3, 9, 0.6)], cap_mm=4)],
        description="Cubital tunnel retinaculum (Osborne's ligament), the tunnel's roof",
    )
    # ulnar nerve: CSA 7.3 +- 1.7 mm2 at the medial epicondyle (reference §2): 1.8 x 1.3 mm
    # semi-axes = 7.4 mm2; round and fascicular (reference §1 view 3)
    nerve = StructureDef(
        "ulnar nerve",
        "nerve",
        [
            Tube(
                [
                    (0, xt - 4, 12.0, 1.9, 1.25),
                    (30, xt, 12.5, 1.8, 1.3),
                    (60, xt + 0.5, 13.0, 1.5, 1.1),
                ]
            )
        ],
        fascicles=8,
        description="Ulnar nerve in the cubital tunnel",
    )
    return [skin, fat, triceps, fcu, humerus, ulna, retinaculum, nerve]


def phantom(spacing_mm: float) -> Phantom:
    return build_phantom(
        "posteromedial elbow (cubital tunnel)",
        ELBOW_MEDIAL_EXTENT_MM,
        structures(),
        LANDMARKS,
        spacing_mm,
    )
