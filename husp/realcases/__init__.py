"""The bundled real cases: case folders made from real recordings, shipped in this package
(each a folder beside this file with its case.json; how one is made: its maker module,
e.g. husp/realcases/bone_l14.py; what it is derived from and its licence: NOTICE).

`husp cases build` (husp.phantom.build.build_all, which `make demo` runs) installs them into
the case library beside the procedural cases: each is validated with the case loader,
copied into a hidden temporary folder of the library, loaded back and renamed into place.
The library's index.json keeps the content hash of each installed one, so a folder whose
shipped files have not changed is left as it is (an author's edits to it survive until
the shipped case changes, as with the procedural cases).
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from pathlib import Path

from husp.cases.files import MANIFEST
from husp.cases.format import load_case
from husp.cases.format.atomic import publish
from husp.cases.format.save import _umask

HERE = Path(__file__).resolve().parent


def shipped_cases() -> list[Path]:
    """The shipped real case folders, by name."""
    return sorted(p for p in HERE.iterdir() if (p / MANIFEST).is_file())


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def content_hash(folder: Path) -> str:
    """sha256 over the folder's files (relative names and bytes)."""
    h = hashlib.sha256()
    for p in _files(folder):
        h.update(p.relative_to(folder).as_posix().encode() + b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def install_real_cases(out_dir: str | Path, installed: dict[str, str], force: bool = False) -> dict:
    """Install every shipped real case into `out_dir`/<folder name>. `installed`: id -> hash
    of what the library holds (index.json's "real_cases"); a case whose hash matches and
    whose folder is there is skipped. Returns {"installed": [...], "cached": [...],
    "hashes": {id: hash}}."""
    out_dir = Path(out_dir)
    done, cached, hashes = [], [], {}
    for src in shipped_cases():
        name, digest = src.name, content_hash(src)
        hashes[name] = digest
        dest = out_dir / name
        if not force and installed.get(name) == digest and (dest / MANIFEST).is_file():
            cached.append(name)
            continue
        _install(src, dest)
        done.append(name)
    return {"installed": done, "cached": cached, "hashes": hashes}


def _install(src: Path, dest: Path) -> None:
    load_case(src)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        tmp.chmod(0o777 & ~_umask())
        for p in _files(src):
            target = tmp / p.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(p, target)
        load_case(tmp)
        publish(tmp, dest)  # one swap over an older copy (husp/cases/format/atomic.py)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
