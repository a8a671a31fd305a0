"""The region folders (husp/phantom/regions/<region>/): the loader finds each by its folder,
reads its cases.toml and teaching text, says what is wrong with a bad one, and a new region
is one new folder that the build turns into a case with no other file edited."""

import shutil

import pytest

from husp.cases import load_case
from husp.phantom import build, library
from husp.phantom.library import REGIONS_DIR, RegionError, discover, load_region


def test_bundled_regions_are_their_folders():
    assert list(library.REGIONS) == [  # cases.toml's order
        "wrist",
        "thigh",
        "knee",
        "shoulder",
        "elbow-medial",
        "elbow-lateral",
        "ankle-posterior",
        "ankle-lateral",
    ]
    for name, r in library.REGIONS.items():
        assert r.folder == REGIONS_DIR / name
        names = {p.relative_to(r.folder).as_posix() for p in r.files()}
        assert {"anatomy.py", "cases.toml", "teaching/anatomy.md"} <= names
        assert all(c.region == name and c.axis_words["plus_x"] == "proximally" for c in r.cases)
    assert [c.id for c in library.CASES] == [
        "wrist-carpal-tunnel",
        "wrist-ulnar-radial",
        "femoral-triangle-sax",
        "femoral-vessels-lax",
        "knee-suprapatellar",
        "shoulder-anterior",
        "elbow-cubital-tunnel",
        "elbow-common-extensor",
        "ankle-achilles",
        "ankle-atfl",
    ]
    # positions by landmark: "crease + 1" is 1 mm distal to the wrist crease (y = 50 mm)
    t = library.CASES[0].targets[0]
    assert (t.x_r, t.y_r) == (29.0, 51.0)


@pytest.fixture
def elbow(tmp_path):
    """A new region: the knee's folder copied as 'elbow', its case renamed."""
    root = tmp_path / "regions"
    folder = root / "elbow"
    shutil.copytree(REGIONS_DIR / "knee", folder, ignore=shutil.ignore_patterns("__pycache__"))
    toml = folder / "cases.toml"
    toml.write_text(toml.read_text().replace('id = "knee-suprapatellar"', 'id = "elbow-test"'))
    return folder


def _edit(folder, old, new):
    p = folder / "cases.toml"
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))


def test_a_new_region_is_a_new_folder_and_builds(elbow, tmp_path, monkeypatch):
    regions = discover(elbow.parent)
    assert list(regions) == ["elbow"]
    spec = regions["elbow"].cases[0]
    assert spec.region == "elbow" and spec.id == "elbow-test"
    monkeypatch.setattr(library, "REGIONS", regions)
    monkeypatch.setattr(library, "CASES", regions["elbow"].cases)
    rep = build.build_all(tmp_path / "out", spacing_mm={"elbow": 1.0}, progress=False)
    assert rep["built"] == ["elbow-test"]
    case = load_case(tmp_path / "out" / "elbow-test")
    assert case.body_region == "elbow" and case.pad.axis_words == spec.axis_words
    assert case.teaching.anatomy == (elbow / "teaching" / "anatomy.md").read_text()


def test_an_edit_to_any_file_of_a_region_changes_the_build_hash(elbow, monkeypatch):
    monkeypatch.setattr(library, "REGIONS", discover(elbow.parent))
    before = build.generator_hash()
    md = elbow / "teaching" / "mistakes.md"
    md.write_text(md.read_text() + "\n- One more mistake.\n")
    assert build.generator_hash() != before


def test_a_case_may_have_its_own_teaching_folder(elbow):
    own = elbow / "teaching" / "own"
    own.mkdir()
    for n in ("anatomy", "reading", "mistakes"):
        (own / f"{n}.md").write_text(f"# Own {n}\n")
    _edit(
        elbow,
        'pad_origin_r = "superior pole"',
        'pad_origin_r = "superior pole"\nteaching = "teaching/own"',
    )
    spec = load_region(elbow).cases[0]
    assert spec.reading == "# Own reading\n"


@pytest.mark.parametrize(
    "old, new, expected",
    [
        (
            "y_r = 44.0",
            'y_r = "kneecap + 2"',
            "cases[0].targets[1].y_r: 'kneecap + 2' is not a number",
        ),
        ("y_r = 44.0", "y_r = true", "cases[0].targets[1].y_r: must be a finite number"),
        ("y_r = 44.0", "y_r = 44.0\nyaw = 90", "cases[0].targets[1]: unknown key 'yaw'"),
        ("seed = 37", "seed = 37, focus = 3", "region.bmode: unknown key 'focus'"),
        ("seed = 37", 'seed = "37"', "region.bmode.seed: must be an integer"),
        ("focus_mm = 14.0", 'focus_mm = "deep"', "region.bmode.focus_mm: must be a finite number"),
        ("mm_per_px = 0.063", "mm_per_px = 0", "region.probe.mm_per_px: must be > 0"),
        ("grey_gamma = 1.7", "grey_gamma = 0.0", "region.bmode.grey_gamma: must be > 0"),
        (
            "psf_lateral_fwhm_mm = 1.0",
            "psf_lateral_fwhm_mm = -1.0",
            "region.bmode.psf_lateral_fwhm_mm: must be >= 0",
        ),
        ('plus_y = "medially"\n', "", "region.axis_words.plus_y: is required"),
        ('id = "elbow-test"', 'id = "Elbow Test"', "cases[0].id: must be lower-case"),
        ('pad_origin_r = "superior pole"', "pad_origin_r = [1.0]", "cases[0].pad_origin_r"),
        (
            "sweep_y_r = 45.0",
            'sweep_y_r = 45.0\nteaching = "../knee"',
            "cases[0].teaching: must be",
        ),
        ("[[cases.targets]]", "[[cases.targetz]]", "cases[0]: unknown key 'targetz'"),
        ("[region]", "[region", "not valid TOML"),
    ],
)
def test_a_bad_cases_toml_says_file_key_and_what(elbow, old, new, expected):
    _edit(elbow, old, new)
    with pytest.raises(RegionError) as e:
        load_region(elbow)
    assert "cases.toml" in str(e.value) and expected in str(e.value)


def test_missing_teaching_and_duplicate_ids_are_errors(elbow):
    (elbow / "teaching" / "reading.md").unlink()
    with pytest.raises(RegionError, match=r"teaching/reading.md cannot be read"):
        load_region(elbow)
    shutil.copy(REGIONS_DIR / "knee" / "teaching" / "reading.md", elbow / "teaching")
    shutil.copytree(elbow, elbow.parent / "hip")
    with pytest.raises(RegionError, match=r"elbow-test: case id already used by region 'elbow'"):
        discover(elbow.parent)


def test_cases_build_spacing_applies_to_every_region(elbow, tmp_path, monkeypatch, capsys):
    """`husp cases build --spacing MM` coarsens every region folder, a new one too (it used
    to name the wrist and the thigh only)."""
    from husp.cli import main

    regions = discover(elbow.parent)
    monkeypatch.setattr(library, "REGIONS", regions)
    monkeypatch.setattr(library, "CASES", regions["elbow"].cases)
    assert main(["cases", "build", "--out", str(tmp_path / "out"), "--spacing", "1.0"]) == 0
    assert "built   elbow-test" in capsys.readouterr().out
    assert load_case(tmp_path / "out" / "elbow-test").provenance["voxel_mm"] == 1.0
