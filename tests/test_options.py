"""Settings objects (rsfix.options): every bad value is refused when the object is built, with an InputError
naming the parameter; good values are normalised."""

import math

import numpy as np
import pytest

from rsfix.dense.settings import QUALITY
from rsfix.errors import InputError
from rsfix.options import (AFFINES, ANCHORS, BORDERS, INTERPOLATIONS, METHODS, MODELS, QUALITIES, SCALERS, SCANS,
                           RIGID_TRAJECTORIES, TRAJECTORIES, CorrectionSettings, MotionOptions, WarpOptions, check_choice)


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
        with pytest.raises(InputError, match="rigid"):
            CorrectionSettings(hfov_deg=70.0, **kw)  # the dense model uses it in the rigid trajectory only
    for hfov in (0.0, 0.99, 179.5, 180.0, 200.0, -70.0, math.nan):
        with pytest.raises(InputError, match="1 and 179"):
            CorrectionSettings(model="dense", trajectory="rigid", hfov_deg=hfov)


def test_settings_are_frozen():
    s = CorrectionSettings()
    with pytest.raises(AttributeError):
        s.zoom = 2.0
    with pytest.raises(AttributeError):
        MotionOptions().grid = (2, 2)
