"""Every JSON shape the server sends, built from the domain objects (docs/architecture.md,
"Server API"): the WebSocket messages, the frames' JSON header and the HTTP answers.

One spelling per field, the domain's: a contour (husp.cases.contours.Contour) is sent as
{name, kind, colour, polylines} (its `structure` is the structure's `name`), structures and
anatomy meshes keep the case format's `colour` (docs/case-format.md), and a target check's
state is the engine's `at`, `close` or `far` (husp.cases.engine.TargetCheck; the page
colours the box green, yellow or red from it).
"""

import dataclasses

import numpy as np

from husp.rotations import wrap_deg
from husp.scanner.presets import preset_for, presets_json

PROTOCOL_VERSION = 1

#: the message types the server sends (`frame` is the JSON header of a binary frame)
SENT_TYPES = ("hello", "cases", "status", "pose", "frame", "pong", "case", "error", "exercise")


def message(kind: str, **fields) -> dict:
    """A message of one of SENT_TYPES (a new type must be added there, and to the doc)."""
    if kind not in SENT_TYPES:
        raise ValueError(f"message type {kind!r} is not in SENT_TYPES")
    return {"type": kind, **fields}


# --- the case library -------------------------------------------------------------------


def case_summary(case) -> dict:
    """A usable case in the listing (from its manifest or the loaded case)."""
    return {
        "id": case.id,
        "title": case.title,
        "body_region": case.body_region,
        "side": case.side,
        "description": case.description,
        "targets": len(case.targets),
    }


def case_list(listing: list[dict]) -> dict:
    """GET /api/cases: every case of the library, usable or not (CaseLibrary.summaries)."""
    return {"cases": listing}


def unusable_case(name: str, error: str) -> dict:
    """A case that cannot be loaded, in the listing: its file or folder name and why."""
    return {"id": name, "title": name, "targets": 0, "error": error}


def structure(s) -> dict:
    return {"name": s.name, "kind": s.kind, "colour": s.colour, "description": s.description}


def case_description(live) -> dict:
    """GET /api/cases/{id}: the summary, pad, probe, structures, targets, teaching."""
    c = live.case
    return {
        **case_summary(c),
        "pad": {
            "x_range_mm": list(c.pad.x_range_mm),
            "y_range_mm": list(c.pad.y_range_mm),
            "pad_to_recording": np.asarray(c.pad.pad_to_recording).round(6).tolist(),
            "axis_words": c.pad.axis_words,  # None: the page's generic words
        },
        "probe": {
            "width_mm": c.probe.width_mm,
            "depth_mm": c.probe.depth_mm,
            "mm_per_px": c.probe.mm_per_px,
        },
        "image_source": live.engine.source,
        # the scanner's presets and the one this case opens with (husp/scanner/presets.py)
        "console": {"preset": preset_for(c.body_region).id, "presets": presets_json()},
        "structures": [structure(s) for s in c.structures],
        "targets": [{**t.as_dict(), "plane": live.plane(t.pose)} for t in c.targets],
        "teaching": {
            "anatomy": c.teaching.anatomy,
            "reading": c.teaching.reading,
            "mistakes": c.teaching.mistakes,
        },
    }


def anatomy_index(structures, meshes: dict) -> dict:
    """GET /api/cases/{id}/anatomy: the structures that have a surface mesh."""
    return {
        "frame": "pad",
        "units": "mm",
        "meshes": [
            {"name": s.name, "kind": s.kind, "colour": s.colour, "url": f"anatomy/{i}.bin"}
            for i, s in enumerate(structures)
            if s.name in meshes
        ],
    }


# --- frames -----------------------------------------------------------------------------


def pose(p) -> dict:
    """A live pose (husp.server.pose.Pose): the five numbers, seq, t_src_ns, source."""
    return dataclasses.asdict(p)


def contour(c) -> dict:
    return {
        "name": c.structure,
        "kind": c.kind,
        "colour": c.colour,
        "polylines": [np.asarray(p).round(1).tolist() for p in c.polylines],
    }


def contour_arrays(c) -> dict:
    """contour() with its polylines kept as (K, 2) float arrays: a frame's outlines, whose
    points encode_frame sends after the pixels (a list of lists would cost 1 µs a point)."""
    return {
        "name": c.structure,
        "kind": c.kind,
        "colour": c.colour,
        "polylines": [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in c.polylines],
    }


