"""A bone shadow's haze (husp.phantom.bmode.shadow_clutter) in the image formed at render time:
the echo model stores it in its own array (docs/case-format.md §5b), and the scanner adds it
after the beam, in power, unattenuated, before the preset's TGC, as the build does
(docs/image-engine.md §2d). Before, the haze was folded into the interface echo, which the
formed path attenuates through the bone: the shadow went black (the realism band's shadow
mean -88 %)."""

import dataclasses

import numpy as np
import pytest

from husp.cases import ProbePose, load_case, save_case
from husp.cases.engine import ImageEngine
from husp.cases.format.echo import amplitude_to_code
from husp.scanner.state import ConsoleSettings, ScanState
from tests.scanner_fixtures import BEAM, BONE_Y_MM, BONE_Z_MM, ORIGIN, SHAPE, SPACING, echo_case

HAZE_DB = -45.0  # re the display's white, as the bundled presets' shadow_floor_db


def hazy_case():
    """The scanner's test case with the build's haze under its bone: the level HAZE_DB re
    top_db, over the preset's TGC (as shadow_clutter makes its floor), from the bone's top down."""
    case = echo_case()
    y = ORIGIN[1] + SPACING * np.arange(SHAPE[1])
    z = ORIGIN[2] + SPACING * np.arange(SHAPE[2])
    level = 10 ** ((BEAM.top_db + HAZE_DB) / 20) / BEAM.tgc_gain(z - ORIGIN[2])
    haze = np.zeros(SHAPE, np.float32)
    under = (y < BONE_Y_MM)[:, None] & (z >= BONE_Z_MM)[None, :]
    haze[:, under] = np.broadcast_to(level[None, :], under.shape)[under]
    case.echo = dataclasses.replace(case.echo, haze=amplitude_to_code(haze))
    return case


def shadow_median(case, **console):
    img = ImageEngine(case, synthesis="always").render(
        ProbePose(0.0, 0.0), ScanState(ConsoleSettings(**console))
    )
    # lateral mm from the image's left edge: the image's centre is y = 0, 10 mm from it
    x = img.left_mm + img.mm_per_px * np.arange(img.pixels.shape[1])
    z = img.top_mm + img.mm_per_px * np.arange(img.pixels.shape[0])
    rows = (z > BONE_Z_MM + 4) & (z < BONE_Z_MM + 10)
    return float(np.median(img.pixels[np.ix_(rows, x < BONE_Y_MM + 10.0 - 2.0)]))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    return save_case(hazy_case(), tmp_path_factory.mktemp("haze") / "hazy")


def test_the_haze_round_trips_in_its_own_array(saved):
    back = load_case(saved)
    assert back.echo.haze is not None
    assert np.array_equal(back.echo.haze, hazy_case().echo.haze)
    assert load_case(save_case(echo_case(), saved.parent / "plain")).echo.haze is None


def test_the_shadow_shows_the_haze_not_black(saved):
    case = load_case(saved)
    plain = shadow_median(echo_case())
    hazy = shadow_median(case)
    # the haze at -46 dB re white in a 60 dB range through gamma 1.7: grey ~ 21
    assert plain < 8 and 15 < hazy < 35, (plain, hazy)


def test_the_haze_is_not_attenuated(saved):
    """The tissue above the bone darkens at a higher frequency (the same TGC); the shadow's
    haze, added after the beam, keeps its grey."""
    case = load_case(saved)
    low, high = shadow_median(case, frequency_mhz=8.0), shadow_median(case, frequency_mhz=15.0)
    assert abs(high - low) <= 2.0, (low, high)
