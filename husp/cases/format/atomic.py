"""Publishing a folder in one step: swap it with the one it replaces (Linux renameat2 with
RENAME_EXCHANGE), so that at every instant the path holds the whole old folder or the whole
new one, whatever kills the process; and flushing a folder to disk before it is published."""

from __future__ import annotations

import ctypes
import errno
import os
import shutil
from pathlib import Path

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _libc_renameat2():
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


_renameat2 = _libc_renameat2()


def exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux renameat2 RENAME_EXCHANGE). False where the system
    or the file system cannot (then the caller falls back to two renames)."""
    if _renameat2 is None:
        return False
    rc = _renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a))


def fsync_tree(root: Path) -> None:
    """Every file and folder under root flushed to disk, the folders after their files."""
    for top, _dirs, files in os.walk(root, topdown=False):
        for name in files:
            fd = os.open(os.path.join(top, name), os.O_RDONLY | os.O_NOFOLLOW)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        fsync_dir(Path(top))


def fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def publish(new: Path, dest: Path) -> None:
    """Moves the finished folder `new` to `dest`, replacing what is there in one swap where
    the system can (then `dest` always holds the whole old folder or the whole new one), else
    by stepping the old one aside first. The old folder is removed."""
    if not (dest.exists() or dest.is_symlink()):
        os.rename(new, dest)
    elif exchange(new, dest):
        shutil.rmtree(new, ignore_errors=True)  # `new` holds the old folder now
    else:
        aside = new.with_name(new.name + ".old")
        os.rename(dest, aside)
        os.rename(new, dest)
        shutil.rmtree(aside, ignore_errors=True)
