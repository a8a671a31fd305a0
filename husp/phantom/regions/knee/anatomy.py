"""The right anterior knee above the patella (quadriceps tendon, suprapatellar recess,
trochlear cartilage) as a label volume.

Frame, sources and conventions: husp/phantom/anatomy.py and docs/phantom.md. The cases over
it are in cases.toml beside this file, their teaching text in teaching/.
"""

from __future__ import annotations

from husp.phantom.anatomy import Phantom, StructureDef, build_phantom
from husp.phantom.shapes import Ellipsoid, Layer, Tube

KNEE_EXTENT_MM = (56.0, 85.0, 36.0)
KNEE_POLE_Y = 57.0  # the superior pole of the patella
KNEE_MID_X = 28.0  # the midline (quadriceps tendon, patella, trochlear groove)
#: named points (x, y, z) mm that cases.toml may place the pad and the targets by
LANDMARKS = {"superior pole": (KNEE_MID_X, KNEE_POLE_Y, 0.0)}


def structures() -> list[StructureDef]:
    """The right knee, anterior suprapatellar region, knee flexed ~30-45 deg: x lateral ->
    medial, y proximal -> distal (the patella's superior pole at y = 57), z depth.
    Superficial -> deep along the midline proximal to the patella: skin, fat, quadriceps
    tendon, quadriceps (suprapatellar) fat pad (distally) / vastus intermedius (proximally),
    the suprapatellar recess, the prefemoral fat pad, the femoral cortex; distally the
    trochlea with its hyaline cartilage, under the patella's shadow."""
    xm, yp = KNEE_MID_X, KNEE_POLE_Y
    skin = StructureDef("skin", "skin", [Layer(0.0, 1.4, 0.05)])
    # Fat thin over the anterior knee [unsourced: judgement, thinner than the thigh's 1 cm].
    fat = StructureDef("subcutaneous fat", "fat", [Layer(1.4, [(0, 5.5), (85, 4.0)], 0.3)])
    # Vastus medialis (medial, reaching lower) and lateralis (lateral) flank the tendon;
    # vastus intermedius lies deep to it proximally (pennate fibres onto the tendon).
    vl = StructureDef(
        "vastus lateralis",
        "muscle",
        [Tube([(0, 6, 12.0, 9, 6.0, 10), (45, 5, 12.5, 6, 4.5, 10)], cap_mm=10)],
        pennation_deg=14,
    )
    vm = StructureDef(
        "vastus medialis",
        "muscle",
        [Tube([(0, 50, 12.0, 10, 6.5, -10), (55, 48, 11.0, 8, 5.0, -10)], cap_mm=12)],
        pennation_deg=16,
        fibre_azimuth_deg=-50.0,
    )
    vi = StructureDef(
        "vastus intermedius",
        "muscle",
        [Tube([(0, xm, 16.0, 17, 3.8), (30, xm, 16.2, 15, 3.0)], cap_mm=12)],
        pennation_deg=10,
    )
    # Quadriceps tendon: the multilaminar band, ~6-7 mm thick [unsourced: judgement, the
    # reference gives the patellar tendon 4.7 +- 0.4 mm], dipping a little onto the
    # anterior half of the superior pole (the insertion is where anisotropy bites).
    qt = StructureDef(
        "quadriceps tendon",
        "tendon",
        [
            Tube(
                [
                    (4, xm, 9.0, 9.0, 2.6),
                    (30, xm, 9.2, 8.5, 3.2),
                    (yp - 14, xm, 9.5, 8.2, 3.1),
                    (yp + 2, xm, 11.0, 7.5, 2.7),
                ],
                cap_mm=5,
            )
        ],
        description="Quadriceps tendon (rectus femoris and vasti) to the patella",
        paratenon=True,  # no synovial sheath: a bright paratenon rim
    )
    # Quadriceps (suprapatellar) fat pad: the triangle between the tendon, the superior
    # pole and the recess; the prefemoral fat pad: between the recess and the femur.
    qfp = StructureDef(
        "quadriceps fat pad",
        "fat",
        [Ellipsoid((xm, yp - 8, 16.2), (11, 14, 3.4))],
        description="Suprapatellar (quadriceps) fat pad",
    )
    # The recess: a potential space; a trace of fluid (< 2 mm) is normal [judgement, as
    # the reference's "deep infrapatellar bursa, a trace of fluid is normal"].
    recess = StructureDef(
        "suprapatellar recess",
        "fluid",
        [
            Tube(
                [
                    (12, xm, 20.0, 12, 0.5),
                    (35, xm, 20.0, 14, 0.8),
                    (yp - 4, xm, 20.3, 13, 0.9),
                    (yp + 6, xm, 22.0, 10, 0.8),
                ],
                cap_mm=8,
            )
        ],
        description="Suprapatellar recess (bursa) with a trace of normal fluid",
    )
    pfp = StructureDef(
        "prefemoral fat pad",
        "fat",
        [Tube([(10, xm, 22.8, 15, 1.8), (yp + 4, xm, 23.6, 13, 1.9)], cap_mm=8)],
        description="Prefemoral fat pad",
    )
    # Distal femur: the metaphysis proximally (anterior cortex ~25 mm deep here
    # [judgement]), the trochlea distally -- lateral facet higher and wider than the
    # medial, a groove between --, under 2-3 mm of hyaline cartilage [judgement].
    trochlea = [
        Tube([(26, xm - 9.5, 31.2, 10.5, 6.6, -12), (85, xm - 10, 30.6, 11, 7.2, -12)], cap_mm=10),
        Tube([(26, xm + 9.0, 32.6, 9.5, 6.2, 14), (85, xm + 9.5, 32.0, 10, 6.6, 14)], cap_mm=10),
    ]
    cartilage = StructureDef(
        "femoral trochlear cartilage",
        "cartilage",
        [
            Tube([(28, xm - 9.5, 31.0, 11.7, 9.1, -12), (85, xm - 10, 30.4, 12.2, 9.7, -12)], 10),
            Tube([(28, xm + 9.0, 32.4, 10.7, 8.7, 14), (85, xm + 9.5, 31.8, 11.2, 9.1, 14)], 10),
        ],
        description="Hyaline cartilage of the femoral trochlea",
    )
    femur = StructureDef(
        "femur",
        "bone",
        [Tube([(0, xm, 45.0, 17, 20.0), (40, xm, 46.5, 18, 19.5), (58, xm, 50.0, 16, 19.5)])]
        + trochlea,
        description="Distal femur: metaphysis and trochlea",
    )
    # Patella: anterior surface ~5 mm under the skin, ~20 mm thick, superior pole at y = 57.
    patella = StructureDef(
        "patella",
        "bone",
        [Ellipsoid((xm, yp + 19, 15.5), (21, 19, 10.5), 0.0)],
    )
    return [skin, fat, vl, vm, vi, qfp, recess, pfp, cartilage, femur, qt, patella]


def phantom(spacing_mm: float) -> Phantom:
    """The label volume at `spacing_mm` (the loader passes cases.toml's spacing_mm)."""
    return build_phantom(
        "anterior knee (suprapatellar)", KNEE_EXTENT_MM, structures(), LANDMARKS, spacing_mm
    )
