"""Where a case's bytes come from: its folder or its archive, read under the trust rules of
docs/case-format.md §9.

Case files are shared across a class, so every one is untrusted input. Every byte a case
loads comes from a regular file inside the case: a path a case names is relative, without
`..`; inside a case folder no symbolic link is followed and nothing but a regular file is
opened (a FIFO or a device never is, so nothing can block); every read has a size limit
checked before reading, and an archive's members are checked (names, kinds, count,
uncompressed sizes) before any is read. Archives are read in place, never extracted.
"""

from __future__ import annotations

import bz2
import errno
import gzip
import io
import lzma
import os
import stat
import tarfile
import zipfile
import zlib
from pathlib import Path

from husp.cases.errors import CaseError

MANIFEST = "case.json"
GiB, MiB = 1 << 30, 1 << 20
MAX_FILE_BYTES = 2 * GiB  # one file of a case, and one array or volume decompressed from it
MAX_TEXT_BYTES = 16 * MiB  # case.json and each teaching text
MAX_JSON_BYTES = 256 * MiB  # polygons.json
MAX_ARCHIVE_BYTES = 4 * GiB  # all members of an archive, uncompressed
MAX_ARCHIVE_MEMBERS = 10_000
MAX_NPZ_MEMBERS = 64

#: what zipfile and the decompressors raise on a corrupt or unsupported archive
ARCHIVE_ERRORS = (
    zipfile.BadZipFile,
    tarfile.TarError,
    zlib.error,
    lzma.LZMAError,
    EOFError,
    OSError,
    NotImplementedError,  # an unknown compression method
    RuntimeError,  # zipfile: an encrypted member (refused before reading, kept as a guard)
    ValueError,  # zipfile: offsets that point before the start of the file (negative seek)
)


STEP = 1 << 20  # decompress and copy in pieces this large: the GIL is free between them


def inflate(dec, src, limit: int) -> bytes:
    """Decompress `src` with `dec` (a zlib decompressobj or a BZ2Decompressor): at most
    `limit` bytes, however much more the data would give (a bomb stops there). In pieces of
    1 MiB, so a case loading in a worker thread does not hold the event loop up."""
    src = memoryview(src)
    pieces, total, pos = [], 0, 0
    is_bz2 = isinstance(dec, bz2.BZ2Decompressor)
    while total < limit and not dec.eof:
        # zlib hands back the input it did not use; bz2 keeps it and says if it needs more
        data = b"" if is_bz2 else dec.unconsumed_tail
        if not data and (not is_bz2 or dec.needs_input):
            if pos >= len(src):
                break
            data = src[pos : pos + STEP]
            pos += len(data)
        out = dec.decompress(data, min(STEP, limit - total))
        pieces.append(out)
        total += len(out)
    return b"".join(pieces)


def read_chunked(f, size: int) -> bytes:
    """Up to size + 1 bytes of a (decompressing) file object, read in pieces (see STEP)."""
    pieces, total = [], 0
    while total <= size:
        piece = f.read(min(STEP, size + 1 - total))
        if not piece:
            break
        pieces.append(piece)
        total += len(piece)
    return b"".join(pieces)


def check_relpath(rel: str) -> str | None:
    """`rel` as a clean relative POSIX path ("a/b"), or None if it may leave the case
    (absolute, `..`, backslashes, NUL, empty)."""
    if not isinstance(rel, str) or not rel or "\x00" in rel or "\\" in rel:
        return None
    if rel.startswith("/"):
        return None
    parts = [p for p in rel.split("/") if p not in ("", ".")]
    if not parts or ".." in parts:
        return None
    return "/".join(parts)


def _too_big(rel: str, size: int, limit: int) -> CaseError:
    return CaseError(rel, None, f"{size} bytes, over the limit of {limit} bytes")


