"""The authoring studio's HTTP side (`husp author`; docs/authoring.md is the author's guide,
docs/architecture.md lists the routes). One case is edited at a time (one clinician at the
machine): the Studio holds its EditSession (husp/authoring/session.py) and the library
folder saves go to. Heavy work (import, load, save, export) runs in a worker thread, one
request at a time. Every answer that changes the case is the whole studio state
(shapes.author_state), so the page never drifts from the server.

Uploads (a recording to import, or a case file dropped on the page) are streamed to a
private temporary folder, at most MAX_UPLOAD_BYTES, and named by a token the page passes
back to /api/author/import.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import shutil
import tempfile
import uuid
from pathlib import Path

import numpy as np
from aiohttp import web

from husp.authoring.session import EditError, EditSession
from husp.authoring.store import save_into_library
from husp.cases.errors import CaseError
from husp.cases.format import load_case
from husp.cases.geometry import ProbePose
from husp.cases.importers import SEQUENCE_SUFFIXES, import_recording
from husp.cases.share import export_case, import_case
from husp.server import shapes
from husp.server.library import ARCHIVE_SUFFIXES
from husp.server.middleware import json_response
from husp.server.page import HUB

log = logging.getLogger("husp.server.author")

MAX_UPLOAD_BYTES = 2 * 1024**3
MAX_OP_BYTES = 16 * 1024 * 1024  # an operation (a long teaching text, many polygon points)
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _.()+-]{0,200}$")


class Studio:
    """What `husp author` adds to the server: the library folder and the case being edited."""

    def __init__(self, library: Path) -> None:
        self.library = Path(library)
        self.session: EditSession | None = None
        self.lock = asyncio.Lock()
        self.uploads = Path(tempfile.mkdtemp(prefix="husp-uploads-"))
        self.upload_names: dict[str, Path] = {}
        self.saved: Path | None = None

    def close(self) -> None:
        shutil.rmtree(self.uploads, ignore_errors=True)


STUDIO = web.AppKey("studio", Studio)


def _studio(request: web.Request) -> Studio:
    studio = request.app.get(STUDIO)
    if studio is None:
        raise web.HTTPNotFound(text="authoring is off: start the server with `husp author`")
    return studio


def _bad(text: str, status: int = 400) -> web.Response:
    return json_response(shapes.http_error(text), status=status)


async def _json(request: web.Request) -> dict:
    body = await request.content.read(MAX_OP_BYTES + 1)
    if len(body) > MAX_OP_BYTES:
        raise web.HTTPRequestEntityTooLarge(max_size=MAX_OP_BYTES, actual_size=len(body))
    try:
        obj = json.loads(body or b"{}")
    except (ValueError, UnicodeDecodeError):
        raise web.HTTPBadRequest(text="the body must be a JSON object") from None
    if not isinstance(obj, dict):
        raise web.HTTPBadRequest(text="the body must be a JSON object")
    return obj


def _state(request: web.Request, studio: Studio) -> web.Response:
    return json_response(shapes.author_state(studio.session, studio.library, studio.saved))


async def _run(fn, *args):
    return await asyncio.get_running_loop().run_in_executor(None, fn, *args)


async def author_state(request: web.Request) -> web.Response:
    return _state(request, _studio(request))


async def author_open(request: web.Request) -> web.Response:
    """Open a case of the library for editing."""
    studio = _studio(request)
    case_id = (await _json(request)).get("id")
    if not isinstance(case_id, str):
        return _bad("open: 'id' must be a case id")
    hub = request.app[HUB]
    path = hub.library.path_of(case_id) or _library_path(studio, case_id)
    if path is None:
        return _bad(f"no case {case_id!r} in the library", 404)
    async with studio.lock:
        try:
            case = await _run(load_case, path)
        except CaseError as e:
            return _bad(f"case {case_id} cannot be opened: {e}", 422)
        studio.session = EditSession.of(case, source=path)
        studio.saved = path
    return _state(request, studio)


def _library_path(studio: Studio, case_id: str) -> Path | None:
    if not re.fullmatch(r"[a-z0-9][a-z0-9_.-]*", case_id):
        return None
    p = studio.library / case_id
    return p if (p / "case.json").is_file() else None


async def author_upload(request: web.Request) -> web.Response:
    """A file from the page (request body; ?name= its file name), kept for /import."""
    studio = _studio(request)
    name = request.query.get("name", "")
    if not _NAME_RE.fullmatch(name) or ".." in name:
        return _bad("upload: ?name= must be a plain file name")
    token = uuid.uuid4().hex
    folder = studio.uploads / token
    folder.mkdir()
    path = folder / name
    size = 0
    with open(path, "wb") as fh:
        async for chunk in request.content.iter_chunked(1 << 20):
            size += len(chunk)
            if size > MAX_UPLOAD_BYTES:
                fh.close()
                shutil.rmtree(folder, ignore_errors=True)
                return _bad("upload: the file is larger than 2 GiB", 413)
            fh.write(chunk)
    studio.upload_names[token] = path
    lower = name.lower()
    kind = (
        "case"
        if lower.endswith(ARCHIVE_SUFFIXES)
        else "config"
        if lower.endswith(".xml")
        else "recording"
    )
    frames: list[str] = []
    if kind == "recording":
        frames = await _run(_coordinate_frames, path)
    return json_response(
        {"upload": token, "name": name, "kind": kind, "size": size, "frames": frames}
    )


def _coordinate_frames(path: Path) -> list[str]:
    """The coordinate frames a recording's transforms name (for the reference picker)."""
    from husp.cases.importers import coordinate_frames

    if not path.name.lower().endswith(SEQUENCE_SUFFIXES):
        return []  # a capture's table or a DICOM cine: its poses are already placed
    try:
        return list(coordinate_frames(path))
    except (CaseError, OSError, ValueError):
        return []  # the import itself will say what is wrong


