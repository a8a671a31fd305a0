"""Importing a recording: the coordinate frame the author picks (--reference), the frames a
recording names, and recordings that hold no B-mode images refused with a message saying
so (RF data, scope lines, wider than 8 bits, colour), as PLUS labels them."""

import numpy as np
import pytest

from husp.cases import CaseError, load_case
from husp.cases.importers import coordinate_frames, import_recording
from husp.cli import main

PLUS = ("data", "plus", "TestImages")
IDENTITY = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"


def write_sequence(path, pixels, element_type="MET_UCHAR", extra=(), transform="ProbeToTracker"):
    """A PLUS MetaIO sequence (uncompressed, LOCAL data) of `pixels` (N, H, W[, C]) with one
    per-frame transform `transform` (identity, OK) and the header lines `extra`."""
    n, h, w = pixels.shape[:3]
    channels = pixels.shape[3] if pixels.ndim == 4 else 1
    lines = [
        "ObjectType = Image",
        "NDims = 3",
        "BinaryData = True",
        "BinaryDataByteOrderMSB = False",
        "CompressedData = False",
        f"DimSize = {w} {h} {n}",
        "Kinds = domain domain list",
        f"ElementNumberOfChannels = {channels}",
        "ElementSpacing = 0.2 0.2 1",
        f"ElementType = {element_type}",
        "UltrasoundImageOrientation = MF",
        *extra,
    ]
    for k in range(n):
        lines += [
            f"Seq_Frame{k:04d}_{transform}Transform = {IDENTITY}",
            f"Seq_Frame{k:04d}_{transform}TransformStatus = OK",
            f"Seq_Frame{k:04d}_Timestamp = {k * 0.1}",
        ]
    lines.append("ElementDataFile = LOCAL")
    path.write_bytes(("\n".join(lines) + "\n").encode() + pixels.astype(pixels.dtype).tobytes())
    return path


def _grey(n=3, h=24, w=32, dtype=np.uint8):
    return np.random.default_rng(3).integers(0, 200, (n, h, w)).astype(dtype)


def test_a_recording_without_reference_names_its_frames_and_the_option(shared):
    path = shared(*PLUS, "Prostate10_video.igs.mhd")
    with pytest.raises(CaseError) as e:
        import_recording(path, progress=False)
    msg = str(e.value)
    assert "no transform reaches 'Reference'" in msg
    assert "frames are Tool, Tracker" in msg and "--reference NAME" in msg


def test_the_picked_frame_places_the_frames(shared, tmp_path):
    path = shared(*PLUS, "Prostate10_video.igs.mhd")
    assert coordinate_frames(path) == ["Tool", "Tracker"]
    case, rep = import_recording(path, progress=False, reference="Tracker")
    assert rep.frames_imported == 9 and "ToolToTracker" in rep.chain
    assert case.provenance["reference"] == "Tracker"
    with pytest.raises(CaseError, match="no transform reaches 'Stepper'.*Tool, Tracker"):
        import_recording(path, progress=False, reference="Stepper")


def test_frames_of_a_tracked_recording(shared):
    path = shared(*PLUS, "BoneUltrasound_L14.igs.mha")
    assert coordinate_frames(path) == ["Probe", "Reference", "Stylus", "Tracker"]


def test_the_import_command_takes_the_reference(shared, tmp_path, capsys):
    path = str(shared(*PLUS, "Prostate10_video.igs.mhd"))
    assert main(["import", path, "--quiet", "--out", str(tmp_path / "a")]) == 1
    assert "--reference NAME" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    args = ["import", path, "--quiet", "--reference", "Tracker", "--out", str(tmp_path / "a")]
    assert main(args) == 0
    assert load_case(tmp_path / "a").frames.count == 9


