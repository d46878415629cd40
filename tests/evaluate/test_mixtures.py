"""Homography mixtures (rsfix.evaluate.mixtures) against exact rolling-shutter simulation."""

import numpy as np
import pytest

from helpers import textured
from rsfix import InputError, MotionPath, SensorTiming
from rsfix.lens import focal_from_fov
from rsfix.evaluate.mixtures import (
    HomographyMixture, correct_with_mixtures, fit_mixture, mixture_between, mixture_maps, track_points,
)
from rsfix.rs.model import RollingShutterModel
from rsfix.evaluate.metrics import psnr
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import exact_correction, render_clip, render_frame

W, H, F = 320, 240, 30.0


@pytest.fixture(scope="module")
def scene():
    return textured((620, 760), seed=7, sigma=1.2)


def _true_displacement(path: MotionPath, t: SensorTiming, k: int, x, y):
    """Where content at (x, y) of RS frame k is in frame k+1 (a fixed point in the row that sees it), less (x, y)."""
    t1 = k / F + y * t.row_time_s
    p1 = path.position(t1)
    yb = y.copy()
    for _ in range(20):
        p2 = path.position((k + 1) / F + yb * t.row_time_s)
        yb = y + p2[..., 1] - p1[..., 1]
    return p2[..., 0] - p1[..., 0], yb - y


def test_the_mixture_reproduces_each_rows_displacement_under_vibration(scene):
    """A 10 Hz vibration (readout 0.8) moves each row by its own amount between frames (here the rows'
    displacements spread over 5.5 px in x, 3.7 in y): the fitted mixture's per-row displacement is within 0.25 px
    RMS and 0.8 px at worst of the truth (measured 0.15 and 0.52), a single homography (one block) over 0.35 px RMS
    (0.44) and at least twice the mixture's."""
    t = SensorTiming.from_readout_fraction(H, W, 0.8, F)
    path = MotionPath.shake((10.0,), (3.0,), 4, F, pan_px_s=(120.0, 40.0), seed=1)
    rs = [p[0] for p in render_clip(scene, path, t, 3)]
    gx, gy = np.meshgrid(np.linspace(30, W - 30, 9), np.linspace(12, H - 12, 25))
    tx, ty = _true_displacement(path, t, 1, gx, gy)
    assert np.ptp(tx) > 4.0 and np.ptp(ty) > 3.0  # the rows do move differently
    pa, pb = track_points(rs[1], rs[2])
    errs = {}
    for blocks in (10, 1):
        fit = fit_mixture(pa, pb, (H, W), blocks=blocks)
        assert fit
        dx, dy = fit.mixture.displacement(gx, gy)
        e = np.hypot(dx - tx, dy - ty)
        errs[blocks] = (float(np.sqrt(np.mean(e ** 2))), float(e.max()))
    assert errs[10][0] < 0.25 and errs[10][1] < 0.8, errs
    assert errs[1][0] > 0.35 and errs[1][0] > 2 * errs[10][0], errs


def test_a_steady_pan_mixture_corrects_as_the_affine_model():
    """Every block translating by D is a steady velocity ``v = D / (1 + D_y tau)`` (px per frame period): the
    mixture's map is the global model's affine within 0.01 px, from either neighbour."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    d = np.array([-9.0, 2.5])
    tau = 0.9 / H
    for j in (1, -1):
        hom = np.tile(np.eye(3), (10, 1, 1))
        hom[:, :2, 2] = j * d
        mx, my = mixture_maps([(HomographyMixture(hom, H), j)], (H, W), 0.9)
        v = j * d / (j + j * d[1] * tau) * F  # px/s
        a = RollingShutterModel(v[0], v[1], t.row_time_s, (H - 1) / 2.0).affine()
        gx, gy = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
        assert np.abs(mx - (a[0, 0] * gx + a[0, 1] * gy + a[0, 2])).max() < 1e-2
        assert np.abs(my - (a[1, 0] * gx + a[1, 1] * gy + a[1, 2])).max() < 1e-2


@pytest.mark.parametrize("rate", [(0.0, 0.0, 30.0), (10.0, 15.0, 25.0)])
def test_a_turning_camera_is_corrected_almost_as_the_exact_correction(scene, rate):
    """A camera turning (roll; three axes) through a 70-degree pinhole, readout 0.9: the mixtures to both
    neighbours with the known readout come within 0.5 dB of the exact correction, which gains over 10 dB."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    cam = RotatingCamera(rate, focal_from_fov(W, 70.0))
    pairs = list(render_clip(scene, cam, t, 3))
    rs = [p[0] for p in pairs]
    mixes = [(mixture_between(rs[1], rs[0]).mixture, -1), (mixture_between(rs[1], rs[2]).mixture, 1)]
    m = np.zeros((H, W), bool)
    m[16:-16, 16:-16] = True
    gs = pairs[1][1]
    raw = psnr(rs[1], gs, mask=m)
    exact = psnr(exact_correction(rs[1], cam, 1 / F, t), gs, mask=m)
    got = psnr(correct_with_mixtures(rs[1], mixes, 0.9), gs, mask=m)
    assert exact - raw > 10.0
    assert got > exact - 0.5, (raw, got, exact)