def _import_recording(path: Path, reference: str | None, config: Path | None):
    case, _report = import_recording(
        path, config=config, progress=False, reference=reference or None
    )
    return case


def _import_case(path: Path, library: Path) -> tuple[Path, object]:
    """A shared case file into the library (husp.cases.share.import_case), opened."""
    folder = import_case(path, library)
    return folder, load_case(folder)


async def author_import(request: web.Request) -> web.Response:
    """Import an uploaded recording (PLUS sequence, capture, DICOM cine with poses) or open
    an uploaded case file, as a new case to edit."""
    studio = _studio(request)
    body = await _json(request)
    path = studio.upload_names.get(
        body.get("upload") if isinstance(body.get("upload"), str) else ""
    )
    if path is None:
        return _bad("import: no such upload (upload the file first)", 404)
    reference = body.get("reference")
    if reference is not None and not isinstance(reference, str):
        return _bad("import: 'reference' must be a frame name")
    config = None  # a PLUS device-set XML uploaded beside it: the probe's calibration
    if body.get("config") is not None:
        token = body["config"]
        config = studio.upload_names.get(token) if isinstance(token, str) else None
        if config is None:
            return _bad("import: no such configuration upload", 404)
    async with studio.lock:
        source = None
        try:
            if path.name.lower().endswith(ARCHIVE_SUFFIXES):
                source, case = await _run(_import_case, path, studio.library)
            else:
                case = await _run(_import_recording, path, reference, config)
                # the uploads' folder goes when the studio stops: the case names the files
                for key, given in (("source", path), ("config", config)):
                    if given is not None and case.provenance.get(key):
                        case.provenance[key] = given.name
        except CaseError as e:
            return _bad(f"{path.name} cannot be imported: {e}", 422)
        except (OSError, ValueError) as e:
            return _bad(f"{path.name} cannot be imported: {e}", 422)
        studio.session = EditSession.of(case, source=source)
        studio.saved = source
    if source is not None:
        await _run(request.app[HUB].library.scan)
    return _state(request, studio)


def _session(studio: Studio) -> EditSession:
    if studio.session is None:
        raise web.HTTPConflict(text="no case is open: open or import one first")
    return studio.session