def target(t, check, pp, box: list | None, plane: list) -> dict:
    """The box: target `t`'s check at pose `pp` (TargetCheck), what remains to do."""
    tp = t.pose
    return {
        "id": t.id,
        "name": t.title,
        "state": check.state,
        "distance_mm": round(float(check.distance_mm), 2),
        "angle_deg": round(float(check.angle_deg), 2),
        "tolerance": {"position_mm": t.tolerance_mm, "angle_deg": t.tolerance_deg},
        "structures_missing": list(check.missing),
        "delta": {
            "x_mm": round(tp.x_mm - pp.x_mm, 2),
            "y_mm": round(tp.y_mm - pp.y_mm, 2),
            "roll_deg": round(tp.roll_deg - pp.roll_deg, 2),
            "pitch_deg": round(tp.pitch_deg - pp.pitch_deg, 2),
            "yaw_deg": round(wrap_deg(tp.yaw_deg - pp.yaw_deg), 2),
        },
        "box": box,
        "plane": plane,
    }


def frame_header(img, plane: list, contours: list | None, target_json: dict | None) -> dict:
    """The image's part of a frame's JSON (RenderedImage `img`); frame() adds the rest."""
    meta: dict = {
        "spacing_mm": [img.mm_per_px, img.mm_per_px],
        "depth_mm": img.depth_mm,
        "width_mm": img.width_mm,
        "source": img.source,
        "frame_index": img.frame_index,
        "plane": plane,
        # what the console did: settings in force, fixed ones, the recording's end
        "console": img.applied.to_json() if img.applied is not None else None,
        "tissue": tissue(img),
    }
    if contours is not None:
        meta["contours"] = [contour_arrays(c) for c in contours]
    meta["target"] = target_json
    return meta


def tissue(img) -> dict:
    """The pressure gauge's part of a frame (docs/tissue.md §1): the force the image was made
    at, its word, whether the image could follow it (a recorded frame cannot), whether an
    artery in view makes a still probe's image change."""
    from husp.tissue.compression import pressure_word

    return {
        "pressure_n": round(img.pressure_n, 2),
        "pressure_word": pressure_word(img.pressure_n),
        "deformable": img.deformable,
        "pulsing": img.pulsing,
    }


def frame(header: dict, case_id: str, p, t_sent_ns: int) -> dict:
    """A frame's whole JSON (encode_frame adds width, height, encoding)."""
    return message(
        "frame", **header, case=case_id, seq=p.seq, t_src_ns=p.t_src_ns, pose=pose(p),
        t_sent_ns=t_sent_ns,
    )  # fmt: skip


# --- the WebSocket messages -------------------------------------------------------------


def hello(cases: list[dict]) -> dict:
    return message("hello", version=PROTOCOL_VERSION, cases=cases)


def cases(listing: list[dict]) -> dict:
    return message("cases", cases=listing)


def status(source, recorder, recording_error: str | None, clients: int, rejected: int) -> dict:
    return message(
        "status",
        source=source.status(),
        recording=str(recorder.path.name) if recorder else None,
        recording_error=recording_error,
        clients=clients,
        rejected_messages=rejected,
    )


def pose_message(p) -> dict:
    return message("pose", seq=p.seq, t_src_ns=p.t_src_ns, pose=pose(p))


def pong(t_page_ms: float, t_server_ns: int) -> dict:
    return message("pong", t_page_ms=t_page_ms, t_server_ns=t_server_ns)


def case_selected(case_id: str | None) -> dict:
    return message("case", id=case_id)


def case_opened(case_id: str, target: str | None) -> dict:
    """Unasked: a replay opened the case (and target, or null) it was recorded on."""
    return message("case", id=case_id, target=target)


def error(text: str) -> dict:
    return message("error", message=text)


# --- other HTTP answers -----------------------------------------------------------------