def test_without_the_readout_a_short_readout_is_overcorrected(scene):
    """The mixture holds no readout: a pan read in half the frame period, corrected as if the readout filled it
    ("calibration-free"), is over 3 dB worse than with the readout given (which is within 0.5 dB of exact)."""
    t = SensorTiming.from_readout_fraction(H, W, 0.5, F)
    path = MotionPath.constant((-400.0, 90.0))
    pairs = list(render_clip(scene, path, t, 2))
    fit = mixture_between(pairs[1][0], pairs[0][0])
    m = np.zeros((H, W), bool)
    m[16:-16, 16:-16] = True
    gs = pairs[1][1]
    known = psnr(correct_with_mixtures(pairs[1][0], [(fit.mixture, -1)], 0.5), gs, mask=m)
    blind = psnr(correct_with_mixtures(pairs[1][0], [(fit.mixture, -1)], 1.0), gs, mask=m)
    exact = psnr(exact_correction(pairs[1][0], path, 1 / F, t), gs, mask=m)
    assert known > exact - 0.5
    assert blind < known - 3.0, (blind, known)


def test_jello_is_corrected_as_far_as_the_motion_between_frames_shows_it(scene):
    """Readout 0.6 given, both neighbours: under hand-held shake (2-6 Hz) the mixtures take over 80 % of the exact
    correction's gain (measured 91 %); under the 10 Hz vibration whose per-row displacements the first test
    fits within 0.25 px, under 50 % (measured 35 %).  Not the fit: a row's displacement to a neighbour is its
    velocity averaged over a frame period, and the two neighbours' mean its average over the two periods around
    the row's instant, which keeps sin(2 pi / 3) / (2 pi / 3) = 41 % of a 10 Hz tone at 30 fps
    (``docs/mixtures.md``)."""
    t = SensorTiming.from_readout_fraction(H, W, 0.6, F)
    m = np.zeros((H, W), bool)
    m[16:-16, 16:-16] = True
    share = {}
    for name, freqs, amps, seed in (("hand", (2.0, 3.5, 6.0), (4.0, 3.0, 2.0), 0), ("vib", (10.0,), (3.0,), 1)):
        path = MotionPath.shake(freqs, amps, 4, F, pan_px_s=(120.0, 40.0), seed=seed)
        pairs = list(render_clip(scene, path, t, 3))
        rs, gs = [p[0] for p in pairs], pairs[1][1]
        mixes = [(mixture_between(rs[1], rs[0]).mixture, -1), (mixture_between(rs[1], rs[2]).mixture, 1)]
        raw = psnr(rs[1], gs, mask=m)
        exact = psnr(exact_correction(rs[1], path, 1 / F, t), gs, mask=m)
        share[name] = (psnr(correct_with_mixtures(rs[1], mixes, 0.6), gs, mask=m) - raw) / (exact - raw)
    assert share["hand"] > 0.8 and share["vib"] < 0.5, share


def test_failures_say_why(scene):
    fit = fit_mixture(np.zeros((5, 2)), np.zeros((5, 2)), (H, W))
    assert not fit and "too few" in fit.reason
    flat = np.full((H, W, 3), 128, np.uint8)
    assert not mixture_between(flat, flat)
    with pytest.raises(InputError, match="mode"):
        fit_mixture(np.zeros((40, 2)), np.zeros((40, 2)), (H, W), mode="full")
    with pytest.raises(InputError):
        mixture_maps([], (H, W))
    frame = render_frame(scene, MotionPath.constant((0.0, 0.0)), frame_time_s=0.0, row_time_s=0.0, size=(W, H))
    with pytest.raises(InputError):
        mixture_maps([(HomographyMixture(np.tile(np.eye(3), (10, 1, 1)), H), 2)], frame.shape[:2])
    with pytest.raises(InputError, match="rows"):
        mixture_maps([(HomographyMixture(np.tile(np.eye(3), (10, 1, 1)), H + 1), 1)], frame.shape[:2])