class CaseFiles:
    """The files of one case. `problem(rel)` says why `rel` cannot be read (None when it
    is a regular file of the case); `read(rel, limit)` returns its bytes."""

    name: str

    def problem(self, rel: str) -> str | None:
        raise NotImplementedError

    def read(self, rel: str, limit: int) -> bytes:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self) -> CaseFiles:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DirFiles(CaseFiles):
    """A case folder. Paths are walked one component at a time from the folder's own file
    descriptor with O_NOFOLLOW, so a symbolic link anywhere inside is refused, and a file is
    opened only after lstat says it is regular (O_NONBLOCK, then fstat again: no race)."""

    def __init__(self, root: Path) -> None:
        self.name = str(root)
        try:
            self.fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        except OSError as e:
            raise CaseError(str(root), None, f"cannot open the case folder: {e.strerror}") from e

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def _parent(self, rel: str) -> tuple[int, str]:
        """(fd of the folder holding rel's last component, that component); the caller
        closes the fd unless it is the root's."""
        parts = rel.split("/")
        fd = self.fd
        for comp in parts[:-1]:
            try:
                new = os.open(
                    comp, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=fd
                )
            except OSError as e:
                if fd != self.fd:
                    os.close(fd)
                if e.errno == errno.ENOENT:
                    raise FileNotFoundError(rel) from e
                raise _Refused(f"{comp!r} is a symbolic link or not a folder") from e
            if fd != self.fd:
                os.close(fd)
            fd = new
        return fd, parts[-1]

    def _lstat(self, rel: str) -> tuple[int, str, os.stat_result]:
        fd, last = self._parent(rel)
        try:
            st = os.stat(last, dir_fd=fd, follow_symlinks=False)
        except OSError:
            if fd != self.fd:
                os.close(fd)
            raise
        if stat.S_ISLNK(st.st_mode):
            if fd != self.fd:
                os.close(fd)
            raise _Refused("is a symbolic link (not followed)")
        if not stat.S_ISREG(st.st_mode):
            if fd != self.fd:
                os.close(fd)
            raise _Refused("is not a regular file")
        return fd, last, st

    def problem(self, rel: str) -> str | None:
        try:
            fd, _, _ = self._lstat(rel)
        except FileNotFoundError:
            return "not found in the case"
        except _Refused as e:
            return str(e)
        except OSError as e:
            return f"cannot be read: {e.strerror or e}"
        if fd != self.fd:
            os.close(fd)
        return None

    def read(self, rel: str, limit: int) -> bytes:
        try:
            pfd, last, st = self._lstat(rel)
        except FileNotFoundError:
            raise CaseError(rel, None, "not found in the case") from None
        except _Refused as e:
            raise CaseError(rel, None, str(e)) from None
        except OSError as e:
            raise CaseError(rel, None, f"cannot be read: {e.strerror or e}") from None
        try:
            if st.st_size > limit:
                raise _too_big(rel, st.st_size, limit)
            flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
            fd = os.open(last, flags, dir_fd=pfd)
        except OSError as e:
            raise CaseError(rel, None, f"cannot be read: {e.strerror or e}") from None
        finally:
            if pfd != self.fd:
                os.close(pfd)
        with os.fdopen(fd, "rb", buffering=0) as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise CaseError(rel, None, "is not a regular file")
            if st.st_size > limit:
                raise _too_big(rel, st.st_size, limit)
            try:
                data = f.read(st.st_size + 1)
            except OSError as e:
                raise CaseError(rel, None, f"cannot be read: {e.strerror or e}") from None
        if len(data) > st.st_size:
            raise CaseError(rel, None, "changed while it was read")
        return data


class _Refused(Exception):
    pass


