"""Is a PLUS recording B-mode? Only B-mode frames make a case: grey levels a trainee reads
as an image. RF data (raw echo samples, PLUS's RF_REAL, RF_IQ_LINE, RF_I_LINE_Q_LINE),
scope data (one line of samples per frame), images of more than 8 bits and colour images
are refused with a message saying which, before anything is imported.

PLUS's conventions (PlusLib, igsioVideoFrame / vtkPlusSequenceIO): the header field
``UltrasoundImageType`` (NRRD: ``ultrasound image type``) is BRIGHTNESS for B-mode, RGB_COLOR
for a colour screen grab, RF_* for RF data, XX for undefined; a file without the field is
read as B-mode. Pixels are ``ElementType`` (MET_UCHAR = 8-bit) with
``ElementNumberOfChannels`` components (NRRD: ``type``, and a first axis whose kind is not a
domain: vector, RGB-color...).
"""

from __future__ import annotations

import numpy as np

from husp.cases.errors import CaseError
from husp.cases.importers.sequence_file import SequenceFile

BMODE_TYPES = ("BRIGHTNESS", "RGB_COLOR", "XX")
RF_TYPES = ("RF_REAL", "RF_IQ_LINE", "RF_I_LINE_Q_LINE")
MIN_IMAGE_PX = 8  # fewer rows or columns than this is a line of samples, not an image


def image_type(seq: SequenceFile) -> str | None:
    """The recording's UltrasoundImageType, upper case (None when the header has none)."""
    h = seq.header
    value = h.get("UltrasoundImageType") or h.get("ultrasound image type")
    return value.strip().upper() if value and value.strip() else None


def require_bmode(seq: SequenceFile) -> list[str]:
    """Raise CaseError unless `seq` holds 8-bit greyscale B-mode frames; returns warnings
    (an undefined image type read as B-mode)."""
    name = seq.path.name
    field = "UltrasoundImageType"
    kind = image_type(seq)
    warnings = []
    if kind in RF_TYPES:
        raise CaseError(
            name,
            field,
            f"{kind}: RF data (raw echo samples), not B-mode images; HUSP imports B-mode "
            "recordings (BRIGHTNESS) only: record the scanner's B-mode output instead",
        )
    if kind is not None and kind not in BMODE_TYPES:
        raise CaseError(
            name,
            field,
            f"{kind!r} is not a B-mode image type (BRIGHTNESS); HUSP imports B-mode "
            "recordings only",
        )
    if kind == "XX":
        warnings.append("UltrasoundImageType XX (undefined): read as B-mode")
    px = seq.pixels
    etype = seq.header.get("ElementType") or seq.header.get("type") or str(px.dtype)
    if px.dtype != np.uint8:
        raise CaseError(
            name,
            "ElementType",
            f"{etype} ({px.dtype}): not an 8-bit image; B-mode frames are 8-bit grey "
            "(MET_UCHAR); a wider type holds RF or scope samples",
        )
    h, w = px.shape[1], px.shape[2]
    if min(h, w) < MIN_IMAGE_PX:
        raise CaseError(
            name,
            "DimSize",
            f"frames of {w}x{h} px are lines of samples (scope or A-mode data), not B-mode images",
        )
    if px.ndim == 4:
        channels = px.shape[3]
        colour = px[..., : min(channels, 3)]
        if channels == 2 or np.any(colour != colour[..., :1]):
            raise CaseError(
                name,
                "ElementNumberOfChannels",
                f"{channels} components that differ: a colour (or multi-channel) image, not "
                "greyscale B-mode (Doppler colour or a screen grab?)",
            )
    return warnings
