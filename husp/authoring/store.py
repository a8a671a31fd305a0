"""Saving an authored case into a library folder: atomic and versioned.

The new version is written beside the library's cases under a hidden name by save_case
(which writes into a temporary folder and loads it back before renaming), flushed to disk
(every file and folder fsync'ed), and then swapped with the published folder in one
rename(2) with RENAME_EXCHANGE: at every instant LIBRARY/ID is either the whole old case
or the whole new one, whatever kills the process. The old version then moves to
LIBRARY/.versions/ID/vN (hidden: the library lists no dot names). Leftovers of a save that
was killed are tidied by the next save of that case (an old version found swapped out but
not yet moved is kept among the versions).
"""

from __future__ import annotations

import json
import shutil
import time
import uuid
from pathlib import Path

from husp.cases.files import MANIFEST
from husp.cases.format import Case, save_case
from husp.cases.format.atomic import exchange, fsync_dir, fsync_tree

VERSIONS = ".versions"
UNPUBLISHED = ".unpublished"


def _version_of(case_dir: Path) -> int:
    try:
        m = json.loads((case_dir / MANIFEST).read_text(encoding="utf-8"))
        return int(((m.get("provenance") or {}).get("authoring") or {}).get("version") or 0)
    except (OSError, ValueError, TypeError, AttributeError):
        return 0


def _keep_version(old: Path, library: Path, case_id: str) -> Path:
    """Move a replaced version into .versions/ID/vN (N its own version number)."""
    folder = library / VERSIONS / case_id
    folder.mkdir(parents=True, exist_ok=True)
    n = _version_of(old)
    dest = folder / f"v{n}"
    while dest.exists():
        dest = folder / f"v{n}-{uuid.uuid4().hex[:6]}"
    old.rename(dest)
    fsync_dir(folder)
    return dest


def _tidy(library: Path, case_id: str) -> None:
    """A killed save's leftovers: its half-written temporary folders go; a swapped-out old
    version (a complete case.json) is kept among the versions."""
    for p in library.glob(f".*{case_id}.staged-*"):
        if p.is_dir() and (p / MANIFEST).is_file() and p.name.startswith(f".{case_id}.staged-"):
            if not (p / UNPUBLISHED).exists():  # the old version after the swap
                _keep_version(p, library, case_id)
                continue
        shutil.rmtree(p, ignore_errors=True)


def save_into_library(case: Case, library: Path) -> Path:
    """Publish `case` as LIBRARY/ID atomically; the version it replaces is kept in
    LIBRARY/.versions/ID/. Returns the published folder."""
    library = Path(library)
    library.mkdir(parents=True, exist_ok=True)
    target = library / case.id
    # the published folder is published, whatever a killed save left in it
    (target / UNPUBLISHED).unlink(missing_ok=True)
    _tidy(library, case.id)
    staged = library / f".{case.id}.staged-{time.time_ns()}"
    save_case(case, staged)
    # marks the new version as never published: a leftover with it is an unfinished save
    (staged / UNPUBLISHED).touch()
    fsync_tree(staged)
    fsync_dir(library)
    if not target.exists():
        staged.rename(target)
    elif exchange(staged, target):
        fsync_dir(library)
        _keep_version(staged, library, case.id)
    else:  # no atomic swap here: the old version steps aside first
        _keep_version(target, library, case.id)
        staged.rename(target)
    (target / UNPUBLISHED).unlink(missing_ok=True)
    fsync_dir(library)
    return target
