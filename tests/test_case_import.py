"""Importers on every PLUS file in ../shared, the transform chain, orientation codes,
INVALID frames, corrupt files, and still images / DICOM with a CSV of poses."""

import shutil

import numpy as np
import pytest

from husp.cases import CaseError, load_case
from husp.cases.importers import import_recording
from husp.cases.importers.plus_sequence import import_plus_sequence
from husp.cli import main

PLUS = ("data", "plus")
CONFIGS = {
    "SpinePhantomFreehand": "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml",
    "BoneUltrasound_L14": "BoneUltrasound_L14_config.xml",
    "NwirePhantomFreehand": "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml",
}
# recordings whose transforms do not reach Reference: the frame they are imported in
REFERENCE = {"Prostate10_video.igs.mhd": "Tracker", "SyntheticVideoBuffer20.igs.mha": "Tracker"}
# file -> (frames imported, INVALID-transform frames, frames without the chain's transforms)
EXPECTED = {
    "BoneUltrasound_L14.igs.mha": (21, 0, 0),
    "NwirePhantomFreehand.igs.mha": (97, 0, 0),
    "NwirePhantomFreehand.igs.nrrd": (97, 0, 0),
    "Prostate10_video.igs.mhd": (9, 0, 1),  # its header has no fields for frame 2
    "SpinePhantomFreehand.igs.mha": (21, 0, 0),
    "SyntheticVideoBuffer20.igs.mha": (20, 0, 0),
    "vtkVolumeReconstructorTestNNMEANvolumeRef.mha": (105, 0, 0),  # a volume: its slices
}
TRACKING_ONLY = "WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha"


def _config(require_shared, name):
    stem = name.split(".")[0]
    return require_shared(*PLUS, "ConfigFiles", CONFIGS[stem]) if stem in CONFIGS else None


def test_every_shared_file_is_covered(shared):
    folder = shared(*PLUS, "TestImages")
    names = {p.name for p in folder.iterdir() if not p.name.endswith(".raw")}
    assert names == set(EXPECTED) | {TRACKING_ONLY}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_imports(shared, name):
    path = shared(*PLUS, "TestImages", name)
    case, rep = import_recording(
        path, _config(shared, name), progress=False, reference=REFERENCE.get(name)
    )
    n, invalid, missing = EXPECTED[name]
    assert (rep.frames_imported, rep.skipped_invalid_transform) == (n, invalid)
    assert rep.skipped_missing_transform == missing
    assert case.frames.pixels.dtype == np.uint8 and case.frames.count == n
    assert np.all(np.isfinite(case.frames.image_to_recording))


def test_tracking_only_file_is_rejected(shared):
    with pytest.raises(CaseError, match="has no image frames"):
        import_recording(shared(*PLUS, "TestImages", TRACKING_ONLY), progress=False)


def test_metaio_and_nrrd_give_the_same_frames(shared):
    cfg = _config(shared, "NwirePhantomFreehand")
    a, _, _, _ = import_plus_sequence(
        shared(*PLUS, "TestImages", "NwirePhantomFreehand.igs.mha"), cfg, progress=False
    )
    b, _, _, _ = import_plus_sequence(
        shared(*PLUS, "TestImages", "NwirePhantomFreehand.igs.nrrd"), cfg, progress=False
    )
    np.testing.assert_array_equal(a.pixels, b.pixels)
    np.testing.assert_allclose(a.image_to_recording, b.image_to_recording)


def _header_matrix(text: str, key: str) -> np.ndarray:
    line = next(x for x in text.splitlines() if x.startswith(key + " ="))
    return np.array([float(v) for v in line.split("=")[1].split()]).reshape(4, 4)


