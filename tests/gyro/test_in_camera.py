"""A camera that stabilises its own frames (GoPro HyperSmooth) and records per frame the orientations it used
(CORI/IORI: rsfix.gyro.in_camera), simulated with exact truth (rsfix.sim.stabilised): the raw gyro is synchronised
with the footage through them, the match and the rolling shutter left in the frames are stated, and the raw gyro
never drives a per-row correction of such footage (rsfix correct passes frames without a rolling shutter through)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from rsfix._cli.main import main
from rsfix.gyro.in_camera import InCameraOrientation
from rsfix.gyro.read import GyroAxes, GyroLog
from rsfix.gyro.sync import NO_ROLLING_SHUTTER, sync_window, synchronise
from rsfix.gyro.write import write_gyro_log
from rsfix.image.luma import luma_u8
from rsfix.lens import focal_from_fov
from rsfix.path.orientation import quat_to_matrix
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.sim.stabilised import StabilisedCamera, Stabiliser, matrix_to_quat
from rsfix.timing import SensorTiming

from ..helpers import make_clip

W, H, F, N = 320, 240, 30.0, 36
OFFSET_S = 0.0442  # video minus gyro time
SLOW = ((0.65, (-0.5, -2.8, -2.3), 4.0),)  # the path the stabiliser keeps (a walk's sway)
FAST = ((2.1, (0.5, 0.66, 0.17), 4.4), (5.8, (0.7, 0.5, -0.8), 5.1), (7.3, (0.37, -0.52, 0.58), 3.2))  # its shake


def _cameras(stabiliser: Stabiliser) -> StabilisedCamera:
    f = focal_from_fov(W, 70.0)
    return StabilisedCamera(RotatingCamera((1.6, -2.8, -5.5), f, shake=SLOW + FAST),
                            RotatingCamera((1.6, -2.8, -5.5), f, shake=SLOW), stabiliser)


@pytest.fixture(scope="module")
def scene():
    return cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)


def _render(scene, stabiliser: Stabiliser, fraction: float):
    cam = _cameras(stabiliser)
    t = SensorTiming.from_readout_fraction(H, W, fraction, F)
    frames = [rs for rs, _ in render_clip(scene, cam, t, N)]
    imu = ImuSetup(offset_s=OFFSET_S, rate_hz=400.0, noise_rad_s=0.01, bias_rad_s=(0.01, -0.005, 0.004),
                   jitter_s=1e-4)
    return cam, frames, simulated_log(cam.camera, -0.5, N / F + 0.5, imu, seed=1)


@pytest.fixture(scope="module")
def hypersmooth(scene):
    """Every row of a frame the virtual camera's view at the frame's start: the rolling shutter removed."""
    return _render(scene, Stabiliser.GLOBAL, 0.7)


@pytest.fixture(scope="module")
def per_frame(scene):
    """The sensor's rows (readout 0.6) each turned by its frame's recorded warp: the rolling shutter kept."""
    return _render(scene, Stabiliser.PER_FRAME, 0.6)


def _sync(clip, **kw):
    cam, frames, log = clip
    times = np.arange(N) / F
    return synchronise([luma_u8(f) for f in frames], times, log, **kw)


def test_quaternions_round_trip_and_the_pictures_turn_is_the_gyros_with_the_recorded_warp_taken_off():
    cam = _cameras(Stabiliser.GLOBAL)
    t = np.arange(10) / F
    r = cam.camera._rotations(t)
    np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(r)), r, atol=1e-12)
    rec = cam.recorded(t)
    g = np.einsum("nji,njk->nik", r[:-1], r[1:])
    axial = (lambda m: np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1) / 2)
    v = cam.virtual._rotations(t)
    truth = axial(np.einsum("nji,njk->nik", v[:-1], v[1:]))
    got = rec.image_turns(axial(g), t, t[:-1], t[1:])
    assert np.abs(truth - axial(g)).max() > 5e-3  # the recorded warp takes the shake out of the picture's turn
    np.testing.assert_allclose(got, truth, atol=1e-4)  # to second order in the turns (g x s / 2): 0.02 px here
    assert rec.turns_image and not InCameraOrientation(np.tile([1.0, 0, 0, 0], (5, 1))).turns_image


def test_stabilised_frames_are_synchronised_through_the_recorded_warp_and_show_no_rolling_shutter(hypersmooth):
    cam, _, _ = hypersmooth
    s = _sync(hypersmooth, in_camera=cam.recorded(np.arange(N) / F))
    assert s.synced, s.reason
    assert abs(s.offset_s - OFFSET_S) < 0.001, s.offset_s
    np.testing.assert_array_equal(s.axes, np.eye(3))
    assert s.match > 0.95 and abs(s.focal_px / cam.camera.focal_px - 1) < 0.03, (s.match, s.focal_px)
    assert s.readout_fraction + 2 * s.readout_sigma < NO_ROLLING_SHUTTER and s.rolling_shutter_removed
    assert s.to_json()["in_camera_orientation"] == "simulated CORI/IORI" and s.to_json()["rolling_shutter_removed"]
    raw = _sync(hypersmooth)  # the raw gyro alone: the frames do not follow it
    assert not raw.synced and (raw.match is None or raw.match < 0.8), (raw.reason, raw.match)


def test_a_per_frame_warp_keeps_the_rolling_shutter_and_the_sync_finds_it(per_frame):
    cam, _, _ = per_frame
    s = _sync(per_frame, in_camera=cam.recorded(np.arange(N) / F))
    assert s.synced, s.reason
    assert abs(s.offset_s - OFFSET_S) < 0.001 and abs(s.readout_fraction - 0.6) < 0.02, (s.offset_s,
                                                                                          s.readout_fraction)
    assert not s.rolling_shutter_removed


def test_the_sync_window_is_where_the_gyro_turns():
    t = np.arange(0, 10, 0.005)
    rate = np.zeros((len(t), 3))
    rate[t > 6] = np.sin(40 * t[t > 6, None]) * [0.5, 0.3, 0.1]  # still for 6 s, then shaking
    log = GyroLog(t, rate, None, GyroAxes.IMU, "test")
    start = sync_window(log, np.arange(300) / 30.0, 90)
    assert 180 <= start <= 210, start
    assert sync_window(log, np.arange(60) / 30.0, 90) == 0


def _cli(tmp_path, capsys, monkeypatch, clip, *extra):
    """``rsfix correct`` of ``clip`` written as a video, its raw gyro a CSV, the recorded warp as the file's."""
    cam, frames, log = clip
    video, csv = tmp_path / "clip.mp4", tmp_path / "imu.csv"
    if not video.exists():
        make_clip(video, frames, fps=30)
        write_gyro_log(csv, log)
    recorded = cam.recorded(np.arange(N) / F)
    monkeypatch.setattr("rsfix.gyro.in_camera.recorded_orientation", lambda path: recorded)
    code = main(["correct", str(video), "-o", str(tmp_path / "out.mp4"), "--gyro", str(csv), "--json", "--force",
                 *extra])
    said = capsys.readouterr()
    return code, (json.loads(said.out) if code == 0 else None), said.err, video