class _Members(CaseFiles):
    """An archive's regular members by clean name, under the prefix of its case folder."""

    def _index(self, entries: list[tuple[str, bool, int]]) -> None:
        """entries: (name, is_dir, uncompressed size) of every member, already checked for
        kind. Checks names and sizes and finds where case.json is."""
        files: dict[str, int] = {}
        dirs: set[str] = set()
        total = 0
        for raw, is_dir, size in entries:
            clean = check_relpath(raw.rstrip("/") if is_dir else raw)
            if clean is None:
                raise CaseError(self.name, raw, "unsafe path in archive")
            if is_dir:
                dirs.add(clean)
                continue
            if clean in files or clean in dirs:
                raise CaseError(self.name, raw, "appears twice in the archive")
            total += size
            if total > MAX_ARCHIVE_BYTES:
                raise CaseError(
                    self.name, None, f"more than {MAX_ARCHIVE_BYTES} bytes uncompressed"
                )
            files[clean] = size
        self.files = files
        if MANIFEST in files:
            self.prefix = ""
            return
        # the one top-level folder (files beside it are ignored, as is a Mac's __MACOSX)
        tops = {n.split("/")[0] for n in (*files, *dirs) if "/" in n or n in dirs}
        tops -= {"__MACOSX"}
        if len(tops) == 1:
            top = tops.pop()
            if f"{top}/{MANIFEST}" in files:
                self.prefix = top + "/"
                return
        raise CaseError(
            self.name, None, f"no {MANIFEST} at the top of the archive or its single folder"
        )

    def problem(self, rel: str) -> str | None:
        return None if self.prefix + rel in self.files else "not found in the case"

    def read(self, rel: str, limit: int) -> bytes:
        full = self.prefix + rel
        size = self.files.get(full)
        if size is None:
            raise CaseError(rel, None, "not found in the case")
        if size > limit:
            raise _too_big(rel, size, limit)
        try:
            data = self._read(full, size)
        except ARCHIVE_ERRORS as e:
            raise CaseError(self.name, rel, f"corrupt archive member: {e}") from None
        if len(data) != size:
            raise CaseError(self.name, rel, "corrupt archive member: truncated")
        return data

    def _read(self, name: str, size: int) -> bytes:
        raise NotImplementedError


class ZipFiles(_Members):
    def __init__(self, fobj, name: str) -> None:
        self.name = name
        self.fobj = fobj
        try:
            self.zip = zipfile.ZipFile(fobj)
            infos = self.zip.infolist()
        except ARCHIVE_ERRORS as e:
            raise CaseError(name, None, f"corrupt archive: {e}") from None
        if len(infos) > MAX_ARCHIVE_MEMBERS:
            raise CaseError(name, None, f"more than {MAX_ARCHIVE_MEMBERS} members")
        entries = []
        self.infos: dict[str, zipfile.ZipInfo] = {}
        for info in infos:
            mode = info.external_attr >> 16
            kind = stat.S_IFMT(mode)
            is_dir = info.is_dir()
            if kind not in (0, stat.S_IFREG, stat.S_IFDIR) and info.create_system == 3:
                raise CaseError(name, info.filename, "archives may hold only files and folders")
            if info.flag_bits & 0x1:
                raise CaseError(name, info.filename, "encrypted members are not supported")
            entries.append((info.filename, is_dir, info.file_size))
            if not is_dir:
                clean = check_relpath(info.filename)
                if clean is not None:
                    self.infos[clean] = info
        self._index(entries)

    def _read(self, name: str, size: int) -> bytes:
        # zipfile stops at the declared size and checks the CRC: the size bounds the output
        with self.zip.open(self.infos[name]) as f:
            return read_chunked(f, size)

    def close(self) -> None:
        self.zip.close()
        self.fobj.close()


class _Bounded(io.RawIOBase):
    """A read-only view of a (decompressing) file that refuses to go past `limit` bytes, so
    a tar bomb cannot make tarfile decompress without end (pax headers are read whole)."""

    def __init__(self, f, limit: int) -> None:
        self.f, self.limit = f, limit

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self.f.tell()

    def seek(self, pos: int, whence: int = 0) -> int:
        if whence == 0 and pos > self.limit or whence == 1 and self.f.tell() + pos > self.limit:
            raise OSError("archive larger than the limit uncompressed")
        if whence == 2:
            raise OSError("seek from the end")
        return self.f.seek(pos, whence)

    def read(self, n: int = -1) -> bytes:
        left = self.limit - self.f.tell()
        if n is None or n < 0 or n > left:
            if left <= 0:
                raise OSError("archive larger than the limit uncompressed")
            n = left
        return self.f.read(n)

    def readinto(self, b) -> int:
        data = self.read(len(b))
        b[: len(data)] = data
        return len(data)


