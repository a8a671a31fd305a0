"""The authoring studio's edit model (husp/authoring): operations and undo/redo, contour
keyframes blended across frames and copied forward, validation with the case loader's own
messages, and the atomic, versioned save that a kill at any moment cannot leave half done."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from husp import REPO_ROOT
from husp.authoring.keyframes import all_frames, blend, contours_at
from husp.authoring.session import EditError, EditSession
from husp.authoring.store import VERSIONS, save_into_library
from husp.cases import load_case
from husp.cases.engine import ImageEngine
from tests.cases_fixtures import tiny_case

pytestmark = pytest.mark.timeout(120)

SQUARE = [[2, 2], [10, 2], [10, 10], [2, 10], [2, 2]]


def shifted(line, dx, dy):
    return [[x + dx, y + dy] for x, y in line]


@pytest.fixture
def session():
    return EditSession.of(tiny_case())


# --- undo / redo ---------------------------------------------------------------------------


def test_undo_and_redo_step_through_the_edits(session):
    session.apply({"op": "set", "field": "title", "value": "First"})
    session.apply({"op": "add_structure", "name": "bone", "kind": "bone"})
    assert [s["name"] for s in session.doc["structures"]] == ["nerve", "bone"]
    assert session.undo()
    assert [s["name"] for s in session.doc["structures"]] == ["nerve"]
    assert session.doc["title"] == "First"
    assert session.undo()
    assert session.doc["title"] == "Tiny test case"
    assert not session.undo()  # nothing left: the original
    assert session.redo() and session.redo()
    assert session.doc["title"] == "First" and len(session.doc["structures"]) == 2
    assert not session.redo()
    session.undo()
    session.apply({"op": "set", "field": "title", "value": "Other"})  # a new edit ends redo
    assert not session.redo()


def test_a_bad_operation_changes_nothing_and_says_why(session):
    before = json.dumps(session.doc, sort_keys=True)
    for op, words in [
        ({"op": "nope"}, "unknown operation"),
        ({"op": "update_structure", "index": 7, "name": "x"}, "no index number 7"),
        ({"op": "add_structure", "name": "nerve"}, "already a structure"),
        ({"op": "set_keyframe", "structure": "ghost", "frame": 0, "polylines": []}, "no structure"),
        ({"op": "set_keyframe", "structure": "nerve", "frame": 9, "polylines": []}, "frame 9"),
        (
            {"op": "set_keyframe", "structure": "nerve", "frame": 0, "polylines": [[[1, "a"]]]},
            "polyline",
        ),
        (
            {
                "op": "set_keyframe",
                "structure": "nerve",
                "frame": 0,
                "polylines": [[[0, 0], [99, 0]]],
            },
            "outside",
        ),
        ({"op": "add_target", "pose": {"x_mm": float("nan")}}, "finite"),
        ({"op": "update_target", "index": 0, "tolerance_mm": "5"}, "must be a number"),
    ]:
        with pytest.raises(EditError, match=words):
            session.apply(op)
    assert json.dumps(session.doc, sort_keys=True) == before
    assert not session.undo_stack


def test_renaming_a_structure_carries_its_outlines_and_the_targets_that_need_it(session):
    session.apply({"op": "set_keyframe", "structure": "nerve", "frame": 1, "polylines": [SQUARE]})
    session.apply({"op": "update_structure", "index": 0, "name": "median nerve"})
    assert list(session.doc["keyframes"]) == ["median nerve"]
    assert session.doc["targets"][0]["required_structures"] == ["median nerve"]
    assert session.problems() == []
    session.undo()
    assert session.doc["targets"][0]["required_structures"] == ["nerve"]


# --- keyframes ----------------------------------------------------------------------------


def test_frames_between_keyframes_are_blended_and_none_outside():
    keys = {0: [SQUARE], 4: [shifted(SQUARE, 8, 4)]}
    mid = contours_at(keys, 2)[0]
    centre = mid[:-1].mean(axis=0)
    assert np.allclose(centre, [6 + 4, 6 + 2], atol=0.3)  # half-way: +4, +2
    assert np.allclose(mid[0], mid[-1])  # still closed
    assert contours_at(keys, 5) == [] and contours_at(keys, -1) == []
    assert np.allclose(contours_at(keys, 4)[0], shifted(SQUARE, 8, 4))  # a keyframe as drawn
    assert sorted(all_frames({"s": keys}, 5)) == [0, 1, 2, 3, 4]


def test_blending_does_not_twist_when_the_second_outline_starts_elsewhere():
    a = np.array(SQUARE, float)
    b = np.array([[10, 2], [10, 10], [2, 10], [2, 2], [10, 2]], float)  # same square, other start
    mid = blend(a, b, 0.5)
    # the same square half-way between itself and itself: every point on its outline
    on_edge = np.minimum.reduce(
        [abs(mid[:, 0] - 2), abs(mid[:, 0] - 10), abs(mid[:, 1] - 2), abs(mid[:, 1] - 10)]
    )
    assert on_edge.max() < 0.3, on_edge.max()


def test_copy_forward_fills_the_next_frames_with_this_outline(session):
    session.apply({"op": "set_keyframe", "structure": "nerve", "frame": 1, "polylines": [SQUARE]})
    session.apply({"op": "copy_forward", "structure": "nerve", "frame": 1, "count": 10})
    assert sorted(session.doc["keyframes"]["nerve"], key=int) == ["1", "2", "3", "4"]  # 5 frames
    on3 = session.contours_on(3)["nerve"]
    assert on3["keyframe"] and np.allclose(on3["polylines"][0], SQUARE)
    with pytest.raises(EditError, match="no contour on frame 0"):
        session.apply({"op": "copy_forward", "structure": "nerve", "frame": 0})


def test_the_saved_case_holds_every_blended_frame_and_reopens_with_its_keyframes(session, tmp_path):
    session.apply({"op": "set_keyframe", "structure": "nerve", "frame": 0, "polylines": [SQUARE]})
    session.apply(
        {
            "op": "set_keyframe",
            "structure": "nerve",
            "frame": 3,
            "polylines": [shifted(SQUARE, 6, 3)],
        }
    )
    path = save_into_library(session.build(), tmp_path / "lib")
    case = load_case(path)
    assert sorted(case.polygons) == [0, 1, 2, 3]
    assert case.provenance["authoring"] == {"keyframes": {"nerve": [0, 3]}, "version": 1}
    again = EditSession.of(case, source=path)
    assert sorted(again.doc["keyframes"]["nerve"], key=int) == ["0", "3"]
    assert again.version == 1 and not again.dirty
    # the trainee's engine shows them on the nearest frame
    engine = ImageEngine(case, source="frame")
    img = engine.render(again.frame_pose(1))
    assert img.frame_index == 1
    assert [c.structure for c in engine.contours(again.frame_pose(1), img)] == ["nerve"]


# --- validation: the loader's messages ------------------------------------------------------


@pytest.mark.parametrize(
    "op, field, message",
    [
        (
            {"op": "update_target", "index": 0, "tolerance_mm": -1},
            "targets[0].tolerance_mm",
            "must be > 0",
        ),
        (
            {"op": "update_target", "index": 0, "tolerance_deg": None},
            "targets[0].tolerance_deg",
            "required",
        ),
        (
            {"op": "update_structure", "index": 0, "colour": "red"},
            "structures[0].colour",
            "must be '#rrggbb'",
        ),
        (
            {"op": "update_structure", "index": 0, "kind": "gland"},
            "structures[0].kind",
            "must be one of",
        ),
        ({"op": "set", "field": "id", "value": "Bad Id"}, "id", "lower-case"),
        ({"op": "set", "field": "side", "value": "up"}, "side", "must be one of"),
        (
            {"op": "update_target", "index": 0, "required_structures": ["ghost"]},
            "targets[0].required_structures[0]",
            "ghost",
        ),
    ],
)
def test_an_invalid_field_gets_the_loaders_message_for_that_field(session, op, field, message):
    assert session.problems() == []
    session.apply(op)
    (p,) = session.problems()
    assert p["file"] == "case.json" and p["field"] == field and message in p["message"], p
    with pytest.raises(Exception, match=message):
        session.build()  # and it cannot be saved
    session.undo()
    assert session.problems() == []


def test_an_empty_teaching_text_is_named_by_its_file(session):
    session.apply({"op": "set_teaching", "key": "reading", "text": ""})
    (p,) = session.problems()
    assert "reading" in p["file"] + (p["field"] or ""), p


# --- the atomic, versioned save -------------------------------------------------------------


def test_each_save_keeps_the_version_it_replaces(session, tmp_path):
    lib = tmp_path / "lib"
    for title in ("one", "two", "three"):
        session.apply({"op": "set", "field": "title", "value": title})
        save_into_library(session.build(), lib)
        session.version += 1
    assert load_case(lib / "tiny").title == "three"
    kept = sorted((lib / VERSIONS / "tiny").iterdir())
    assert [p.name for p in kept] == ["v1", "v2"]
    assert [load_case(p).title for p in kept] == ["one", "two"]
    assert sorted(p.name for p in lib.iterdir()) == [VERSIONS, "tiny"]  # nothing else left


SAVER = r"""
import sys
from pathlib import Path
from husp.authoring.session import EditSession
from husp.authoring.store import save_into_library
from tests.cases_fixtures import tiny_case
session = EditSession.of(tiny_case())
lib = Path(sys.argv[1])
n = 0
print("ready", flush=True)
while True:
    n += 1
    session.doc["title"] = f"version {n}"
    save_into_library(session.build(), lib)
    session.version += 1
