"""pack_case: a case directory as one .zip (read back in place by husp.cases.files)."""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path

from husp.cases.format.load import load_case


def pack_case(case_dir: str | Path, archive: str | Path) -> Path:
    """Pack a case directory into one .zip (load_case reads it back)."""
    case_dir, archive = Path(case_dir), Path(archive)
    load_case(case_dir)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for top, dirs, names in os.walk(case_dir):  # symbolic links are not packed
            dirs[:] = sorted(d for d in dirs if not os.path.islink(os.path.join(top, d)))
            for n in sorted(names):
                p = Path(top, n)
                if not p.is_symlink() and p.is_file():
                    z.write(p, p.relative_to(case_dir).as_posix())
    archive.write_bytes(buf.getvalue())
    return archive