def test_the_cli_passes_frames_without_a_rolling_shutter_through_and_says_why(hypersmooth, tmp_path, capsys,
                                                                               monkeypatch):
    code, doc, err, video = _cli(tmp_path, capsys, monkeypatch, hypersmooth)
    assert code == 0, err
    g = doc["gyro"]
    assert g["synced"] and abs(g["offset_ms"] - OFFSET_S * 1e3) < 1.0 and g["match"] > 0.95, g
    assert g["rolling_shutter_removed"] and g["readout_fraction"] < NO_ROLLING_SHUTTER
    assert not g["used"] and "removed the rolling shutter itself" in g["reason"]
    assert doc["passed_through"] and doc["frames_by_model"] == {"unchanged": N}
    assert (tmp_path / "out.mp4").read_bytes() == video.read_bytes()
    assert "passed through unchanged" in err and "--readout-ms" in err and "through the camera's recorded" in err
    code, _, err, _ = _cli(tmp_path, capsys, monkeypatch, hypersmooth, "--stabilize")
    assert code != 0 and "--stabilize" in err and "--readout-ms" in err
    code, doc, err, _ = _cli(tmp_path, capsys, monkeypatch, hypersmooth, "--readout-fraction", "0.5")
    assert code == 0, err  # the override: corrected with the readout given, by vision, never along the raw gyro
    assert not doc["passed_through"] and not doc["gyro"]["used"] and "gyro" not in doc["frames_by_model"]


def test_the_cli_never_corrects_stabilised_frames_along_the_raw_gyro(per_frame, tmp_path, capsys, monkeypatch):
    code, doc, err, _ = _cli(tmp_path, capsys, monkeypatch, per_frame)
    assert code == 0, err
    g = doc["gyro"]
    assert g["synced"] and not g["rolling_shutter_removed"] and abs(g["readout_fraction"] - 0.6) < 0.02, g
    assert not g["used"] and "stabilised each frame" in g["reason"]
    assert not doc["passed_through"] and "gyro" not in doc["frames_by_model"]
