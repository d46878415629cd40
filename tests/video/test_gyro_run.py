"""The correction along the gyro (rsfix.path.orientation, rsfix.rs.oriented, rsfix.video.gyro_run) against the
exact truth of a simulated turning camera (rsfix.sim.rotating) and the log its IMU writes (rsfix.sim.gyro)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rsfix.evaluate.metrics import psnr
from rsfix.evaluate.steadiness import clip_motion, shake_above
from rsfix.gyro.sync import AXIS_MAPPINGS, synchronise
from rsfix.image.luma import luma_u8
from rsfix.lens import Lens, fov_from_focal
from rsfix.options import CorrectionSettings
from rsfix.path.orientation import CameraOrientation
from rsfix.rs.oriented import Optics, oriented_rows
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, body_rates, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.timing import SensorTiming, TimingSpec
from rsfix.video.corrector import Corrector

W, H, F = 320, 240, 30.0
SHAKE = ((3.1, (0.6, -0.5, 0.4), 0.3), (5.7, (0.3, 0.4, -0.3), 1.1), (8.9, (-0.2, 0.2, 0.3), 2.0))


@pytest.fixture(scope="module")
def scene():
    return cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)


def _exact_orientation(cam, rate_hz=1000.0) -> CameraOrientation:
    t = np.arange(-0.5, 2.5, 1 / rate_hz)
    return CameraOrientation.from_rates(t, body_rates(cam, t))


def test_the_orientation_integrates_the_body_rates():
    """Turns between instants from the integrated rates agree with the camera's own orientation (1e-5 rad)."""
    cam = RotatingCamera((10.0, -20.0, 15.0), 250.0, shake=SHAKE)
    o = _exact_orientation(cam)
    t = np.array([0.1, 0.37, 0.9, 1.6])
    got = np.einsum("ji,njk->nik", o.rotations([0.0])[0], o.rotations(t))
    want = np.einsum("ji,njk->nik", cam._rotations([0.0])[0], cam._rotations(t))
    assert np.abs(got - want).max() < 1e-5
    np.testing.assert_allclose(o.rate_at(0.5, 1e-4), body_rates(cam, [0.5])[0], atol=2e-3)


@pytest.mark.parametrize("fisheye", [None, (0.05, -0.01, 0.002, 0.0)])
def test_each_row_along_the_orientation_is_the_exact_correction(fisheye):
    """The map of every pixel of a shaking, turning camera (pinhole and fisheye) is its exact correction's to
    0.02 px (the orientation from rates at 1 kHz)."""
    f = 250.0
    cam = RotatingCamera((10.0, -20.0, 15.0), f, fisheye=fisheye, shake=SHAKE)
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    o = _exact_orientation(cam)
    c = ((W - 1) / 2.0, (H - 1) / 2.0)
    lens = None if fisheye is None else Lens(f, f, c[0], c[1], fisheye, W, H)
    a = (H - 1) / 2.0
    x, y = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    for k in (0, 11):
        mx, my = cam.correction_maps(k / F, t, a)
        rows = oriented_rows(o, k / F, t.row_time_s, H, o.rotations([k / F + a * t.row_time_s])[0],
                             Optics(f, c, lens))
        qx, qy = rows.source_points(x, y)
        inside = np.isfinite(mx) & np.isfinite(qx)
        assert inside.mean() > 0.95
        assert np.abs(qx - mx)[inside].max() < 0.02 and np.abs(qy - my)[inside].max() < 0.02


def test_smoothing_keeps_a_steady_turn_and_removes_the_shake():
    """A Gaussian of 0.5 s keeps a steady turn (to 1e-4 rad, ends included) and takes the shake of 3-9 Hz out."""
    steady = _exact_orientation(RotatingCamera((5.0, -8.0, 3.0), 250.0))
    s = steady.smoothed(0.5)
    t = np.linspace(-0.4, 2.4, 29)
    turn = np.einsum("nji,njk->nik", steady.rotations(t), s.rotations(t))
    assert np.abs(turn - np.eye(3)).max() < 1e-4
    shaky = _exact_orientation(RotatingCamera((5.0, -8.0, 3.0), 250.0, shake=SHAKE))

    def turns(o, dt=0.1):  # the turn over each 0.1 s: blind to where the orientation's reference lies
        return np.einsum("nji,njk->nik", o.rotations(t[:-4]), o.rotations(t[:-4] + dt))

    def off(a, b):
        return np.abs(turns(a) - turns(b)).max()

    assert off(shaky.smoothed(0.5), steady) < 0.1 * off(shaky, steady)


