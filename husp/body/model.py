"""The body model as the 3D view shows it: web/public/models/body.glb (scripts/make_body_model.py,
from MakeHuman's CC0 base mesh), metres, y up, the figure facing +z, its left side on +x; and
the MakeHuman joint centres on it (`make_body_model.py --joints`), the places the landmarks
are measured from."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

BODY_GLB = Path(__file__).resolve().parents[2] / "web" / "public" / "models" / "body.glb"

#: MakeHuman joint-helper centres of the LEFT side (m), as `make_body_model.py --joints` prints
#: them from ../shared's base.obj; the right side's are these mirrored in x (the mesh is
#: symmetric).
LEFT_JOINTS: dict[str, tuple[float, float, float]] = {
    "shoulder": (0.168, 0.525, 0.015),
    "elbow": (0.313, 0.349, 0.013),
    "hand": (0.431, 0.245, 0.176),
    "upper-leg": (0.110, 0.049, 0.012),
    "knee": (0.158, -0.369, 0.032),
    "ankle": (0.220, -0.745, -0.001),
    "foot-1": (0.220, -0.810, 0.121),
}


def joint(name: str, side: str) -> np.ndarray:
    """A joint centre of `side` ("left" or "right"), m."""
    p = np.array(LEFT_JOINTS[name], dtype=float)
    if side == "right":
        p[0] = -p[0]
    return p


@lru_cache(maxsize=2)
def load_body(path: Path = BODY_GLB):
    """The skin as one watertight trimesh.Trimesh (m)."""
    import trimesh

    scene = trimesh.load(path, force="scene")
    mesh = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)
    if not mesh.is_watertight:
        raise ValueError(f"{path}: the body's skin is not a closed surface")
    return mesh
