"""Rotation (issue #20): clips of a turning camera corrected by the default command, against exact truth."""

import json

import cv2
import numpy as np
import pytest

from rsfix import CorrectionSettings, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.lens import focal_from_fov
from rsfix.image.io import read_image, write_image
from rsfix.evaluate.metrics import psnr
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import exact_correction, render_clip
from rsfix.lens import Lens
from rsfix.options import WarpOptions
from rsfix.still import Preview, correct_still

F, N, W, H = 30.0, 8, 320, 240


@pytest.fixture(scope="module")
def scene(photo):
    return cv2.resize(photo, (760, 640), interpolation=cv2.INTER_CUBIC)


def _run(tmp_path, scene, path, settings=CorrectionSettings(), frames: int = N):
    """(uncorrected, exact, ours) mean PSNR over the clip of ``frames``, and the frames' models."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    pairs = list(render_clip(scene, path, t, frames))
    src, out = tmp_path / "in", tmp_path / "out"
    src.mkdir(exist_ok=True)
    for k, (rs, _) in enumerate(pairs):
        write_image(src / f"{k:03d}.png", rs, replace=True)
    m = np.zeros((H, W), bool)
    m[20:-20, 20:-20] = True
    raw = np.mean([psnr(rs, gs, mask=m) for rs, gs in pairs])
    exact = np.mean([psnr(exact_correction(rs, path, k / F, t), gs, mask=m) for k, (rs, gs) in enumerate(pairs)])
    result = correct_video(src, out, TimingSpec(readout_fraction=0.9, fps=F), settings, force=True)
    ours = np.mean([psnr(read_image(out / f"{k:06d}.png"), gs, mask=m) for k, (_, gs) in enumerate(pairs)])
    return raw, exact, ours, [f.corrected_by for f in result.motions]


def _default_and(tmp_path, scene, path, settings, frames: int = 16):
    """:func:`_run` with the default settings and with ``settings``: (raw, exact, default, its models, other, its
    models)."""
    raw, exact, default, models = _run(tmp_path, scene, path, frames=frames)
    (tmp_path / "other").mkdir()
    _, _, other, other_models = _run(tmp_path / "other", scene, path, settings, frames=frames)
    return raw, exact, default, models, other, other_models


@pytest.mark.parametrize("rate,fov", [((0.0, 0.0, 30.0), 60.0), ((8.0, 20.0, 0.0), 90.0), ((10.0, 15.0, 25.0), 60.0)])
def test_a_turning_camera_gets_most_of_the_exact_gain(tmp_path, scene, rate, fov):
    """Roll, yaw + pitch through a 90-degree lens (focal length estimated from the pans), all three axes:
    the default command reaches at least 85 % of the exact correction's gain."""
    raw, exact, ours, models = _run(tmp_path, scene, RotatingCamera(rate, focal_from_fov(W, fov)))
    assert (ours - raw) / (exact - raw) >= 0.85
    if rate[2]:
        assert set(models) <= {"rotation", "path"}  # a roll needs the rotation field or the turning path


def test_a_pan_stays_the_translation_model(tmp_path, scene):
    raw, exact, ours, models = _run(tmp_path, scene, MotionPath.constant((-250.0, 50.0)))
    assert set(models) == {"constant"}
    assert (ours - raw) / (exact - raw) >= 0.95


def test_a_still_with_roll_is_corrected_from_its_preview(scene):
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    cam = RotatingCamera((0.0, 0.0, 30.0), focal_from_fov(W, 60.0))
    f0, f1 = render_clip(scene, cam, t, 2)
    gs = f1[1]
    m = np.zeros((H, W), bool)
    m[20:-20, 20:-20] = True
    got = correct_still(f1[0], TimingSpec(readout_fraction=0.9, fps=F), preview=Preview(f0[0], f1[0]))
    assert got.rotation is not None and np.degrees(got.rotation.roll_rad_s) == pytest.approx(30.0, abs=2.0)
    assert psnr(got.image, gs, mask=m) > psnr(f1[0], gs, mask=m) + 8.0
    assert json.dumps(got.to_json())  # the rotation is in the --json document