def latency(latency_ms, server_ms, received_ms=(), canvas_ms=(), frames_sent=None) -> dict:
    """GET /api/latency: source->drawn and source->sent, and the page's stages
    source->received and source->canvas, each {count, median, p99, max}; `frames` the
    frames sent {pixels, gpu} (gpu: drawn by the page's own reslice)."""

    def summary(vals) -> dict:
        if not vals:
            return {"count": 0}
        s = sorted(vals)
        n = len(s)
        return {
            "count": n,
            "median_ms": round(s[n // 2], 3),
            "p99_ms": round(s[min(n - 1, int(0.99 * n))], 3),
            "max_ms": round(s[-1], 3),
        }

    return {
        "source_to_drawn": summary(latency_ms),
        "source_to_sent": summary(server_ms),
        "source_to_received": summary(received_ms),
        "source_to_canvas": summary(canvas_ms),
        "frames": {k: int((frames_sent or {}).get(k, 0)) for k in ("pixels", "gpu")},
    }


def ports(found, recordings: list[str]) -> dict:
    """GET /api/ports: the serial ports a page may pick, the recordings it may replay."""
    return {
        "ports": [{"device": p.device, "description": p.description} for p in found],
        "recordings": recordings,
    }


def http_error(text: str) -> dict:
    return {"error": text}


# --- the authoring studio (husp/server/author.py) ---------------------------------------


def author_state(session, library, saved) -> dict:
    """GET /api/author and every edit's answer: the document being edited, its frames'
    geometry, the loader's problems, history and save state."""
    from husp.authoring.session import PALETTE
    from husp.cases.format import SIDES, STRUCTURE_KINDS
    from husp.cases.placement import BODY_REGIONS, SWEEPS

    out: dict = {
        "library": str(library),
        "kinds": list(STRUCTURE_KINDS),
        "sides": list(SIDES),
        "palette": list(PALETTE),
        "regions": list(BODY_REGIONS),
        "sweeps": list(SWEEPS),
        "session": None,
    }
    if session is None:
        return out
    base = session.base
    frames = base.frames
    out["session"] = {
        "doc": session.doc,
        "frames": None
        if frames is None
        else {
            "count": frames.count,
            "width": frames.width,
            "height": frames.height,
            "poses": session.sweep(),
        },
        "pad": {
            "x_range_mm": list(base.pad.x_range_mm),
            "y_range_mm": list(base.pad.y_range_mm),
        },
        "probe": {
            "width_mm": base.probe.width_mm,
            "depth_mm": base.probe.depth_mm,
            "mm_per_px": base.probe.mm_per_px,
        },
        "has_volume": base.volume is not None,
        # what Place on body was last given (the form shows it), None before
        "placement": {
            k: v
            for k, v in (base.provenance or {}).get("placement", {}).items()
            if k != "anatomical_from_recording"
        }
        or None,
        "problems": session.problems(),
        "version": session.version,
        "dirty": session.dirty,
        "can_undo": bool(session.undo_stack),
        "can_redo": bool(session.redo_stack),
        "saved": str(saved) if saved else None,
    }
    return out


# --- exercises and the history (husp/server/exercise.py) -------------------------------


def exercise(run, state: str, attempt=None, step_passed: bool | None = None) -> dict:
    """An exercise attempt `running` (what it asks) or `done` (judged: score, metrics, id)."""
    out = message(
        "exercise", state=state, exercise=run.exercise, mode=run.mode, case=run.case_id,
        target=run.target_id, trainee=run.trainee, hold_s=run.hold_s, question=run.question,
        choices=list(run.choices), step=run.step, quantity=run.quantity,
    )  # fmt: skip
    if attempt is not None:
        out.update(
            attempt=attempt.id, passed=attempt.passed, score=attempt.score,
            answer=run.answer, metrics=attempt.metrics, step_passed=step_passed,
            measurement=attempt.measurement,
        )  # fmt: skip
    return out


def course(course, rows: list[dict]) -> dict:
    """GET /api/course: the course's steps with the trainee's standing on each (null when no
    course is served)."""
    if course is None:
        return {"course": None}
    steps = []
    for i, p in enumerate(rows):
        st = p["step"]
        steps.append({
            "index": i, "case": st.case, "target": st.target, "exercise": st.exercise,
            "mode": st.mode, "standard": {
                "metric": st.standard.metric, "cut": st.standard.cut,
                "lower_is_better": st.standard.lower_is_better,
                "text": st.standard.describe(),
            },
            "attempts": p["attempts"], "passed": p["passed"], "mastered": p["mastered"],
            "unlocked": p["unlocked"],
            "verdicts": [{"attempt": a, "passed": v} for a, v in p["verdicts"]],
        })  # fmt: skip
    from husp.assess.course import MASTERY_RUN

    return {"course": {"title": course.title, "mastery_run": MASTERY_RUN, "steps": steps}}


def trainees(rows: list[dict]) -> dict:
    return {"trainees": rows}


def attempts(rows: list[dict]) -> dict:
    return {"attempts": rows}
