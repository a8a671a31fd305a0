"""The case format (docs/case-format.md is the contract): load, validate, save.

A case is a directory (or a .zip / .tar / .tar.gz of one) holding ``case.json`` and the
files it names. ``load_case`` validates every field and every file before it returns, so a
case is either loaded whole or not at all (CaseError naming file and field).

model.py the dataclasses; fields.py typed JSON access; data.py the .npz and polygon files;
load.py the reader; save.py the writer; archives.py pack_case. Untrusted file access is
husp.cases.files, volumes husp.cases.volume.
"""

from husp.cases.errors import CaseError
from husp.cases.format.archives import pack_case
from husp.cases.format.load import MANIFEST, load_case, load_manifest
from husp.cases.format.model import (
    AXIS_WORDS,
    FORMAT_VERSION,
    MAX_LABEL,
    SIDES,
    STRUCTURE_KINDS,
    Case,
    Fibres,
    Frames,
    PadMapping,
    ProbeGeometry,
    Structure,
    Target,
    Teaching,
)
from husp.cases.format.save import case_manifest, save_case

__all__ = [
    "AXIS_WORDS",
    "FORMAT_VERSION",
    "MANIFEST",
    "MAX_LABEL",
    "SIDES",
    "STRUCTURE_KINDS",
    "Case",
    "CaseError",
    "Fibres",
    "Frames",
    "PadMapping",
    "ProbeGeometry",
    "Structure",
    "Target",
    "Teaching",
    "case_manifest",
    "load_case",
    "load_manifest",
    "pack_case",
    "save_case",
]
