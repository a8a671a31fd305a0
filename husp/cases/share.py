"""Share a case as one file: `export_case` packs a case folder into a .zip (the archive the
library and `husp case check` read in place, docs/case-format.md §1, §9); `import_case`
unpacks such a file into a library folder as a case folder.

Both validate with the case loader first, so a file that is not a usable case is refused
with the loader's message and nothing is written. Neither overwrites silently: an
existing output file or a case of the same id in the library is an error unless the
caller asks to replace it. Writes are atomic: the export is written to a hidden temporary
file beside its destination and renamed over it; the import unpacks into a hidden
temporary folder of the library (the library skips names that start with "."), loads it
back, and only then renames it into place.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from husp.cases.errors import CaseError
from husp.cases.files import MANIFEST, MAX_FILE_BYTES, DirFiles, open_case_files
from husp.cases.format import load_case, pack_case
from husp.cases.format.atomic import publish
from husp.cases.format.load import load_manifest
from husp.cases.format.save import _umask

EXPORT_SUFFIX = ".zip"


def export_case(case_dir: str | Path, out_file: str | Path, overwrite: bool = False) -> Path:
    """Pack the case folder `case_dir` into the .zip `out_file` (validated first, written
    atomically). Returns the file's path."""
    case_dir, out_file = Path(case_dir), Path(out_file)
    if not case_dir.is_dir():
        raise CaseError(str(case_dir), None, "not a case folder (export packs a folder)")
    if out_file.suffix.lower() != EXPORT_SUFFIX:
        raise CaseError(str(out_file), None, f"the exported file must end in {EXPORT_SUFFIX}")
    if out_file.exists() and not overwrite:
        raise CaseError(str(out_file), None, "exists already (use --overwrite to replace it)")
    load_case(case_dir)  # a case that does not load is not shared
    out_file.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out_file.name}.", dir=out_file.parent)
    os.close(fd)
    try:
        pack_case(case_dir, tmp)
        load_case(tmp)  # the file as the receiver will read it
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, out_file)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out_file


def import_case(file: str | Path, library_dir: str | Path, overwrite: bool = False) -> Path:
    """Unpack the shared case `file` (.zip or .tar archive of a case) into
    `library_dir`/<case id>/. Validated with the loader before and after unpacking; an
    existing case folder of that id is an error unless `overwrite`. Returns the folder."""
    file, library_dir = Path(file), Path(library_dir)
    if file.is_dir():
        raise CaseError(str(file), None, "not a case file (import takes a .zip or .tar)")
    case = load_case(file)
    if library_dir.exists() and not library_dir.is_dir():
        raise CaseError(str(library_dir), None, "the library is not a folder")
    dest = library_dir / case.id
    if (dest.exists() or dest.is_symlink()) and not overwrite:
        raise CaseError(
            str(dest),
            None,
            f"a case {case.id!r} is in the library already (remove it, or use --overwrite)",
        )
    same = _same_id(library_dir, case.id, dest)
    if same is not None:
        raise CaseError(
            str(file), "id", f"{case.id!r} is the id of {same.name} in the library already"
        )
    library_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{case.id}.", dir=library_dir))
    try:
        tmp.chmod(0o777 & ~_umask())
        _unpack(file, tmp)
        load_case(tmp)
        publish(tmp, dest)  # one swap over an older copy (husp/cases/format/atomic.py)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def _unpack(file: Path, into: Path) -> None:
    """Write the case's members (under the archive's case prefix) into `into`, read through
    the loader's own reader (husp/cases/files.py: names checked, sizes bounded)."""
    with open_case_files(file) as files:
        if isinstance(files, DirFiles):
            raise CaseError(str(file), None, "not a case file (import takes a .zip or .tar)")
        names = [n[len(files.prefix) :] for n in files.files if n.startswith(files.prefix)]
        if MANIFEST not in names:
            raise CaseError(str(file), None, f"no {MANIFEST} in the archive")
        for rel in sorted(names):
            data = files.read(rel, MAX_FILE_BYTES)
            path = into / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "xb") as out:
                out.write(data)


def _same_id(library_dir: Path, case_id: str, dest: Path) -> Path | None:
    """Another entry of the library (a folder or an archive, not `dest`) whose case has the
    id `case_id`: the library's ids are unique, so the import would hide one of them."""
    if not library_dir.is_dir():
        return None
    for entry in sorted(library_dir.iterdir()):
        if entry.name.startswith(".") or entry == dest:
            continue
        try:
            if load_manifest(entry).id == case_id:
                return entry
        except CaseError:
            continue
    return None