def test_b_mode_recordings_import(tmp_path):
    px = _grey()
    path = write_sequence(tmp_path / "b.mha", px, extra=["UltrasoundImageType = BRIGHTNESS"])
    case, _ = import_recording(path, progress=False, reference="Tracker")
    np.testing.assert_array_equal(case.frames.pixels, px[:, :, ::-1])  # MF -> marker-left


def test_grey_stored_as_rgb_imports_as_its_grey(tmp_path):
    px = _grey()
    rgb = np.stack([px] * 3, axis=-1)
    path = write_sequence(tmp_path / "g.mha", rgb, extra=["UltrasoundImageType = RGB_COLOR"])
    case, _ = import_recording(path, progress=False, reference="Tracker")
    np.testing.assert_array_equal(case.frames.pixels, px[:, :, ::-1])


@pytest.mark.parametrize("kind", ["RF_REAL", "RF_IQ_LINE", "RF_I_LINE_Q_LINE"])
def test_rf_data_is_refused(tmp_path, kind):
    path = write_sequence(tmp_path / "rf.mha", _grey(), extra=[f"UltrasoundImageType = {kind}"])
    with pytest.raises(CaseError, match=f"rf.mha: UltrasoundImageType: {kind}: RF data"):
        import_recording(path, progress=False, reference="Tracker")


def test_an_unknown_image_type_is_refused(tmp_path):
    path = write_sequence(tmp_path / "u.mha", _grey(), extra=["UltrasoundImageType = DOPPLER"])
    with pytest.raises(CaseError, match="'DOPPLER' is not a B-mode image type"):
        import_recording(path, progress=False, reference="Tracker")


@pytest.mark.parametrize(
    ("etype", "dtype"),
    [("MET_USHORT", np.uint16), ("MET_SHORT", np.int16), ("MET_FLOAT", np.float32)],
)
def test_wider_than_8_bits_is_refused(tmp_path, etype, dtype):
    path = write_sequence(tmp_path / "w.mha", _grey(dtype=dtype), element_type=etype)
    with pytest.raises(CaseError, match=f"w.mha: ElementType: {etype} .*not an 8-bit image"):
        import_recording(path, progress=False, reference="Tracker")


def test_scope_lines_are_refused(tmp_path):
    path = write_sequence(tmp_path / "s.mha", _grey(n=4, h=1, w=512))
    with pytest.raises(CaseError, match="512x1 px are lines of samples .*not B-mode"):
        import_recording(path, progress=False, reference="Tracker")


def test_colour_images_are_refused(tmp_path):
    px = np.random.default_rng(5).integers(0, 255, (2, 24, 32, 3)).astype(np.uint8)
    path = write_sequence(tmp_path / "c.mha", px, extra=["UltrasoundImageType = RGB_COLOR"])
    with pytest.raises(CaseError, match="ElementNumberOfChannels: 3 components that differ"):
        import_recording(path, progress=False, reference="Tracker")


def test_a_16_bit_nrrd_sequence_is_refused(tmp_path):
    import nrrd

    data = _grey(dtype=np.uint16).transpose(2, 1, 0)  # Fortran order: sizes W H N
    header = {
        "kinds": ["domain", "domain", "list"],
        "ultrasound image type": "BRIGHTNESS",
        "Seq_Frame0000_ProbeToTrackerTransform": IDENTITY,
    }
    nrrd.write(str(tmp_path / "w.seq.nrrd"), data, header)
    with pytest.raises(CaseError, match="w.seq.nrrd: ElementType: uint16 .*not an 8-bit"):
        import_recording(tmp_path / "w.seq.nrrd", progress=False, reference="Tracker")


def test_the_import_command_refuses_rf_without_writing(tmp_path, capsys):
    path = write_sequence(tmp_path / "rf.mha", _grey(), extra=["UltrasoundImageType = RF_REAL"])
    args = ["import", str(path), "--quiet", "--reference", "Tracker", "--out", str(tmp_path / "o")]
    assert main(args) == 1
    assert "RF data (raw echo samples), not B-mode images" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
