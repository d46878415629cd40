"""The global model's rotation field (rsfix.rs.rotation) against the exact rotating-camera simulator."""

import numpy as np
import pytest

from helpers import textured
from rsfix import SensorTiming
from rsfix.lens import focal_from_fov
from rsfix.image.sampling import remap_image
from rsfix.rs.model import RollingShutterModel
from rsfix.rs.rotation import FocalEstimate, RotationMotion, fit_rotation, rotation_flow
from rsfix.evaluate.metrics import psnr
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import exact_correction, render_frame

W, H, F = 320, 240, 30.0


@pytest.fixture(scope="module")
def scene():
    return textured((620, 760), seed=4, sigma=1.2)


def _grid(h=H, w=W):
    return np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))


def test_without_roll_or_lens_it_is_the_affine_model():
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    m = RotationMotion((300.0, -120.0), 0.0, None, t.row_time_s, 119.5, (159.5, 119.5))
    mx, my = m.plane_maps((H, W))
    a = RollingShutterModel(300.0, -120.0, t.row_time_s, 119.5).affine()
    gx, gy = _grid()
    assert np.abs(mx - (a[0, 0] * gx + a[0, 1] * gy + a[0, 2])).max() < 1e-3
    assert np.abs(my - (a[1, 0] * gx + a[1, 1] * gy + a[1, 2])).max() < 1e-3
    assert m.effect_px(W, H) == pytest.approx(0.0, abs=1e-9)


def test_maps_on_a_grid_match_the_field_at_every_pixel_and_plane():
    """The map is built on a grid and interpolated: within 0.01 px of the formula, chroma and zoom included."""
    t = SensorTiming.from_readout_fraction(H, W, 1.0, F)
    m = RotationMotion((200.0, 80.0), 0.6, 250.0, t.row_time_s, 119.5, (159.5, 119.5))
    framing = np.array([[1 / 1.1, 0, 14.0], [0, 1 / 1.1, 11.0], [0, 0, 1]])
    mx, my = m.plane_maps((H, W), framing=framing)
    gx, gy = _grid()
    qx, qy = m.source_points(framing[0, 0] * gx + framing[0, 2], framing[1, 1] * gy + framing[1, 2])
    assert max(np.abs(mx - qx).max(), np.abs(my - qy).max()) < 1e-2
    cx, cy = m.plane_maps((H // 2, W // 2), (2, 2))
    hx, hy = _grid(H // 2, W // 2)
    qx, qy = m.source_points(2 * hx + 0.5, 2 * hy + 0.5)
    assert max(np.abs(cx - (qx - 0.5) / 2).max(), np.abs(cy - (qy - 0.5) / 2).max()) < 1e-2


@pytest.mark.parametrize("rate", [(0.0, 0.0, 30.0), (8.0, 20.0, 0.0), (10.0, 15.0, 25.0)])
def test_the_true_rotation_corrects_as_well_as_the_exact_correction(scene, rate):
    """With the camera's true rates and focal length, the one-map correction is within 1 dB of the exact one
    (a fixed point per pixel through the rotations) and gains at least 8 dB."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    cam = RotatingCamera(rate, focal_from_fov(W, 70.0))
    rs = render_frame(scene, cam, frame_time_s=1 / F, row_time_s=t.row_time_s, size=(W, H))
    gs = render_frame(scene, cam, frame_time_s=1 / F + 119.5 * t.row_time_s, row_time_s=0.0, size=(W, H))
    rx, ry, rr = cam.flow_rotation
    m = RotationMotion((rx, ry), rr, cam.focal_px, t.row_time_s, 119.5, (159.5, 119.5))
    inner = (slice(16, -16), slice(16, -16))
    ours = psnr(remap_image(rs, *m.plane_maps((H, W)))[inner], gs[inner])
    exact = psnr(exact_correction(rs, cam, 1 / F, t)[inner], gs[inner])
    assert ours > exact - 1.0
    assert ours > psnr(rs[inner], gs[inner]) + 8.0


def test_fit_recovers_a_rotation_and_the_lens_growth():
    rng = np.random.default_rng(0)
    p = rng.uniform(-150, 150, (16, 2))
    rot, focal = (-120.0, 45.0, 0.4), 300.0
    u, v = rotation_flow(p[:, 0], p[:, 1], rot, focal)
    vel = np.column_stack([u, v]) + 2.0 * np.column_stack([p[:, 0], p[:, 1]]) / 150  # plus an expansion
    fit = fit_rotation(p + 160.0, vel, (160.0, 160.0), focal)
    assert np.allclose(fit.rotation, rot, atol=1e-6)
    free = fit_rotation(p + 160.0, vel, (160.0, 160.0), growth=True)
    assert np.allclose(free.rotation, rot, atol=1e-6)
    est = FocalEstimate(320)
    est.add(free, 1 / 30)
    assert est.focal_px is None  # 4 px of pan: too little to tell
    for _ in range(5):
        est.add(free, 1 / 30)
    assert est.focal_px == pytest.approx(focal, rel=1e-6)


def test_no_focal_length_from_a_translating_camera():
    p = np.random.default_rng(1).uniform(-150, 150, (16, 2))
    vel = np.tile([300.0, -100.0], (16, 1))
    est = FocalEstimate(320)
    for _ in range(10):
        est.add(fit_rotation(p, vel, (0.0, 0.0), growth=True), 1 / 30)
    assert est.focal_px is None
    assert fit_rotation(p[:3], vel[:3], (0.0, 0.0)) is None  # too few windows


def test_a_window_whose_match_failed_is_left_out_of_the_fit():
    """Seven agreeing windows of a 30 deg/s roll, one of them 3 px off (a failed match the consensus let in):
    the roll is still found within 1 %, where least squares alone is bent by more than 3 deg/s."""
    p = np.array([[-180, -120], [-60, -120], [60, -120], [60, -40], [-180, 40], [-60, 40], [-60, 120]], float)
    r = np.radians(30.0)
    u, v = rotation_flow(p[:, 0], p[:, 1], (0.0, 0.0, r), None)
    vel = np.column_stack([u, v])
    vel[2] += (82.0, 45.0)  # 2.7 and 1.5 px per frame at 30 fps
    fit = fit_rotation(p, vel, (0.0, 0.0))
    assert np.degrees(fit.rotation[2]) == pytest.approx(30.0, rel=0.01)
    cols = [rotation_flow(p[:, 0], p[:, 1], e, None) for e in np.eye(3)] + [(p[:, 0], p[:, 1])]
    a = np.stack([np.concatenate(c) for c in cols], axis=1)
    plain = np.linalg.lstsq(a, np.concatenate([vel[:, 0], vel[:, 1]]), rcond=None)[0]
    assert abs(np.degrees(plain[2]) - 30.0) > 3.0  # least squares alone is bent