def test_transform_chain_matches_hand_computed_corner(shared):
    """ImageToReference = inv(ReferenceToTracker)·ProbeToTracker·ImageToProbe on (c, r, 0, 1)."""
    path = shared(*PLUS, "TestImages", "BoneUltrasound_L14.igs.mha")
    frames, rep, _, _ = import_plus_sequence(
        path, _config(shared, "BoneUltrasound_L14"), progress=False
    )
    assert rep.chain.startswith("inv(ReferenceToTracker)·ProbeToTracker·ImageToProbe")
    header = path.read_bytes()[:20000].decode("latin-1")
    probe = _header_matrix(header, "Seq_Frame0007_ProbeToTrackerTransform")
    ref = _header_matrix(header, "Seq_Frame0007_ReferenceToTrackerTransform")
    image_to_probe = np.array(  # BoneUltrasound_L14_config.xml, Transform Image -> Probe
        [
            [0.000796231, 0.0854272, 0.000850194, 12.74],
            [-0.0853999, 0.000772721, 0.00233653, 50.76],
            [0.00232863, -0.000871617, 0.0853992, -0.5],
            [0, 0, 0, 1],
        ]
    )
    corner = np.array([819.0, 615.0, 0.0, 1.0])  # bottom-right pixel of the 820x616 MF frame
    expected = np.linalg.solve(ref, probe @ (image_to_probe @ corner))
    # the case stores frames marker-left (mirrored): MF column 819 is column 0
    np.testing.assert_allclose(frames.image_to_recording[7] @ [0, 615, 0, 1], expected, atol=1e-9)


def test_invalid_transforms_are_skipped_and_counted(shared, tmp_path):
    src = shared(*PLUS, "TestImages", "SpinePhantomFreehand.igs.mha")
    raw = src.read_bytes()
    for k in (3, 11):
        key = f"Seq_Frame{k:04d}_ProbeToTrackerTransformStatus = OK".encode()
        assert key in raw
        raw = raw.replace(key, key[:-2] + b"INVALID")
    (tmp_path / "s.mha").write_bytes(raw)
    frames, rep, _, _ = import_plus_sequence(
        tmp_path / "s.mha", _config(shared, "SpinePhantomFreehand"), progress=False
    )
    assert (rep.frames_imported, rep.skipped_invalid_transform) == (19, 2)
    assert 3 not in frames.source_index and 11 not in frames.source_index


@pytest.mark.parametrize("code", ["UFA", "MNA", "UNA", "MF"])
def test_orientation_codes_are_brought_to_marker_left(shared, tmp_path, code):
    """Stored pixels in orientation `code` -> MF (flip U columns, N rows) -> the case's
    marker-left orientation (PLUS UF: MF mirrored left-right)."""
    from husp.cases.importers.sequence_file import read_sequence_file

    src = shared(*PLUS, "TestImages", "SyntheticVideoBuffer20.igs.mha")
    raw = src.read_bytes().replace(
        b"UltrasoundImageOrientation = MFA", f"UltrasoundImageOrientation = {code}".encode(), 1
    )
    (tmp_path / "o.mha").write_bytes(raw)
    stored = read_sequence_file(tmp_path / "o.mha").pixels
    got, rep, _, _ = import_plus_sequence(
        tmp_path / "o.mha", reference_frame="Tracker", progress=False
    )
    mf = stored[:, :, ::-1] if code[0] == "U" else stored
    mf = mf[:, ::-1, :] if code[1] == "N" else mf
    np.testing.assert_array_equal(got.pixels, mf[:, :, ::-1])
    assert np.any(stored != stored[:, :, ::-1]) and np.any(stored != stored[:, ::-1])


def test_corrupt_files_give_clear_errors(shared, tmp_path):
    src = shared(*PLUS, "TestImages", "SyntheticVideoBuffer20.igs.mha").read_bytes()
    (tmp_path / "trunc.mha").write_bytes(src[: len(src) - 3000])
    with pytest.raises(CaseError, match="trunc.mha: CompressedDataSize: truncated"):
        import_plus_sequence(tmp_path / "trunc.mha", progress=False)
    garbled = bytearray(src)
    garbled[len(src) - 5000 : len(src) - 4000] = bytes(1000)
    (tmp_path / "bad.mha").write_bytes(bytes(garbled))
    with pytest.raises(CaseError, match="bad.mha: CompressedData: (corrupt|truncated) zlib"):
        import_plus_sequence(tmp_path / "bad.mha", progress=False)
    mhd = shared(*PLUS, "TestImages", "Prostate10_video.igs.mhd")
    shutil.copy(shared(*PLUS, "TestImages", "Prostate10_video.raw"), tmp_path)
    text = mhd.read_text().replace("DimSize = 640 480 10", "DimSize = 640 480 11")
    (tmp_path / "p.mhd").write_text(text)
    with pytest.raises(CaseError, match="Prostate10_video.raw: DimSize: pixel data is 3072000"):
        import_plus_sequence(tmp_path / "p.mhd", progress=False)
    (tmp_path / "p.mhd").write_text(text.replace("Prostate10_video.raw", "gone.raw"))
    with pytest.raises(CaseError, match="ElementDataFile: pixel file 'gone.raw' not found"):
        import_plus_sequence(tmp_path / "p.mhd", progress=False)