def test_a_fisheye_lens_is_corrected_in_its_own_geometry(tmp_path, scene):
    """A GoPro-like wide lens (117 degrees) turning: with the lens the default reaches 95 % of the exact gain,
    and more than the pinhole's rotation field does without it (at 320x240 the gap is small: 0.15 dB when the
    pinhole's focal length was not estimated; since the focal estimate takes a growth that stands 4 standard
    errors clear on fewer pans, the pinhole reaches 44.70 dB and the lens leads by 0.06 dB;
    ``benchmarks/bench_rotation.py`` measures 99-100 % against 87-91 % at 640x360).

    Sampled bilinearly, as the exact correction (``exact_correction``) is: through the default cubic-clamped
    kernel both corrections gain 3.6-3.8 dB (48.36 / 48.40 dB, 136 % of the bilinear exact gain) and at this
    size the lens's 0.15 dB is no longer seen (-0.04 dB; docs/sharpness.md)."""
    k = (0.0460807, 0.0463912, -0.0572097, 0.0280224)
    fx = 879.574 * W / 1920
    lens = Lens(fx, fx, (W - 1) / 2, (H - 1) / 2, k, W, H)
    cam = RotatingCamera((8.0, 15.0, 20.0), fx, fisheye=k)
    linear = WarpOptions("linear")
    raw, exact, with_lens, models = _run(tmp_path, scene, cam, CorrectionSettings(lens=lens, warp=linear))
    assert set(models) == {"rotation"}
    assert (with_lens - raw) / (exact - raw) >= 0.95
    (tmp_path / "pinhole").mkdir()
    _, _, without, _ = _run(tmp_path / "pinhole", scene, cam, CorrectionSettings(warp=linear))
    assert with_lens > without, (with_lens, without)


def test_a_rolling_vibration_is_followed_within_frames(tmp_path, photo):
    """Jello in roll (1.5 degrees at 8 Hz, readout 0.8): the path turns with the bands' halves, so the default
    gets 96 % of the exact gain here where one motion per frame gets about half (target 85 %).  Before the
    bands kept their points under a roll, every band that turned by more than 1.3 degrees was dropped (70 %),
    and the windows' vote, off the centre under the roll, sent 4 of 16 frames back to one motion."""
    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    cam = RotatingCamera((0.0, 8.0, 0.0), focal_from_fov(W, 70.0), shake=((8.0, (0.0, 0.0, 1.5), 0.3),))
    constant_only = CorrectionSettings(trajectory="constant")
    raw, exact, ours, models, constant, _ = _default_and(tmp_path, scene, cam, constant_only)
    assert set(models) == {"path"}
    assert (ours - raw) / (exact - raw) >= 0.9
    assert ours > constant + 1.0, (ours, constant)


def test_a_strong_translation_vibration_shows_no_roll(photo):
    """A 5 Hz vibration of 300 px/s gave two isolated pairs false rolls of 20 and -23 deg/s (they pass the shear
    and significance tests); a pair's roll counts only where a neighbouring pair shows one too."""
    from helpers import FPS, vibration
    from rsfix.image.luma import luma_u8
    from rsfix.video.temporal import MotionTracker

    t = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)
    tracker, motions = MotionTracker(t.row_time_s), []
    for k, (rs, _) in enumerate(render_clip(photo, vibration(5.0, 300.0, frames=10), t, 10)):
        motions += tracker.push(k / FPS, luma_u8(rs))
    motions += tracker.finish()
    assert all(m.roll_rad_s == 0.0 for m in motions)


def test_a_tilting_vibration_with_the_lens_known_grows_off_centre(tmp_path, photo):
    """Jello in pan and tilt (8 Hz, readout 0.9): with the field of view given the path grows off-centre as the
    pinhole's (a row's vertical motion 1 + lever^2 / f^2 of the centre's): here 87 -> 90 % of the exact gain
    (bench_rotation.py at readout 0.8: 88 -> 91 %, hand-held on three axes 89 -> 95 %); without it, as before."""
    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    cam = RotatingCamera((0.0, 8.0, 0.0), focal_from_fov(W, 70.0), shake=((8.0, (0.5, 0.6, 0.0), 0.3),))
    raw, exact, plain, _, lens, models = _default_and(tmp_path, scene, cam, CorrectionSettings(hfov_deg=70.0))
    assert set(models) == {"path"}
    assert (lens - raw) / (exact - raw) >= (plain - raw) / (exact - raw) + 0.02, (raw, plain, lens, exact)