"""


def test_a_kill_at_any_moment_of_a_save_leaves_the_whole_old_or_the_whole_new_case(tmp_path):
    lib = tmp_path / "lib"
    save_into_library(EditSession.of(tiny_case()).build(), lib)
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    titles = {"Tiny test case"}
    delays = np.random.default_rng(9).uniform(0.0, 0.6, 8)
    for delay in delays:
        proc = subprocess.Popen(
            [sys.executable, "-c", SAVER, str(lib)], stdout=subprocess.PIPE, env=env
        )
        assert proc.stdout.readline().strip() == b"ready"
        time.sleep(0.3 + float(delay))  # somewhere in the middle of some save
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        case = load_case(lib / "tiny")  # the published case is always whole
        assert case.title in titles or case.title.startswith("version "), case.title
        titles.add(case.title)
    # the next save tidies what the killed ones left, keeping complete old versions
    save_into_library(EditSession.of(tiny_case()).build(), lib)
    assert sorted(p.name for p in lib.iterdir()) == [VERSIONS, "tiny"]
    for kept in (lib / VERSIONS / "tiny").iterdir():
        load_case(kept)
    assert len(titles) > 2  # the kills did land after some saves went through


# --- place on the body, crop (husp.cases.placement / crop through the session) --------------


def test_placing_on_the_body_turns_the_targets_with_the_pad_and_undo_puts_it_back(session):
    pose_before = dict(session.doc["targets"][0]["pose"])
    session.apply({"op": "place_on_body", "region": "forearm", "side": "right", "sweep": "lateral"})
    d = session.doc
    assert (d["body_region"], d["side"], d["axis_words"]["plus_y"]) == (
        "forearm",
        "right",
        "toward the ulnar side",
    )
    assert d["targets"][0]["pose"] != pose_before  # the pad turned under it
    assert session.problems() == []
    with pytest.raises(EditError, match="region"):
        session.apply({"op": "place_on_body", "region": "moon", "side": "left", "sweep": "distal"})
    session.undo()
    assert session.doc["targets"][0]["pose"] == pose_before
    assert session.doc["axis_words"] is None


def test_cropping_moves_the_outlines_with_the_image(session):
    session.apply({"op": "set_keyframe", "structure": "nerve", "frame": 2, "polylines": [SQUARE]})
    session.apply({"op": "crop", "box": [2, 1, 28, 19]})
    assert (session.base.frames.width, session.base.frames.height) == (26, 18)
    assert session.doc["keyframes"]["nerve"]["2"][0][0] == [0, 1]
    with pytest.raises(EditError, match="crop"):
        session.apply({"op": "crop", "box": [0, 0, 99, 99]})
    session.undo()
    assert session.base.frames.width == 30 and session.doc["keyframes"]["nerve"]["2"][0] == SQUARE
