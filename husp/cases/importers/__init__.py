"""Importers: real tracked recordings in, a case out.

- PLUS sequence files (MetaIO .mha / .mhd+.raw, NRRD .seq.nrrd / .igs.nrrd) with an
  optional PLUS device-set XML (ImageToProbe calibration, reconstruction settings):
  `husp.cases.importers.plus_sequence`.
- Still images (PNG) or DICOM ultrasound with a CSV table of poses:
  `husp.cases.importers.stills`.

`import_recording(path, config, reference=None)` picks by file name and returns (Case,
ImportReport); `coordinate_frames(path)` lists the frames a PLUS recording's transforms
name (the `reference` an author may pick); `husp import SEQUENCE [--config XML]
[--reference NAME] --out CASE_DIR` writes the case (docs/importing.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from husp.cases.errors import CaseError
from husp.cases.format import Case, Frames, PadMapping, ProbeGeometry, Teaching
from husp.cases.geometry import frame_probe_poses
from husp.cases.importers.plus_sequence import (
    ImportReport,
    coordinate_frames,
    import_plus_sequence,
)

__all__ = ["ImportReport", "coordinate_frames", "import_plus_sequence", "import_recording"]

SEQUENCE_SUFFIXES = (".mha", ".mhd", ".nrrd", ".nhdr")


def fit_pad_mapping(frames: Frames, margin_mm: float = 10.0) -> PadMapping:
    """A pad frame for a recording: origin at the mean contact point, z along the mean beam
    direction, y along the mean array direction (so the recorded sweep lies on the pad),
    and the pad area = the contact points' extent plus half the image width and a margin."""
    pos, rot = frame_probe_poses(frames.image_to_recording, frames.width)
    z = rot[:, :, 2].mean(axis=0)
    z /= np.linalg.norm(z)
    y = rot[:, :, 1].mean(axis=0)
    y -= z * (y @ z)
    if np.linalg.norm(y) < 1e-6:
        raise CaseError("frames", "image_to_recording", "cannot fit a pad: degenerate axes")
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = pos.mean(axis=0)
    return fit_pad_area(frames, t, None, margin_mm)


def fit_pad_area(
    frames: Frames,
    pad_to_recording: np.ndarray,
    axis_words: dict[str, str] | None = None,
    margin_mm: float = 10.0,
) -> PadMapping:
    """The pad for `frames` with the axes of `pad_to_recording`: its origin moved along the
    pad's z (the beam) to the contact points' mean depth, so the skin lines lie on the pad,
    and its area = the contact points' extent plus half the image width and a margin."""
    t = np.array(pad_to_recording, dtype=float)
    pos, _ = frame_probe_poses(frames.image_to_recording, frames.width)
    local = (pos - t[:3, 3]) @ t[:3, :3]
    t[:3, 3] += t[:3, 2] * float(local[:, 2].mean())
    half_w = (
        0.5
        * (frames.width - 1)
        * float(np.median(np.linalg.norm(frames.image_to_recording[:, :3, 0], axis=1)))
    )
    pad_x = (float(local[:, 0].min()) - margin_mm, float(local[:, 0].max()) + margin_mm)
    pad_y = (
        float(local[:, 1].min()) - half_w - margin_mm,
        float(local[:, 1].max()) + half_w + margin_mm,
    )
    return PadMapping(t, pad_x, pad_y, axis_words)


def probe_geometry_of(frames: Frames) -> ProbeGeometry:
    su = float(np.median(np.linalg.norm(frames.image_to_recording[:, :3, 0], axis=1)))
    sv = float(np.median(np.linalg.norm(frames.image_to_recording[:, :3, 1], axis=1)))
    s = 0.5 * (su + sv)
    return ProbeGeometry((frames.width - 1) * su, (frames.height - 1) * sv, s)


def _slug(name: str) -> str:
    base = name.lower()
    for suf in (".igs.mha", ".igs.mhd", ".igs.nrrd", ".seq.nrrd", ".mha", ".mhd", ".nrrd", ".csv"):
        if base.endswith(suf):
            base = base[: -len(suf)]
            break
    out = "".join(c if c.isalnum() or c in "-_." else "-" for c in base).strip("-.")
    return out or "imported"


def _teaching(source: str, report: ImportReport, frames: Frames) -> Teaching:
    anatomy = (
        f"# {source}\n\nAn imported tracked ultrasound recording ({frames.count} frames of "
        f"{frames.width}×{frames.height} px). It carries no anatomical annotation: the "
        "structures in it are whatever was scanned.\n"
    )
    reading = (
        "# Reading the image\n\nThe top of the image is the transducer face; depth grows "
        "downwards. Bright lines are strong reflectors (bone surfaces, wires, fascia); a "
        "dark band under a bright line is an acoustic shadow. The image shown is the "
        "recorded frame nearest to your probe pose, or a slice of the reconstructed volume.\n"
    )
    mistakes = (
        "# Common mistakes\n\n- Moving off the swept area: outside it there is no image data "
        "and the view stops changing.\n- Reading a reconstructed slice that cuts across the "
        "sweep: its detail is only as good as the frames that passed near it.\n"
    )
    return Teaching(anatomy, reading, mistakes)


def import_recording(
    path: str | Path,
    config: str | Path | None = None,
    progress: bool = True,
    reference: str | None = None,
) -> tuple[Case, ImportReport]:
    """Import a recording as a case. `reference`: the coordinate frame the frames are placed
    in (default Reference, or the configuration's VolumeReconstruction ReferenceCoordinateFrame);
    `coordinate_frames(path)` lists the ones a PLUS recording has. Not for a CSV table."""
    path = Path(path)
    name = path.name.lower()
    if name.endswith(".csv"):
        from husp.cases.importers.stills import import_stills

        if reference is not None:
            raise CaseError(path.name, None, "--reference is for PLUS sequences, not a CSV table")
        frames, report = import_stills(path, progress=progress)
        recon = None
    elif name.endswith(SEQUENCE_SUFFIXES):
        frames, report, _seq, cfg = import_plus_sequence(
            path, config, reference_frame=reference, progress=progress
        )
        recon = cfg.reconstruction.as_dict() if cfg and cfg.reconstruction else None
    else:
        raise CaseError(path.name, None, "unknown recording type (.mha .mhd .nrrd or .csv)")
    provenance = {
        "importer": "husp.cases.importers",
        "source": str(path),
        "config": str(config) if config else None,
        "reference": reference,
        "report": report.as_dict(),
    }
    if recon is not None:
        provenance["plus_volume_reconstruction"] = recon
    case = Case(
        id=_slug(path.name),
        title=f"Imported recording {path.name}",
        body_region="unknown",
        side="none",
        pad=fit_pad_mapping(frames),
        probe=probe_geometry_of(frames),
        structures=[],
        targets=[],
        teaching=_teaching(path.name, report, frames),
        frames=frames,
        preferred_source="frame",
        description=f"Imported from {path.name}: {report.frames_imported} frames.",
        provenance=provenance,
    )
    return case, report
