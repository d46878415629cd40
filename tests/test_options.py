"""Settings objects (rsfix.options): every bad value is refused when the object is built, with an InputError
naming the parameter; good values are normalised."""

import json
import math

import numpy as np
import pytest

from rsfix import options
from rsfix.dense.settings import QUALITY
from rsfix.errors import InputError
from rsfix.options import (AFFINES, ANCHORS, BORDERS, INTERPOLATIONS, METHODS, MODELS, QUALITIES, SCALERS, SCANS,
                           RIGID_TRAJECTORIES, TRAJECTORIES, Anchor, CorrectedBy, CorrectionSettings, Interpolation,
                           Latency, Method, Model, MotionOptions, Quality, Scan, StabilizePath, Trajectory, WarpOptions,
                           check_choice)


def test_check_choice():
    assert check_choice("cubic", INTERPOLATIONS, "interpolation") == "cubic"
    with pytest.raises(InputError, match="unknown interpolation 'bicubic': use one of nearest, linear, cubic"):
        check_choice("bicubic", INTERPOLATIONS, "interpolation")


def test_warp_options():
    for interp in INTERPOLATIONS:
        for border in BORDERS:
            assert WarpOptions(interp, border) == WarpOptions(interp=interp, border=border)
    with pytest.raises(InputError, match="interpolation"):
        WarpOptions("bicubic")
    with pytest.raises(InputError, match="border"):
        WarpOptions(border="wrap")


def test_motion_options_normalise_pairs():
    m = MotionOptions(grid=[3, 2], template=np.array([8, 6]), search=(40.0, 30.0))
    assert (m.grid, m.template, m.search) == ((3, 2), (8, 6), (40, 30))
    assert all(type(v) is int for v in m.grid + m.template + m.search)
    assert MotionOptions() == MotionOptions("lk", (4, 4), None, None)
    assert MotionOptions(template=[8, 6]) == MotionOptions(template=(8, 6))  # comparable once normalised
    for method in METHODS:
        assert MotionOptions(method).method == method
    with pytest.raises(InputError, match="method"):
        MotionOptions("sad")
    for name in ("grid", "template", "search"):
        for bad in (5, (1, 2, 3), ("a", "b"), (object(), 2)):
            with pytest.raises(InputError, match=name):
                MotionOptions(**{name: bad})
    # lk counts motion where 5 windows agree: fewer could never give one (the paper's PMVselect takes them)
    with pytest.raises(InputError, match="grid 2x2 gives 4 windows: .* at least 5"):
        MotionOptions(grid=(2, 2))
    assert MotionOptions("paper", (2, 2)).grid == (2, 2) and MotionOptions(grid=(5, 1)).grid == (5, 1)


@pytest.mark.parametrize("name, values", [
    ("model", MODELS), ("anchor", ANCHORS), ("scan", SCANS), ("affine", AFFINES), ("scaler", SCALERS),
    ("quality", QUALITIES), ("trajectory", TRAJECTORIES),
])
def test_correction_settings_vocabularies(name, values):
    for v in values:
        kw = {name: v}
        if v in RIGID_TRAJECTORIES:
            kw["model"] = "dense"
        assert getattr(CorrectionSettings(**kw), name) == v
    with pytest.raises(InputError, match="unknown .*'no-such-value'"):
        CorrectionSettings(**{name: "no-such-value"})


def test_correction_settings_other_values():
    assert CorrectionSettings(anchor=37.5).anchor == 37.5  # a row number
    assert CorrectionSettings(quality=QUALITY["fast"]).quality is QUALITY["fast"]  # or a DenseSettings


@pytest.mark.parametrize("zoom, expect", [(1, 1.0), (1.0, 1.0), (1.25, 1.25), ("1.5", 1.5), ("auto", "auto")])
def test_zoom_accepted(zoom, expect):
    z = CorrectionSettings(zoom=zoom).zoom
    assert z == expect and type(z) is type(expect)


@pytest.mark.parametrize("zoom", [0.5, 0.999, 0.0, -2.0, math.nan, math.inf, "big", None, "Auto"])
def test_zoom_refused(zoom):
    with pytest.raises(InputError, match="zoom"):
        CorrectionSettings(zoom=zoom)


def test_rigid_and_field_of_view():
    with pytest.raises(InputError, match="dense"):
        CorrectionSettings(trajectory="rigid")  # the global model has no per-pixel trajectories
    assert CorrectionSettings(model="dense", trajectory="rigid").hfov_deg is None
    for hfov in (1.0, 70.0, 179.0):
        assert CorrectionSettings(model="dense", trajectory="rigid", hfov_deg=hfov).hfov_deg == hfov
    assert CorrectionSettings(hfov_deg=70.0).hfov_deg == 70.0  # the global model's rotation field
    for kw in ({"model": "dense"}, {"model": "dense", "trajectory": "accelerating"}):
        assert CorrectionSettings(hfov_deg=70.0, **kw).hfov_deg == 70.0  # along a gyro (rsfix.video.fused)
    for hfov in (0.0, 0.99, 179.5, 180.0, 200.0, -70.0, math.nan):
        with pytest.raises(InputError, match="1 and 179"):
            CorrectionSettings(model="dense", trajectory="rigid", hfov_deg=hfov)


def test_settings_are_frozen():
    s = CorrectionSettings()
    with pytest.raises(AttributeError):
        s.zoom = 2.0
    with pytest.raises(AttributeError):
        MotionOptions().grid = (2, 2)


