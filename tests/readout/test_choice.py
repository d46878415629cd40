"""Where a clip's readout comes from (rsfix.readout.choice, issue #32): each step of the chain, and what it says."""

from __future__ import annotations

import pytest

from rsfix.errors import InputError
from rsfix.media.telemetry import FileCamera
from rsfix.readout.choice import ASSUMED_FRACTION, ReadoutRequest, ReadoutSource, choose_readout
from rsfix.readout.estimate import ReadoutEstimate
from rsfix.timing import TimingSpec


def _measured(fraction):
    return lambda: (ReadoutEstimate(True, fraction, 0.01, 30, ""), 30.0)


def _steady():
    return lambda: (ReadoutEstimate(False, None, None, 30, "the motion does not change within frames"), 30.0)


def test_the_chain_takes_the_first_step_that_gives_a_readout():
    r = ReadoutRequest(1920, 1080, 29.97, given=TimingSpec(readout_ms=12.0), measure=_measured(0.5),
                       file_camera=FileCamera(readout_ms=20.0))
    assert choose_readout(r).source is ReadoutSource.GIVEN
    r = ReadoutRequest(1920, 1080, 29.97, measure=_measured(0.5), file_camera=FileCamera(readout_ms=20.0))
    c = choose_readout(r)
    assert c.source is ReadoutSource.METADATA and c.spec.readout_ms == 20.0 and "SROT" in c.detail
    c = choose_readout(ReadoutRequest(1920, 1080, 29.97, measure=_measured(0.55)))
    assert c.source is ReadoutSource.FOOTAGE and c.spec.readout_fraction == 0.55
    c = choose_readout(ReadoutRequest(1920, 1080, 29.97, measure=_steady()))
    assert c.source is ReadoutSource.ASSUMED and c.spec.readout_fraction == ASSUMED_FRACTION
    assert any("cannot be measured" in n for n in c.notes) and "--readout-ms" in c.warnings[0]
    # --readout auto: measured first, even where the file states one
    r = ReadoutRequest(1920, 1080, 29.97, measure=_measured(0.5), file_camera=FileCamera(readout_ms=20.0),
                       prefer_footage=True)
    assert choose_readout(r).source is ReadoutSource.FOOTAGE


def test_a_table_mode_whose_profiles_disagree_is_passed_over_and_named():
    """The HERO5 Black has no 854x480 mode; the nearest, 2704x1520 at 29.97, holds a Linear (33.4 ms) and a Wide
    (26.7 ms) profile: that is no one readout (they were averaged to 30.03 ms with Linear's field of view)."""
    c = choose_readout(ReadoutRequest(854, 480, 29.97, metadata_camera="GoPro HERO5 Black", measure=_steady()))
    assert c.source is ReadoutSource.ASSUMED
    said = " ".join(c.notes)
    assert "disagree" in said and "Linear" in said and "Wide" in said
    # the lens named picks one mode
    c = choose_readout(ReadoutRequest(2704, 1520, 29.97, camera="GoPro HERO5 Black wide", measure=_steady()))
    assert c.source is ReadoutSource.CAMERA_TABLE and abs(c.spec.readout_ms - 26.69) < 0.01


def test_a_camera_the_user_names_must_exist_and_a_still_needs_its_rate():
    with pytest.raises(InputError, match="camera") as e:
        choose_readout(ReadoutRequest(640, 480, 30.0, camera="no such camera xyz"))
    assert e.value.param == "camera"
    with pytest.raises(InputError, match="readout time is needed"):
        choose_readout(ReadoutRequest(640, 480, None))  # a still: nothing to measure, no rate to assume a fraction of
    c = choose_readout(ReadoutRequest(640, 480, None, user_fps=30.0))
    assert c.source is ReadoutSource.ASSUMED
