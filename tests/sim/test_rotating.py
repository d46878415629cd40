"""The rotating-camera simulator: its sign convention and its exact correction."""

import cv2
import numpy as np
import pytest

from helpers import textured
from rsfix import SensorTiming
from rsfix.errors import InputError
from rsfix.evaluate.metrics import psnr
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import exact_correction, render_frame

W, H = 320, 240


def _shift(a, b):
    (dx, dy), _ = cv2.phaseCorrelate(cv2.cvtColor(a, cv2.COLOR_RGB2GRAY).astype(np.float64),
                                     cv2.cvtColor(b, cv2.COLOR_RGB2GRAY).astype(np.float64))
    return dx, dy


def test_a_pan_moves_the_content_as_the_flow_says():
    """Turning about y (pan) at 10 deg/s moves the centre's content by r_x = -f w_y px/s; tilt by f w_x."""
    scene = textured((500, 640), seed=2)
    for rate in [(0.0, 10.0, 0.0), (6.0, 0.0, 0.0)]:
        cam = RotatingCamera(rate, 400.0)
        a = render_frame(scene, cam, frame_time_s=0.0, row_time_s=0.0, size=(W, H))
        b = render_frame(scene, cam, frame_time_s=0.2, row_time_s=0.0, size=(W, H))
        rx, ry, _ = cam.flow_rotation
        dx, dy = _shift(a[60:180, 80:240], b[60:180, 80:240])
        assert (dx, dy) == pytest.approx((rx * 0.2, ry * 0.2), abs=0.4)  # 7-8 px


def test_exact_correction_of_a_rolling_camera_recovers_the_truth():
    scene = textured((500, 640), seed=3)
    t = SensorTiming.from_readout_fraction(H, W, 1.0, 30.0)
    cam = RotatingCamera((5.0, 10.0, 30.0), 300.0)
    rs = render_frame(scene, cam, frame_time_s=0.0, row_time_s=t.row_time_s, size=(W, H))
    gs = render_frame(scene, cam, frame_time_s=119.5 * t.row_time_s, row_time_s=0.0, size=(W, H))
    inner = (slice(16, -16), slice(16, -16))
    assert psnr(exact_correction(rs, cam, 0.0, t)[inner], gs[inner]) > psnr(rs[inner], gs[inner]) + 15


def test_bad_rates_are_refused():
    with pytest.raises(InputError, match="three finite rates"):
        RotatingCamera((1.0, 2.0), 300.0)
    with pytest.raises(InputError, match="focal length"):
        RotatingCamera((1.0, 2.0, 3.0), -1.0)


def test_simulate_turns_the_camera_through_a_lens_profile(tmp_path, capsys):
    """rsfix simulate --rotation with --lens renders through the profile's fisheye (scaled to the output), the
    frames RotatingCamera gives with its focal length and k1..k4; --fov or --lens, one of them."""
    import json

    from rsfix._cli.main import main
    from rsfix.image.io import read_image, write_image
    from rsfix.lens import read_lens
    from rsfix.sim.simulate import render_clip

    profile = tmp_path / "gopro.json"
    profile.write_text(json.dumps({"calib_dimension": {"w": 1920, "h": 1080}, "fisheye_params": {
        "camera_matrix": [[879.574, 0, 953.486], [0, 879.948, 538.389], [0, 0, 1]],
        "distortion_coeffs": [0.0460807, 0.0463912, -0.0572097, 0.0280224]}}))
    photo = tmp_path / "scene.png"
    write_image(photo, textured((400, 640), seed=5))
    base = ["simulate", str(photo), "--rotation", "0,20,10", "--fps", "30", "--readout-ms", "25", "--frames", "2",
            "--size", "320x180"]
    assert main(base + ["-o", str(tmp_path / "fish_%d.png"), "--lens", str(profile)]) == 0
    lens = read_lens(profile).scaled(320, 180)
    cam = RotatingCamera((0.0, 20.0, 10.0), lens.fx, fisheye=lens.k)
    t = SensorTiming.from_readout_ms(180, 320, 25.0, fps=30.0)
    want = [rs for rs, _ in render_clip(read_image(photo), cam, t, 2)]
    for i in range(2):
        np.testing.assert_array_equal(read_image(tmp_path / f"fish_{i}.png"), want[i])
    assert main(base + ["-o", str(tmp_path / "pin_%d.png"), "--fov", "117"]) == 0
    assert not np.array_equal(read_image(tmp_path / "pin_1.png"), want[1])
    capsys.readouterr()
    assert main(base + ["-o", str(tmp_path / "x_%d.png"), "--fov", "117", "--lens", str(profile)]) == 1
    assert main(base + ["-o", str(tmp_path / "y_%d.png")]) == 1
    assert "--fov DEG (a pinhole) or --lens FILE" in capsys.readouterr().err