class TarFiles(_Members):
    def __init__(self, fobj, name: str) -> None:
        self.name = name
        self.fobj = fobj
        head = fobj.read(6)
        fobj.seek(0)
        if head.startswith(b"\x1f\x8b"):
            inner = gzip.GzipFile(fileobj=fobj, mode="rb")
        elif head.startswith(b"BZh"):
            inner = bz2.BZ2File(fobj)
        elif head.startswith(b"\xfd7zXZ\x00"):
            inner = lzma.LZMAFile(fobj)
        else:
            inner = fobj
        # a little slack over the members' sizes for the headers
        self.raw = _Bounded(inner, MAX_ARCHIVE_BYTES + 64 * MiB)
        entries = []
        self.infos: dict[str, tarfile.TarInfo] = {}
        try:
            self.tar = tarfile.open(fileobj=self.raw, mode="r:")
            count, total = 0, 0
            while True:
                m = self.tar.next()  # the previous member's data is skipped only now
                if m is None:
                    break
                count += 1
                if count > MAX_ARCHIVE_MEMBERS:
                    raise CaseError(name, None, f"more than {MAX_ARCHIVE_MEMBERS} members")
                if not (m.isdir() or (m.isreg() and not m.issparse())):
                    raise CaseError(name, m.name, "archives may hold only files and folders")
                total += m.size
                if total > MAX_ARCHIVE_BYTES:
                    raise CaseError(name, None, f"more than {MAX_ARCHIVE_BYTES} bytes uncompressed")
                entries.append((m.name, m.isdir(), m.size))
                clean = check_relpath(m.name)
                if m.isreg() and clean is not None:
                    self.infos[clean] = m
        except ARCHIVE_ERRORS as e:
            raise CaseError(name, None, f"corrupt archive: {e}") from None
        self._index(entries)

    def _read(self, name: str, size: int) -> bytes:
        f = self.tar.extractfile(self.infos[name])
        return read_chunked(f, size) if f is not None else b""

    def close(self) -> None:
        self.fobj.close()


def open_case_files(path: Path) -> CaseFiles:
    """The files of the case at `path`: a folder, or a .zip / .tar(.gz, .bz2, .xz) archive
    (recognised by its content). `path` itself may be a symbolic link (the user or the
    library named it); nothing inside the case may."""
    shown = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise CaseError(shown, None, "no such case directory or archive") from None
    except OSError as e:
        raise CaseError(shown, None, f"cannot open: {e.strerror or e}") from None
    if stat.S_ISDIR(st.st_mode):
        return DirFiles(Path(path))
    if not stat.S_ISREG(st.st_mode):
        raise CaseError(shown, None, "not a case directory, .zip or .tar archive")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as e:
        raise CaseError(shown, None, f"cannot open: {e.strerror or e}") from None
    fobj = os.fdopen(fd, "rb")
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise CaseError(shown, None, "not a case directory, .zip or .tar archive")
        name = Path(path).name
        if zipfile.is_zipfile(fobj):
            fobj.seek(0)
            return ZipFiles(fobj, name)
        fobj.seek(0)
        try:
            return TarFiles(fobj, name)
        except CaseError as e:
            if "corrupt archive" in e.message and not _looks_like_tar(fobj):
                fobj.seek(0)
                if fobj.read(4) == b"PK\x03\x04":
                    raise CaseError(name, None, "corrupt archive: a truncated .zip") from None
                raise CaseError(name, None, "not a case directory, .zip or .tar archive") from None
            raise
    except BaseException:
        fobj.close()
        raise


def _looks_like_tar(fobj) -> bool:
    fobj.seek(0)
    head = fobj.read(512)
    return (
        head[:2] == b"\x1f\x8b"
        or head[:3] == b"BZh"
        or head[:6] == b"\xfd7zXZ\x00"
        or (len(head) == 512 and head[257:262] == b"ustar")
    )