def _shaky_clip(scene, frames=45, drift=(0.0, 0.0)):
    f = 250.0
    cam = RotatingCamera((6.0, -9.0, 4.0), f, shake=SHAKE, drift_px_s=drift)
    t = SensorTiming.from_readout_fraction(H, W, 0.8, F)
    pairs = list(render_clip(scene, cam, t, frames))
    imu = ImuSetup(axes=tuple(map(tuple, AXIS_MAPPINGS[9])), offset_s=-0.061, rate_hz=400.0, noise_rad_s=0.01,
                   bias_rad_s=(0.01, -0.02, 0.005), jitter_s=1e-4)
    log = simulated_log(cam, -0.5, frames / F + 0.5, imu, seed=2)
    return cam, t, [p[0] for p in pairs], [p[1] for p in pairs], log


def _mean_psnr(frames, truths):
    m = np.zeros((H, W), bool)
    m[H // 8:-H // 8, W // 8:-W // 8] = True
    return float(np.mean([psnr(a, b, mask=m) for a, b in zip(frames, truths)]))


def _run(clip, spec, settings, velocity):
    c = Corrector(spec, settings, velocity=velocity)
    out = [o for k, f in enumerate(clip) for o in c.push(f, k / F)] + c.finish()
    return out


def test_a_shaking_camera_is_corrected_along_its_gyro_to_the_exact_gain(scene):
    """Axes, offset, bias, focal length and readout found by synchronisation; every frame corrected along the
    gyro (``corrected_by`` gyro) reaches 95 % of the exact per-pixel correction's PSNR gain (issue #35)."""
    cam, t, clip, truth, log = _shaky_clip(scene)
    s = synchronise([luma_u8(f) for f in clip], np.arange(len(clip)) / F, log)
    assert s.synced, s.reason
    settings = CorrectionSettings(hfov_deg=fov_from_focal(W, s.focal_px))
    out = _run(clip, TimingSpec(readout_fraction=s.readout_fraction, fps=F), settings,
               CameraOrientation.from_gyro(log, s))
    assert {o.motion.corrected_by for o in out} == {"gyro"} and len(out) == len(clip)
    share = _share(cam, t, clip, truth, [o.image for o in out])
    assert share > 0.95, share


def _share(cam, t, clip, truth, out) -> float:
    a = (H - 1) / 2.0
    exact = [cv2.remap(rs, *cam.correction_maps(k / F, t, a), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
             for k, rs in enumerate(clip)]
    base = _mean_psnr(clip, truth)
    return (_mean_psnr(out, truth) - base) / (_mean_psnr(exact, truth) - base)


def test_the_dense_model_on_the_gyro_corrects_what_the_gyro_cannot_see(scene):
    """The shaking camera also moving past the scene (400 px/s, which no gyro sees): synchronisation says the
    image motion is no bias a gyro could have, and the rates are taken as they are; along the gyro alone the
    frames keep the motion's skew, while the dense model on top of the gyro's rotation (``model="dense"``,
    ``corrected_by`` gyro+dense) corrects it too (issue #35's fusion)."""
    cam, t, clip, truth, log = _shaky_clip(scene, 24, drift=(-320.0, 240.0))
    s = synchronise([luma_u8(f) for f in clip], np.arange(len(clip)) / F, log)
    assert s.synced and not s.bias_plausible, (s.reason, s.bias_rad_s)
    spec, o = TimingSpec(readout_fraction=s.readout_fraction, fps=F), CameraOrientation.from_gyro(log, s)
    fov = fov_from_focal(W, s.focal_px)
    alone = _share(cam, t, clip, truth, [c.image for c in _run(clip, spec, CorrectionSettings(hfov_deg=fov), o)])
    fused = _run(clip, spec, CorrectionSettings(model="dense", hfov_deg=fov), o)
    assert {c.motion.corrected_by for c in fused} == {"gyro+dense"} and len(fused) == len(clip)
    share = _share(cam, t, clip, truth, [c.image for c in fused])
    assert share > 0.75 and share > alone + 0.3, (share, alone)


def test_stabilising_along_the_gyro_removes_the_shake(scene):
    """``stabilize`` with a gyro smooths its orientation: the clip's path above 2 Hz, measured on the output's
    bands with no truth (rsfix.evaluate.steadiness), falls by more than 90 % (issue #35); the bands agree."""
    cam, t, clip, truth, log = _shaky_clip(scene, 60)
    s = synchronise([luma_u8(f) for f in clip[:45]], np.arange(45) / F, log)
    settings = CorrectionSettings(hfov_deg=fov_from_focal(W, s.focal_px), stabilize=0.5, zoom=1.3)
    out = [o.image for o in _run(clip, TimingSpec(readout_fraction=s.readout_fraction, fps=F), settings,
                                 CameraOrientation.from_gyro(log, s))]
    before, after = clip_motion(clip), clip_motion(out)
    assert shake_above(after.displacement_px, F) < 0.1 * shake_above(before.displacement_px, F)
    assert after.median_spread_px < before.median_spread_px


def test_frames_the_gyro_does_not_cover_are_left_as_they_are(scene):
    """A log that ends early: the frames after it are not corrected (``corrected_by`` none), the rest are."""
    cam, t, clip, truth, log = _shaky_clip(scene, 20)
    s = synchronise([luma_u8(f) for f in clip], np.arange(20) / F, log)
    o = CameraOrientation.from_gyro(log, s)
    short = CameraOrientation(o.t_s[o.t_s < 0.4], o.quat[o.t_s < 0.4])
    out = _run(clip, TimingSpec(readout_fraction=0.8, fps=F), CorrectionSettings(hfov_deg=60.0), short)
    by = [o.motion.corrected_by for o in out]
    assert by[0] == "gyro" and by[-1] == "none" and np.array_equal(out[-1].image, clip[-1])


def test_the_horizon_lock_levels_every_instant_by_the_accelerometer(scene):
    """A log with the accelerometer's gravity (camera rolled 12 degrees and rolling on): the levelled orientation's
    up points straight up the picture at every instant (1e-3 rad), its pan and tilt kept; a log without an
    accelerometer says it cannot lock the horizon."""
    from dataclasses import replace

    from rsfix.errors import InputError
    from rsfix.gyro.read import GyroAxes, GyroLog
    from rsfix.gyro.sync import GyroSync

    cam = RotatingCamera((4.0, -6.0, 9.0), 250.0, shake=SHAKE)
    o = _exact_orientation(cam)
    r0 = cam._rotations([o.t_s[0]])[0]  # the orientation's reference: its first sample
    up_world = np.array([np.sin(np.radians(12)), -np.cos(np.radians(12)), 0.0])  # up, in the t = 0 view's axes
    accel = 9.81 * np.einsum("nji,j->ni", cam._rotations(o.t_s), up_world)  # specific force at rest: up
    accel += np.random.default_rng(0).normal(0, 0.5, accel.shape)
    axes = AXIS_MAPPINGS[5]
    log = GyroLog(o.t_s, body_rates(cam, o.t_s) @ axes, accel @ axes, GyroAxes.IMU, "simulated")
    sync = GyroSync(True, "", 0.0, 1e-4, axes, np.zeros(3), 250.0)
    got = CameraOrientation.from_gyro(log, sync)
    np.testing.assert_allclose(got.up, r0.T @ up_world, atol=5e-3)
    level = got.levelled()
    t = np.linspace(0.0, 2.0, 9)
    u = np.einsum("nji,j->ni", level.rotations(t), level.up)
    assert np.abs(u[:, 0]).max() < 1e-3 and (u[:, 1] < -0.9).all()
    view = np.einsum("nij,j->ni", got.rotations(t), [0.0, 0.0, 1.0])  # the optical axis is kept
    np.testing.assert_allclose(np.einsum("nij,j->ni", level.rotations(t), [0.0, 0.0, 1.0]), view, atol=1e-9)
    with pytest.raises(InputError, match="no accelerometer"):
        CameraOrientation.from_gyro(replace(log, accel_m_s2=None), sync).levelled()
    with pytest.raises(InputError, match="horizon lock"):
        Corrector(TimingSpec(readout_fraction=0.5, fps=F), CorrectionSettings(horizon_lock=True))


def test_a_sensor_read_bottom_to_top_is_corrected_along_its_gyro(scene, tmp_path, capsys):
    """The same camera's frames stored upside down (a sensor read bottom to top) with --scan bottom-to-top: the
    sync and the correction work on the frames turned to the scan direction, so the IMU's axes are found for it
    and every frame is corrected along the gyro, as well as the frames read top to bottom (measured: the same
    14.23 dB gained; asserted to 0.05 dB)."""
    import json

    from rsfix._cli.main import main
    from rsfix.image.io import read_image, write_image

    cam, t, clip, truth, log = _shaky_clip(scene, 36)
    csv = tmp_path / "imu.csv"
    csv.write_text("t,gx,gy,gz\n" + "\n".join(f"{a},{w[0]},{w[1]},{w[2]}" for a, w in zip(log.t_s, log.rate_rad_s)))
    gains = {}
    for scan, flip in (("top-to-bottom", False), ("bottom-to-top", True)):
        src, out = tmp_path / scan, tmp_path / f"{scan}-out"
        src.mkdir()
        for k, f in enumerate(clip):
            write_image(src / f"{k:03d}.png", f[::-1] if flip else f)
        assert main(["correct", str(src), "-o", str(out), "--fps", "30", "--gyro", str(csv), "--scan", scan,
                     "--readout-fraction", "0.8", "--json", "--quiet"]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["gyro"]["used"] and doc["frames_by_model"] == {"gyro": 36}, doc["gyro"]
        frames = [read_image(p) for p in sorted(out.iterdir())]
        frames = [f[::-1] for f in frames] if flip else frames
        gains[scan] = _mean_psnr(frames, truth) - _mean_psnr(clip, truth)
    assert gains["top-to-bottom"] > 3 and abs(gains["bottom-to-top"] - gains["top-to-bottom"]) < 0.05, gains
