"""Make the bundled real case `bone-surface-l14` from the PLUS toolkit's BoneUltrasound_L14
recording (../shared/data/plus, BSD-3-Clause): a real B-mode sweep of muscle layers over
a bone surface, 21 frames of 820 x 616 px at 0.085 mm/px, tracked.

    .venv/bin/python -m husp.realcases.bone_l14 [--shared DIR]

rewrites husp/realcases/bone-surface-l14/ (case.json, frames.npz, polygons.json, the
teaching texts). Its targets, structures, outlines and teaching texts were authored in the
studio (`husp author`, docs/authoring.md) on the whole recording; the studio's document is
husp/realcases/bone-surface-l14.authoring.json. This module takes the same steps the studio
took (import with the recording's calibration, crop to the image, place on the body), keeps
every other frame (0.8 mm apart along the 8 mm sweep, so the case stays small: the
document's keyframes are all on kept frames) and builds the case from the document through
the studio's own code (husp.authoring.document.build_case).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from husp.authoring.document import build_case
from husp.cases import save_case
from husp.cases.crop import crop_case
from husp.cases.errors import CaseError
from husp.cases.format import Case, load_case
from husp.cases.importers import import_recording
from husp.cases.placement import place_on_body

CASE_ID = "bone-surface-l14"
HERE = Path(__file__).resolve().parent
CASE_DIR = HERE / CASE_ID
AUTHORED = HERE / f"{CASE_ID}.authoring.json"
RECORDING = ("data", "plus", "TestImages", "BoneUltrasound_L14.igs.mha")
CONFIG = ("data", "plus", "ConfigFiles", "BoneUltrasound_L14_config.xml")
KEEP_EVERY = 2  # frames kept: 0, 2, ... 20
BONE, MUSCLE = "bone surface", "muscle layer"


def authored() -> dict:
    """The studio's document and what the studio did before it (crop box, placement)."""
    return json.loads(AUTHORED.read_text(encoding="utf-8"))


def _keep_every(case: Case, step: int) -> tuple[Case, np.ndarray]:
    f = case.frames
    keep = np.arange(0, f.count, step)
    frames = dataclasses.replace(
        f,
        pixels=np.ascontiguousarray(f.pixels[keep]),
        image_to_recording=f.image_to_recording[keep],
        timestamps_s=f.timestamps_s[keep],
        source_index=f.source_index[keep],
    )
    return dataclasses.replace(case, frames=frames), keep


def on_kept_frames(doc: dict, keep: np.ndarray) -> dict:
    """The document with its keyframes renumbered from the studio's frames to the kept ones
    (CaseError if one was drawn on a frame that is not kept)."""
    index = {int(k): i for i, k in enumerate(keep)}
    doc = dict(doc)
    keyframes = {}
    for name, keys in doc["keyframes"].items():
        lost = sorted(int(f) for f in keys if int(f) not in index)
        if lost:
            raise CaseError(AUTHORED.name, f"keyframes.{name}", f"frames {lost} are not kept")
        keyframes[name] = {str(index[int(f)]): lines for f, lines in keys.items()}
    doc["keyframes"] = keyframes
    return doc


def make_case(shared: Path) -> Case:
    a = authored()
    studio = a["studio"]
    case, _ = import_recording(shared.joinpath(*RECORDING), shared.joinpath(*CONFIG), False)
    if case.frames.count != studio["frames"]:
        raise CaseError(
            AUTHORED.name, "studio.frames", f"{case.frames.count} frames, not {studio['frames']}"
        )
    case = crop_case(case, tuple(studio["crop"]["box_px"]))
    case, keep = _keep_every(case, KEEP_EVERY)
    # the recording says neither where on the body nor which way it swept: the author's
    # choice in the studio (the thigh, the probe moving distally)
    p = studio["placement"]
    case = place_on_body(case, p["region"], p["side"], p["sweep"])
    built = build_case(
        on_kept_frames(a["document"], keep), case, studio["authoring"].get("version")
    )
    built.provenance = {
        "derived_from": "PLUS toolkit test data TestImages/BoneUltrasound_L14.igs.mha with "
        "ConfigFiles/BoneUltrasound_L14_config.xml (BSD 3-Clause, (c) the PLUS toolkit "
        "authors; NOTICE)",
        "maker": "husp.realcases.bone_l14",
        "kept_frames": keep.tolist(),
        "crop": case.provenance.get("crop"),
        "placement": case.provenance.get("placement"),
        "chain": case.provenance.get("report", {}).get("chain"),
        "authoring": {
            "studio": AUTHORED.name,
            "version": studio["authoring"].get("version"),
            "keyframes": {
                n: sorted(int(f) for f in k)
                for n, k in on_kept_frames(a["document"], keep)["keyframes"].items()
            },
        },
    }
    return built


def main(argv: list[str] | None = None) -> int:
    from husp import REPO_ROOT

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared", default=str(REPO_ROOT.parent / "shared"))
    args = p.parse_args(argv)
    case = make_case(Path(args.shared))
    save_case(case, CASE_DIR, overwrite=True)
    load_case(CASE_DIR)
    size = sum(q.stat().st_size for q in CASE_DIR.rglob("*") if q.is_file())
    print(f"wrote {CASE_DIR} ({size / 1e6:.2f} MB)")
    for t in case.targets:
        print(f"  target {t.id}: {t.pose}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