async def author_op(request: web.Request) -> web.Response:
    """Apply one edit (husp.authoring.session.OPS). `from: "probe"` takes the live pose."""
    studio = _studio(request)
    op = await _json(request)
    async with studio.lock:
        session = _session(studio)
        if op.get("from") == "probe":
            p = request.app[HUB].slot.pose
            op = {
                **op,
                "pose": {
                    k: getattr(p, k) for k in ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg")
                },
            }
        try:
            await _run(session.apply, op)
        except EditError as e:
            return _bad(str(e))
    return _state(request, studio)


async def author_undo(request: web.Request) -> web.Response:
    studio = _studio(request)
    async with studio.lock:
        _session(studio).undo()
    return _state(request, studio)


async def author_redo(request: web.Request) -> web.Response:
    studio = _studio(request)
    async with studio.lock:
        _session(studio).redo()
    return _state(request, studio)


def _save(studio: Studio) -> Path:
    session = studio.session
    case = session.build()
    path = save_into_library(case, studio.library)
    session.version += 1
    session.source = path
    session.saved_doc = json.loads(json.dumps(session.doc))
    return path


async def author_save(request: web.Request) -> web.Response:
    """Save into the library: atomic, the version replaced kept (husp.authoring.store)."""
    studio = _studio(request)
    async with studio.lock:
        _session(studio)
        try:
            studio.saved = await _run(_save, studio)
        except CaseError as e:
            return _bad(f"not saved: {e}", 422)
        except OSError as e:
            return _bad(f"not saved: {e.strerror or e}", 500)
    await asyncio.get_running_loop().run_in_executor(None, request.app[HUB].library.scan)
    return _state(request, studio)


def _export(case_dir: Path, out: Path) -> Path:
    return Path(export_case(case_dir, out))


async def author_export(request: web.Request) -> web.StreamResponse:
    """The saved case as one file to share (a download)."""
    studio = _studio(request)
    async with studio.lock:
        if studio.saved is None:
            return _bad("export: save the case first", 409)
        out = studio.uploads / f"export-{uuid.uuid4().hex}" / f"{studio.saved.name}.zip"
        out.parent.mkdir()
        try:
            out = await _run(_export, studio.saved, out)
        except CaseError as e:
            return _bad(f"export: {e}", 422)
    return web.FileResponse(
        out, headers={"Content-Disposition": f'attachment; filename="{out.name}"'}
    )


async def author_frame(request: web.Request) -> web.Response:
    """Frame n's pixels, raw uint8 grey (width x height as in the state), row 0 at the skin."""
    studio = _studio(request)
    session = _session(studio)
    frames = session.base.frames
    try:
        n = int(request.match_info["n"])
    except ValueError:
        raise web.HTTPNotFound() from None
    if frames is None or not 0 <= n < frames.count:
        raise web.HTTPNotFound(text=f"no frame {n}")
    data = np.ascontiguousarray(frames.pixels[n], dtype=np.uint8).tobytes()
    size = {"X-Width": str(frames.width), "X-Height": str(frames.height)}
    return web.Response(body=data, content_type="application/octet-stream", headers=size)


async def author_reslice(request: web.Request) -> web.Response:
    """The case's volume resliced at the live probe pose: raw uint8 grey, X-Width x X-Height,
    row 0 at the skin. 409 for a case without a volume."""
    studio = _studio(request)
    session = _session(studio)
    p = request.app[HUB].slot.pose
    pose = ProbePose(p.x_mm, p.y_mm, p.roll_deg, p.pitch_deg, p.yaw_deg)
    try:
        px = await _run(session.reslice, pose)
    except EditError as e:
        return _bad(str(e), 409)
    h, w = px.shape
    size = {"X-Width": str(w), "X-Height": str(h)}
    body = np.ascontiguousarray(px, dtype=np.uint8).tobytes()
    return web.Response(body=body, content_type="application/octet-stream", headers=size)


async def author_contours(request: web.Request) -> web.Response:
    """Every structure's polylines on frame n (keyframe or interpolated)."""
    studio = _studio(request)
    session = _session(studio)
    try:
        n = int(request.match_info["n"])
    except ValueError:
        raise web.HTTPNotFound() from None
    return json_response({"frame": n, "contours": session.contours_on(n)})