def test_import_command_writes_a_valid_case(shared, tmp_path, capsys):
    name = "BoneUltrasound_L14.igs.mha"
    args = ["import", str(shared(*PLUS, "TestImages", name)), "--quiet"]
    args += ["--config", str(_config(shared, name)), "--out", str(tmp_path / "bone")]
    assert main(args) == 0
    assert "21 of 21 frames imported" in capsys.readouterr().out
    case = load_case(tmp_path / "bone")
    assert case.frames.count == 21 and case.preferred_source == "frame"
    assert case.provenance["plus_volume_reconstruction"]["interpolation"] == "LINEAR"


def test_still_images_and_dicom_with_a_pose_table(tmp_path):
    import matplotlib.image
    import pydicom
    from pydicom.dataset import FileDataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, UltrasoundImageStorage, generate_uid

    rng = np.random.default_rng(2)
    imgs = [rng.integers(0, 256, (40, 60), dtype=np.uint8) for _ in range(3)]
    for i, im in enumerate(imgs[:2]):
        matplotlib.image.imsave(tmp_path / f"f{i}.png", np.stack([im] * 3, axis=-1))
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = UltrasoundImageStorage
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = FileDataset(str(tmp_path / "f2.dcm"), {}, file_meta=meta, preamble=b"\0" * 128)
    ds.SOPClassUID, ds.SOPInstanceUID, ds.Modality = UltrasoundImageStorage, generate_uid(), "US"
    ds.Rows, ds.Columns, ds.SamplesPerPixel = 40, 60, 1
    ds.PhotometricInterpretation, ds.BitsAllocated, ds.BitsStored = "MONOCHROME2", 8, 8
    ds.HighBit, ds.PixelRepresentation, ds.PixelSpacing = 7, 0, [0.2, 0.2]
    ds.PixelData = imgs[2].tobytes()
    ds.save_as(tmp_path / "f2.dcm", enforce_file_format=True)
    (tmp_path / "poses.csv").write_text(
        "image,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,mm_per_px\n"
        "f0.png,0,0,0,0,0,0,0.2\n"
        "f1.png,1.5,0,0,0,0,0,0.2\n"
        "f2.dcm,3,0,0,0,0,90,\n"
    )
    case, rep = import_recording(tmp_path / "poses.csv", progress=False)
    assert rep.frames_imported == 3
    np.testing.assert_array_equal(case.frames.pixels[0], imgs[0])
    np.testing.assert_array_equal(case.frames.pixels[2], imgs[2])
    m = case.frames.image_to_recording
    # pixel (col 59, row 10) of frame 1: y = (59 - 29.5)·0.2, z = 10·0.2, x = 1.5
    np.testing.assert_allclose(m[1] @ [59, 10, 0, 1], [1.5, 5.9, 2.0, 1.0], atol=1e-12)
    # frame 2 is turned 90° about the beam: its columns run along -x
    np.testing.assert_allclose(m[2] @ [59, 0, 0, 1], [3 - 5.9, 0, 0, 1], atol=1e-12)
    (tmp_path / "bad.csv").write_text(
        "image,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\nf0.png,0,0,0,0,0,0\n"
    )
    with pytest.raises(CaseError, match=r"bad.csv: line 2.mm_per_px: required"):
        import_recording(tmp_path / "bad.csv", progress=False)
    assert pydicom.dcmread(tmp_path / "f2.dcm").Modality == "US"
