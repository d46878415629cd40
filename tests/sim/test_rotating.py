"""The rotating-camera simulator: its sign convention and its exact correction."""

import cv2
import numpy as np
import pytest

from helpers import textured
from rsfix import SensorTiming
from rsfix.errors import InputError
from rsfix.sim.metrics import psnr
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
