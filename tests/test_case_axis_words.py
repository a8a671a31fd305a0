"""case.json pad.axis_words: the body's words for the pad's directions, optional, validated by
the loader, written by save_case and served in /api/cases/{id} (null when the case has none)."""

import asyncio
import json

import aiohttp
import pytest

from husp.cases import CaseError, load_case, save_case
from tests.cases_fixtures import tiny_case
from tests.server_helpers import running_server

WORDS = {
    "plus_x": "proximally",
    "minus_x": "distally",
    "plus_y": "toward the ulnar side",
    "minus_y": "toward the radial side",
}


def _with_words(tmp_path, words=WORDS):
    case = tiny_case()
    case.pad.axis_words = words
    return save_case(case, tmp_path / "tiny")


def test_axis_words_round_trip_and_are_optional(tmp_path):
    d = _with_words(tmp_path)
    assert json.loads((d / "case.json").read_text())["pad"]["axis_words"] == WORDS
    assert load_case(d).pad.axis_words == WORDS
    # a case without them (an imported recording) writes no field and loads as None
    plain = save_case(tiny_case(), tmp_path / "plain")
    assert "axis_words" not in json.loads((plain / "case.json").read_text())["pad"]
    assert load_case(plain).pad.axis_words is None


@pytest.mark.parametrize(
    "words, expected",
    [
        ("proximally", "pad.axis_words: must be an object"),
        ({k: v for k, v in WORDS.items() if k != "minus_y"}, "pad.axis_words.minus_y: is required"),
        ({**WORDS, "plus_z": "deeper"}, "pad.axis_words.plus_z: unknown key"),
        ({**WORDS, "plus_x": ""}, "pad.axis_words.plus_x: must not be empty"),
        ({**WORDS, "plus_x": 3}, "pad.axis_words.plus_x: must be a string"),
        ({**WORDS, "plus_y": "a" * 61}, "pad.axis_words.plus_y: must be a short phrase"),
        ({**WORDS, "plus_y": "medially\n<b>"}, "pad.axis_words.plus_y: must be a short phrase"),
    ],
)
def test_bad_axis_words_name_the_field(tmp_path, words, expected):
    d = _with_words(tmp_path)
    p = d / "case.json"
    m = json.loads(p.read_text())
    m["pad"]["axis_words"] = words
    p.write_text(json.dumps(m))
    with pytest.raises(CaseError) as e:
        load_case(d)
    assert expected in str(e.value)


def test_api_case_serves_the_axis_words_or_null(tmp_path):
    root = tmp_path / "cases"
    case = tiny_case()
    case.id = "plain"
    save_case(case, root / "plain")
    case.id, case.pad.axis_words = "worded", WORDS
    save_case(case, root / "worded")

    async def go():
        async with running_server(tmp_path, cases=root) as (url, _):
            async with aiohttp.ClientSession() as s:
                async with s.get(url + "/api/cases/worded") as r:
                    worded = (await r.json())["pad"]
                async with s.get(url + "/api/cases/plain") as r:
                    plain = (await r.json())["pad"]
        return worded, plain

    worded, plain = asyncio.run(asyncio.wait_for(go(), 60))
    assert worded["axis_words"] == WORDS
    assert plain["axis_words"] is None
