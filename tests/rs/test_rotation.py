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


def _wide_pairs(n: int, windows: int, seed: int):
    """``n`` pairs' free fits (growth terms free) of a 116-degree pinhole's windows turning at 20-30 px/s at the
    centre, 1 px/s of noise: what a short clip of a wide lens gives."""
    rng = np.random.default_rng(seed)
    focal = focal_from_fov(W, 116.0)
    fits = []
    for _ in range(n):
        p = rng.uniform([-150, -110], [150, 110], (windows, 2))
        u, v = rotation_flow(p[:, 0], p[:, 1], (26.0, -14.0, 0.35), focal)
        vel = np.column_stack([u, v]) + rng.normal(0.0, 1.0, (windows, 2))
        fits.append(fit_rotation(p, vel, (0.0, 0.0), growth=True))
    return focal, fits


def test_a_wide_lens_is_known_from_three_pairs_and_a_fit_without_growth_says_nothing_of_it():
    """Issue #33: a 116-degree lens turning slowly (1 px per pair at the centre) on a short clip.  Each pair's growth
    stands 8-10 standard errors clear, so three pairs tell the focal length (Student's t at the 0.5 % of the
    six-pair test; before, six were needed: the first frames of a 12-frame clip went without it); and a pair whose
    few agreeing windows (seven) could not fit the growth is not counted as no growth (before, three such among
    nine pairs pulled the focal length from 99 to 121 px)."""
    focal, fits = _wide_pairs(3, 16, seed=5)
    est = FocalEstimate(W)
    for fit in fits[:2]:
        est.add(fit, 1 / 24)
    assert est.focal_px is None  # two pairs: too few to judge their scatter
    est.add(fits[2], 1 / 24)
    assert est.focal_px == pytest.approx(focal, rel=0.03)
    _, sparse = _wide_pairs(3, 7, seed=6)
    assert not any(f.growth_fitted for f in sparse)
    for fit in sparse:
        est.add(fit, 1 / 24)
    assert est.focal_px == pytest.approx(focal, rel=0.03)


def test_three_pairs_of_a_translating_camera_give_no_focal_length():
    """The fewer pairs the growth is judged over, the further clear of its scatter it must stand: three pairs of a
    translation whose windows' noise happens to give a small growth of one sign do not make a lens."""
    rng = np.random.default_rng(7)
    for trial in range(20):
        est = FocalEstimate(W)
        for _ in range(3):
            p = rng.uniform([-150, -110], [150, 110], (16, 2))
            vel = np.array([300.0, -100.0]) + rng.normal(0.0, 1.0, (16, 2))
            est.add(fit_rotation(p, vel, (0.0, 0.0), growth=True), 1 / 30)
        assert est.focal_px is None, trial


def test_a_wide_lens_pairs_velocity_at_the_centre(photo):
    """A 112-degree pinhole panning (32 px/s at the centre, the windows near the edges twice as fast): the pair's
    velocity at the centre is the fitted field's there, moved by the voters' residual (measured: within 2 %).
    Before, the vote's median and the field's median over the voters fell on different windows: 19 % off."""
    import cv2

    from rsfix.image.luma import luma_u8
    from rsfix.motion.detector import estimate_motion
    from rsfix.rs.rotation import window_rotation
    from rsfix.rs.scaler import exact_velocity
    from rsfix.sim.simulate import render_clip

    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    cam = RotatingCamera((-3.0, -17.0, 3.0), focal_from_fov(W, 112.0))
    (a, _), (b, _) = render_clip(cv2.resize(photo, (760, 640), interpolation=cv2.INTER_CUBIC), cam, t, 2)
    est = estimate_motion(luma_u8(a), luma_u8(b))
    fit, offset = window_rotation(est, 1 / F, t.row_time_s, (W, H), cam.focal_px)
    centred = exact_velocity(est.global_px, 1 / F, t.row_time_s) + offset
    rx, ry, _ = cam.flow_rotation
    assert np.hypot(*(centred - (rx, ry))) < 0.03 * np.hypot(rx, ry), (centred, (rx, ry))


def test_the_vote_of_a_frame_measured_whole_is_its_centres():
    """An estimate with no window (the whole frame's middle measured, ``motion.whole``) has no voters to move the
    vote to the centre with: the vote is the centre's (it used to be a mean of nothing: NaN and a warning)."""
    import warnings
    from types import SimpleNamespace

    from rsfix.rs.rotation import vote_at_centre

    est = SimpleNamespace(voted=None, valid=np.zeros(16, bool), windows=np.zeros((16, 4)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = vote_at_centre(est, (120.0, -30.0), (320, 240), 300.0)
    assert np.array_equal(got, [120.0, -30.0])
