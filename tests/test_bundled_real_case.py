"""The bundled real case (husp/realcases/bone-surface-l14, from PLUS's BoneUltrasound_L14):
it loads, the build installs it beside the procedural cases, each target is reachable
(the engine says `at` at its pose, and only there), its contours lie on the bone line
of the images (a bright line with a dark acoustic shadow under it), and it is the studio's
output: the authored document (bone-surface-l14.authoring.json) is what it holds."""

import json

import numpy as np
import pytest
from scipy import ndimage

from husp import REPO_ROOT
from husp.cases import load_case
from husp.cases.engine import ImageEngine
from husp.cases.errors import CaseError
from husp.cases.placement import PAD_TO_ANATOMICAL
from husp.cli import main
from husp.realcases import content_hash, install_real_cases, shipped_cases
from husp.realcases.bone_l14 import BONE, CASE_DIR, CASE_ID, MUSCLE, authored, on_kept_frames

MAX_BYTES = 5_000_000


@pytest.fixture(scope="module")
def case():
    return load_case(CASE_DIR)


def test_it_is_shipped_compact_and_credited():
    assert CASE_DIR in shipped_cases()
    size = sum(p.stat().st_size for p in CASE_DIR.rglob("*") if p.is_file())
    assert size < MAX_BYTES / 2, f"{size} bytes"
    notice = (REPO_ROOT / "NOTICE").read_text()
    assert "BoneUltrasound_L14" in notice and "husp/realcases/bone-surface-l14" in notice


def test_it_loads_as_a_placed_real_recording(case, capsys):
    assert case.id == CASE_ID and case.frames is not None and case.volume is None
    assert case.preferred_source == "frame" and case.frames.count >= 10
    assert case.body_region == "thigh" and case.pad.axis_words["plus_x"] == "proximally"
    np.testing.assert_allclose(
        case.pad.pad_to_recording[:3, :3], PAD_TO_ANATOMICAL[:3, :3], atol=1e-9
    )
    assert case.probe.width_mm == pytest.approx(39.8, abs=0.3)  # the image, borders cropped
    assert (case.frames.pixels[:, 0, :] > 0).mean() > 0.5  # row 0 is the skin, not border
    assert main(["case", "check", str(CASE_DIR)]) == 0
    assert "bone surface (bone), muscle layer (muscle)" in capsys.readouterr().out


def test_every_target_is_reachable_and_only_at_its_own_pose(case):
    engine = ImageEngine(case)
    assert 2 <= len(case.targets) <= 3
    for t in case.targets:
        check = engine.check_target(t.pose, t)
        assert check.state == "at", (t.id, check)
        assert BONE in t.required_structures and not check.missing
        for other in case.targets:
            if other is not t:
                assert engine.check_target(other.pose, t).state != "at", (t.id, other.id)


def _line_and_shadow(img, line, s):
    """Mean grey on the line and in the band 3-10 mm under it (smoothed image)."""
    im = ndimage.gaussian_filter(img.astype(float), 2.0)
    cols = np.arange(int(line[0, 0]), int(line[-1, 0]) + 1)
    rows = np.interp(cols, line[:, 0], line[:, 1]).round().astype(int)
    on = im[rows, cols]
    near, far = int(3 / s), int(10 / s)
    under = np.array([im[r + near : r + far, c].mean() for r, c in zip(rows, cols, strict=True)])
    return on, under, cols, rows


def test_the_contours_lie_on_the_bone_line(case):
    s = case.probe.mm_per_px
    assert set(case.polygons) == set(range(case.frames.count))  # drawn on every frame
    for k, img in enumerate(case.frames.pixels):
        (bone,) = case.polygons[k][BONE]
        on, under, cols, rows = _line_and_shadow(img, bone, s)
        assert len(cols) * s > 15.0  # the line spans most of the bone's curve (mm)
        assert on.mean() > 2.5 * np.median(img), k  # a bright line ...
        assert under.mean() < 0.5 * on.mean(), k  # ... with a shadow under it
        # it is the line's crest: one pixel off it is dimmer on average
        im = ndimage.gaussian_filter(img.astype(float), 2.0)
        for off in (-6, 6):
            assert im[rows + off, cols].mean() < on.mean(), (k, off)
        # deeper than the muscle: every point of the muscle outline lies above the bone line
        (muscle,) = case.polygons[k][MUSCLE]
        assert np.all(muscle[:, 1] < np.interp(muscle[:, 0], bone[:, 0], bone[:, 1])), k
        np.testing.assert_array_equal(muscle[0], muscle[-1])  # closed


def test_the_build_installs_it_and_keeps_it_until_it_changes(tmp_path):
    out = tmp_path / "cases"
    out.mkdir()
    first = install_real_cases(out, {})
    assert first["installed"] == [CASE_ID] and first["hashes"][CASE_ID] == content_hash(CASE_DIR)
    assert load_case(out / CASE_ID).id == CASE_ID
    assert sorted(p.name for p in out.iterdir()) == [CASE_ID]  # no temporary folder left
    (out / CASE_ID / "teaching" / "anatomy.md").write_text("# A teacher's own words\n" * 30)
    again = install_real_cases(out, first["hashes"])
    assert again["cached"] == [CASE_ID] and again["installed"] == []
    assert (out / CASE_ID / "teaching" / "anatomy.md").read_text().startswith("# A teacher")
    changed = install_real_cases(out, {CASE_ID: "an older version"})
    assert changed["installed"] == [CASE_ID]
    assert load_case(out / CASE_ID).teaching == load_case(CASE_DIR).teaching


def test_the_bundled_build_lists_it_beside_the_procedural_cases(tmp_path, monkeypatch):
    """`husp cases build` (build_all; the procedural cases left out here for speed) installs
    it and names it in index.json; the next build finds it cached."""
    from husp.phantom import build, library

    monkeypatch.setattr(library, "CASES", [])
    out = tmp_path / "cases"
    rep = build.build_all(out, progress=False)
    assert rep["real_installed"] == [CASE_ID] and rep["built"] == []
    index = json.loads((out / build.INDEX).read_text())
    assert CASE_ID in index["cases"] and index["real_cases"][CASE_ID] == content_hash(CASE_DIR)
    assert build.build_all(out, progress=False)["real_cached"] == [CASE_ID]
    assert build.ensure_bundled(out, progress=False) == [out / CASE_ID]


def test_it_is_the_studios_output(case):
    """Structures, targets and teaching texts are the authored document's; the outlines on
    its keyframes are the ones drawn (on the kept frames: every other one), the frames
    between are blended, and provenance says so."""
    a = authored()
    doc = a["document"]
    assert [s.name for s in case.structures] == [s["name"] for s in doc["structures"]]
    assert [t.as_dict() for t in case.targets] == doc["targets"]
    assert case.teaching.reading == doc["teaching"]["reading"]
    kept = case.provenance["kept_frames"]
    for name, keys in doc["keyframes"].items():
        assert len(keys) >= 2, name  # drawn on a few frames, not every one
        for frame, lines in keys.items():
            np.testing.assert_allclose(case.polygons[kept.index(int(frame))][name][0], lines[0])
        assert case.provenance["authoring"]["keyframes"][name] == sorted(
            kept.index(int(f)) for f in keys
        )


def test_a_keyframe_on_a_frame_that_is_not_kept_is_refused():
    doc = authored()["document"]
    odd = {**doc, "keyframes": {BONE: {"3": doc["keyframes"][BONE]["0"]}}}
    with pytest.raises(CaseError, match=r"frames \[3\] are not kept"):
        on_kept_frames(odd, np.arange(0, 21, 2))
