"""The fisheye lens (rsfix.lens) and the global model's correction in its geometry."""

import json

import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.lens import Lens, read_lens, read_profile_readout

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


def test_a_profiles_readout_time_and_direction(tmp_path, capsys):
    """frame_readout_time (ms; negative: bottom to top where no direction is given) and frame_readout_direction
    (a name or Gyroflow's number); none in most profiles; and the CLI takes it when no readout is given."""
    from helpers import make_clip, textured
    from rsfix._cli.main import main

    doc = {"calib_dimension": {"w": 1920, "h": 1080},
           "fisheye_params": {"camera_matrix": [[879.574, 0, 953.486], [0, 879.948, 538.389], [0, 0, 1]],
                              "distortion_coeffs": list(GOPRO.k)}}
    p = tmp_path / "gopro.json"
    for extra, want in (({}, None), ({"frame_readout_time": 0}, None),
                        ({"frame_readout_time": 8.2}, (8.2, "top-to-bottom")),
                        ({"frame_readout_time": -8.2}, (8.2, "bottom-to-top")),
                        ({"frame_readout_time": 8.2, "frame_readout_direction": "BottomToTop"}, (8.2, "bottom-to-top")),
                        ({"frame_readout_time": 8.2, "frame_readout_direction": 0}, (8.2, "top-to-bottom"))):
        p.write_text(json.dumps({**doc, **extra}))
        assert read_profile_readout(p) == want, extra
    p.write_text(json.dumps({**doc, "frame_readout_time": 8.2, "frame_readout_direction": "Diagonal"}))
    with pytest.raises(InputError, match="TopToBottom"):
        read_profile_readout(p)
    p.write_text(json.dumps({**doc, "frame_readout_time": 12.5}))
    tex = textured((200, 360), seed=3, sigma=2.0)
    clip = tmp_path / "c.mp4"
    make_clip(clip, [np.ascontiguousarray(tex[i:i + 180, 2 * i:2 * i + 320]) for i in range(4)])
    assert main(["correct", str(clip), "-o", str(tmp_path / "o.mp4"), "--lens", str(p), "--json"]) == 0
    out, err = capsys.readouterr()
    doc_out = json.loads(out.splitlines()[0])
    assert doc_out["readout_ms"] == pytest.approx(12.5) and doc_out["readout_source"] == "given" \
        and doc_out["readout_detail"].startswith("lens profile")
    assert "readout 12.5 ms" in err
    p.write_text(json.dumps(doc))
    assert main(["correct", str(clip), "-o", str(tmp_path / "o2.mp4"), "--lens", str(p), "--json"]) == 0
    said = capsys.readouterr()
    assert "has no frame_readout_time" in said.err and json.loads(said.out.splitlines()[0])["readout_source"] in (
        "footage", "assumed")
