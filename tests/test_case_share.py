"""Sharing a case as one file: export packs a folder into a .zip the library reads;
import unpacks it into a library folder, validated, atomically, never over a case
silently."""

import json
import zipfile

import numpy as np
import pytest

from husp.cases import CaseError, load_case, save_case
from husp.cases.share import export_case, import_case
from husp.cli import main
from tests.cases_fixtures import tiny_case


@pytest.fixture
def case_dir(tmp_path):
    return save_case(tiny_case(), tmp_path / "src" / "tiny")


def _entries(folder):
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def test_export_then_import_gives_the_same_case(case_dir, tmp_path):
    out = export_case(case_dir, tmp_path / "share" / "tiny.zip")
    assert zipfile.is_zipfile(out) and load_case(out).id == "tiny"
    dest = import_case(out, tmp_path / "library")
    assert dest == tmp_path / "library" / "tiny" and dest.is_dir()
    a, b = load_case(case_dir), load_case(dest)
    np.testing.assert_array_equal(a.frames.pixels, b.frames.pixels)
    np.testing.assert_array_equal(a.volume.data, b.volume.data)
    assert a.teaching == b.teaching and a.targets == b.targets
    assert _entries(tmp_path / "library") == ["tiny"]  # no temporary folder left


def test_export_keeps_an_existing_file(case_dir, tmp_path):
    out = tmp_path / "tiny.zip"
    out.write_bytes(b"mine")
    with pytest.raises(CaseError, match="exists already"):
        export_case(case_dir, out)
    assert out.read_bytes() == b"mine"
    export_case(case_dir, out, overwrite=True)
    assert load_case(out).id == "tiny"


def test_export_refuses_a_broken_case_and_writes_nothing(case_dir, tmp_path):
    m = json.loads((case_dir / "case.json").read_text())
    m["targets"][0]["tolerance_deg"] = -1
    (case_dir / "case.json").write_text(json.dumps(m))
    with pytest.raises(CaseError, match="targets\\[0\\].tolerance_deg: must be > 0"):
        export_case(case_dir, tmp_path / "out" / "tiny.zip")
    assert _entries(tmp_path / "out") == []


def test_export_wants_a_zip_name(case_dir, tmp_path):
    with pytest.raises(CaseError, match="must end in .zip"):
        export_case(case_dir, tmp_path / "tiny.tar")


def test_import_never_replaces_a_case_silently(case_dir, tmp_path):
    out = export_case(case_dir, tmp_path / "tiny.zip")
    lib = tmp_path / "library"
    dest = import_case(out, lib)
    (dest / "teaching" / "anatomy.md").write_text("# Edited by the teacher\n")
    with pytest.raises(CaseError, match="a case 'tiny' is in the library already"):
        import_case(out, lib)
    assert (dest / "teaching" / "anatomy.md").read_text() == "# Edited by the teacher\n"
    import_case(out, lib, overwrite=True)
    assert load_case(dest).teaching.anatomy.startswith("# Anatomy")
    assert _entries(lib) == ["tiny"]


def test_import_refuses_an_id_another_entry_holds(case_dir, tmp_path):
    out = export_case(case_dir, tmp_path / "tiny.zip")
    lib = tmp_path / "library"
    save_case(tiny_case(), lib / "my-copy")  # the same id under another folder name
    with pytest.raises(CaseError, match="'tiny' is the id of my-copy in the library"):
        import_case(out, lib)
    assert _entries(lib) == ["my-copy"]


def test_import_refuses_a_broken_file_and_leaves_the_library_alone(case_dir, tmp_path):
    lib = tmp_path / "library"
    save_case(tiny_case(), lib / "other")
    good = export_case(case_dir, tmp_path / "tiny.zip").read_bytes()
    (tmp_path / "cut.zip").write_bytes(good[: len(good) // 2])
    with pytest.raises(CaseError, match="cut.zip"):
        import_case(tmp_path / "cut.zip", lib)
    (tmp_path / "notes.zip").write_text("not an archive")
    with pytest.raises(CaseError, match="not a case directory, .zip or .tar archive"):
        import_case(tmp_path / "notes.zip", lib)
    with pytest.raises(CaseError, match="not a case file"):
        import_case(case_dir, lib)
    # a zip whose case.json is fine but whose frames file is not
    with (
        zipfile.ZipFile(tmp_path / "bad.zip", "w") as z,
        zipfile.ZipFile(tmp_path / "tiny.zip") as src,
    ):
        for name in src.namelist():
            data = src.read(name)
            z.writestr(name, data[:100] if name == "frames.npz" else data)
    with pytest.raises(CaseError, match="frames.npz"):
        import_case(tmp_path / "bad.zip", lib)
    assert _entries(lib) == ["other"]


def test_the_case_commands(case_dir, tmp_path, capsys):
    out = tmp_path / "tiny.zip"
    assert main(["case", "export", str(case_dir), "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert main(["case", "export", str(case_dir), "--out", str(out)]) == 1
    assert "exists already" in capsys.readouterr().err
    lib = tmp_path / "library"
    assert main(["case", "import", str(out), "--library", str(lib)]) == 0
    assert f"imported into {lib / 'tiny'}" in capsys.readouterr().out
    assert main(["case", "import", str(out), "--library", str(lib)]) == 1
    assert "in the library already" in capsys.readouterr().err
    assert main(["case", "check", str(lib / "tiny")]) == 0