def test_vocabulary_words_read_as_strings():
    assert Scan.TOP_TO_BOTTOM == "top-to-bottom" and {"top-to-bottom": 1}[Scan.TOP_TO_BOTTOM] == 1
    assert str(Trajectory.RIGID_ACCELERATING) == f"{Trajectory.RIGID_ACCELERATING}" == "rigid+accelerating"
    assert repr(Model.DENSE) == "'dense'" and json.dumps({"scan": Scan.LEFT_TO_RIGHT}) == '{"scan": "left-to-right"}'
    assert SCANS == ("top-to-bottom", "bottom-to-top", "left-to-right", "right-to-left") == Scan.words()
    assert RIGID_TRAJECTORIES == ("rigid", "rigid+accelerating")
    words = {"INTERPOLATIONS": "Interpolation", "BORDERS": "Border", "SCANS": "Scan", "ANCHORS": "Anchor",
             "MODELS": "Model", "AFFINES": "Affine", "SCALERS": "Scaler", "QUALITIES": "Quality",
             "TRAJECTORIES": "Trajectory", "LATENCIES": "Latency", "METHODS": "Method", "ENGINES": "Engine",
             "ZOOMS": "Zoom", "STABILIZE_PATHS": "StabilizePath", "PRESETS": "EncoderPreset"}
    for alias, vocabulary in words.items():  # each word list is its own vocabulary's
        assert getattr(options, alias) == getattr(options, vocabulary).words(), alias
    assert check_choice("cubic", Interpolation, "interpolation") is Interpolation.CUBIC
    with pytest.raises(InputError, match="unknown interpolation 'bicubic': use one of nearest, linear, cubic"):
        check_choice("bicubic", Interpolation, "interpolation")


def test_settings_hold_the_members():
    s = CorrectionSettings(model="dense", scan="right-to-left", trajectory="rigid", quality="fast", anchor="top")
    assert (s.model, s.scan, s.trajectory, s.quality, s.anchor) == (Model.DENSE, Scan.RIGHT_TO_LEFT, Trajectory.RIGID,
                                                                    Quality.FAST, Anchor.TOP)
    assert type(s.scan) is Scan and type(s.latency) is Latency and type(s.stabilize_path) is StabilizePath
    assert type(WarpOptions("cubic").interp) is Interpolation and type(MotionOptions("paper").method) is Method
    assert CorrectionSettings(scan=Scan.BOTTOM_TO_TOP) == CorrectionSettings(scan="bottom-to-top")


def test_scan_questions():
    assert [s.is_transposed for s in Scan] == [False, False, True, True]
    assert [s.is_reversed for s in Scan] == [False, True, False, True]


@pytest.mark.parametrize("readout, scan", [(-12.5, "bottom-to-top"), (12.5, "top-to-bottom"), (0.0, "top-to-bottom"),
                                           (-0.001, "bottom-to-top")])
def test_scan_from_signed_readout(readout, scan):
    assert Scan.from_signed_readout(readout) is Scan(scan)


def test_trajectory_questions():
    T = Trajectory
    assert {t for t in T if t.is_rigid} == {T.RIGID, T.RIGID_ACCELERATING}
    assert {t for t in T if t.needs_both_neighbours} == {T.ACCELERATING, T.PATH}
    assert {t for t in T if not t.needs_own_frame} == {T.AUTO, T.CONSTANT}
    assert {t for t in T if not t.works_with("global")} == {T.RIGID, T.RIGID_ACCELERATING}
    assert {t for t in T if not t.works_with(Model.DENSE)} == {T.PATH}
    for t in T:  # the settings refuse exactly the pairs works_with refuses
        for model in Model:
            if t.works_with(model):
                assert CorrectionSettings(model=model, trajectory=t).trajectory is t
            else:
                with pytest.raises(InputError, match="model"):
                    CorrectionSettings(model=model, trajectory=t)


@pytest.mark.parametrize("trajectory, one_side, both_sides", [
    ("auto", "rigid", "accelerating"), ("rigid+accelerating", "rigid", "accelerating"),
    ("constant", "constant", "constant"), ("rigid", "rigid", "rigid"), ("accelerating", "accelerating", "accelerating"),
])
def test_trajectory_for_dense_frame(trajectory, one_side, both_sides):
    assert Trajectory(trajectory).for_dense_frame(False) is Trajectory(one_side)
    assert Trajectory(trajectory).for_dense_frame(True) is Trajectory(both_sides)


def test_corrected_by():
    assert [CorrectedBy.dense(t) for t in ("constant", "accelerating", "rigid")] == [
        "dense", "dense-accelerating", "dense-rigid"]
    with pytest.raises(KeyError):
        CorrectedBy.dense("rigid+accelerating")  # resolved per frame first (Trajectory.for_dense_frame)
    assert not CorrectedBy.UNKNOWN and CorrectedBy.UNCORRECTED == "none"


def test_the_default_kernel_is_phase_sharpened_clamped_cubic_and_says_so():
    assert WarpOptions().interp is Interpolation.CUBIC_PHASE
    assert [i.value for i in Interpolation if i.is_clamped] == ["cubic-clamped", "lanczos", "cubic-phase"]
    assert [i.value for i in Interpolation if i.is_phase_sharpened] == ["cubic-phase"]
