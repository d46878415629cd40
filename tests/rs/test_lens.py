"""The fisheye lens (rsfix.rs.lens) and the global model's correction in its geometry."""

import json

import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.rs.lens import Lens, read_lens

#: A GoPro HERO6 Black wide lens (Gyroflow profile), at 1920x1080.
GOPRO = Lens(879.574, 879.948, 953.486, 538.389, (0.0460807, 0.0463912, -0.0572097, 0.0280224), 1920, 1080)


def test_undistort_and_distort_are_inverse():
    x, y = np.meshgrid(np.linspace(0, 1919, 9), np.linspace(0, 1079, 7))
    xu, yu = GOPRO.undistort(x, y)
    assert np.abs(xu - x).max() > 100  # a wide lens: the corners move far
    xd, yd = GOPRO.distort(xu, yu)
    assert max(np.abs(xd - x).max(), np.abs(yd - y).max()) < 1e-6
    assert GOPRO.undistort(np.array(GOPRO.cx), np.array(GOPRO.cy))[0] == pytest.approx(GOPRO.cx, abs=1e-6)


def test_field_of_view_comes_from_the_lens_model():
    """An equidistant lens (k = 0) sees 2 radians across 2 f; the GoPro wide mode about 116 degrees (Gyroflow's
    own figure for it), not the pinhole formula's 95."""
    eq = Lens(100.0, 100.0, 99.5, 50.0, (0, 0, 0, 0), 200, 100)
    assert eq.hfov_deg == pytest.approx(np.degrees(2.0), abs=0.5)
    assert GOPRO.hfov_deg == pytest.approx(116.0, abs=3.0)
    assert 2 * np.degrees(np.arctan(960 / GOPRO.fx)) < 100


def test_scaling_keeps_the_picture_and_refuses_another_crop():
    half = GOPRO.scaled(960, 540)
    assert half.fx == pytest.approx(GOPRO.fx / 2) and half.hfov_deg == pytest.approx(GOPRO.hfov_deg, abs=0.1)
    with pytest.raises(InputError, match="different aspect ratio"):
        GOPRO.scaled(640, 480)


def test_gyroflow_profiles_are_read(tmp_path):
    doc = {"calib_dimension": {"w": 1920, "h": 1080},
           "fisheye_params": {"camera_matrix": [[879.574, 0, 953.486], [0, 879.948, 538.389], [0, 0, 1]],
                              "distortion_coeffs": list(GOPRO.k)}}
    p = tmp_path / "gopro.json"
    p.write_text(json.dumps(doc))
    assert read_lens(p) == GOPRO
    p.write_text(json.dumps({**doc, "distortion_model": "poly3"}))
    with pytest.raises(InputError, match="only OpenCV's fisheye"):
        read_lens(p)
    p.write_text("{")
    with pytest.raises(InputError, match="not a JSON lens profile"):
        read_lens(p)
    p.write_text(json.dumps({"calib_dimension": {"w": 10}}))
    with pytest.raises(InputError, match="calib_dimension"):
        read_lens(p)