def test_hand_held_jello_takes_the_focal_length_estimated_from_the_pans(tmp_path, photo, monkeypatch):
    """Hand-held on three axes (2-6 Hz, readout 0.9), no field of view given: the path grows as the pinhole the
    tracker estimates from the pans (measured: 88 -> 92 % of the exact gain here; bench_rotation.py at readout
    0.8: 89 -> 92 %)."""
    import rsfix.video.jello as jello

    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    cam = RotatingCamera((2.0, 8.0, 5.0), focal_from_fov(W, 70.0),
                         shake=((2.0, (0.8, 1.0, 1.0), 0.3), (3.5, (0.5, 0.6, 0.8), 1.0), (6.0, (0.3, 0.3, 0.5), 2.0)))
    raw, exact, est, models = _run(tmp_path, scene, cam, frames=16)
    monkeypatch.setattr(jello.PathTracker, "_estimated_focal", lambda self: None)
    (tmp_path / "n").mkdir()
    _, _, none, _ = _run(tmp_path / "n", scene, cam, frames=16)
    assert "path" in models
    assert (est - raw) / (exact - raw) >= (none - raw) / (exact - raw) + 0.02, (raw, none, est, exact)


def test_a_wide_lens_on_a_short_clip_is_corrected_from_its_first_frame(scene):
    """Issue #33: a 116-degree pinhole turning on three axes, 12 frames, no field of view given.  Every frame reaches
    90 % of the exact correction's gain (measured: 97-100 %), the first ones too: the focal length is known from
    the third pair, the frames the path still holds take it, and each pair's velocity is chosen and fitted with the
    focal length known when its frame is corrected (before, frames 0-1 went without it, at 70-74 %)."""
    from rsfix.video.corrector import Corrector

    cam = RotatingCamera((-8.0, -15.0, 20.0), focal_from_fov(W, 116.0))
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    pairs = list(render_clip(scene, cam, t, 12))
    c = Corrector(TimingSpec(readout_fraction=0.9, fps=F), CorrectionSettings(warp=WarpOptions("linear")))
    out = [o for rs, _ in pairs for o in c.push(rs)] + c.finish()
    m = np.zeros((H, W), bool)
    m[20:-20, 20:-20] = True
    shares = []
    for k, ((rs, gs), o) in enumerate(zip(pairs, out)):
        raw = psnr(rs, gs, mask=m)
        shares.append((psnr(o.image, gs, mask=m) - raw) / (psnr(exact_correction(rs, cam, k / F, t), gs, mask=m) - raw))
    assert min(shares) >= 0.9, np.round(shares, 3)
    assert all(o.motion.focal_px == pytest.approx(cam.focal_px, rel=0.1) for o in out)


def test_a_wide_lenss_fast_turn_on_a_short_clip_keeps_every_window():
    """Issue #33: a 106-degree pinhole turning on three axes (yaw 29 deg/s), 12 frames at 25 fps, readout 0.5, no
    field of view given.  The windows at the edges move up to twice as fast as those at the centre; the consensus
    by a similarity field split them and, in video, preferred the 5 edge windows over the 11 central ones (fresh case
    5177 of the harness: 72 % of the exact gain).  Grouped by a turning pinhole's field, each pair keeps (nearly)
    every window and the clip reaches 85 % of the exact correction's gain (measured: 99 %; main before: 69 %)."""
    from helpers import octave_texture
    from rsfix.image.sampling import remap_image
    from rsfix.video.corrector import Corrector

    fps, readout = 25.0, 0.5
    big = octave_texture(1200, seed=3)
    cam = RotatingCamera((-8.7, -29.1, 23.0), focal_from_fov(W, 106.0))
    t = SensorTiming.from_readout_fraction(H, W, readout, fps)
    pairs = list(render_clip(big, cam, t, 12))
    c = Corrector(TimingSpec(readout_fraction=readout, fps=fps), CorrectionSettings())
    out = [o for k, (rs, _) in enumerate(pairs) for o in c.push(rs, k / fps)] + c.finish()
    m = np.zeros((H, W), bool)
    m[30:-30, 40:-40] = True
    raw = np.mean([psnr(rs, gs, mask=m) for rs, gs in pairs])
    exact = np.mean([psnr(remap_image(rs, *cam.correction_maps(k / fps, t, (H - 1) / 2), interp=WarpOptions().interp),
                          gs, mask=m) for k, (rs, gs) in enumerate(pairs)])  # the same kernel as the default's
    ours = np.mean([psnr(o.image, gs, mask=m) for o, (_, gs) in zip(out, pairs)])
    assert (ours - raw) / (exact - raw) >= 0.85, (raw, ours, exact)
