"""Synchronising a gyro with the footage (rsfix.gyro.sync) against the exact truth: a simulated camera that shakes
and turns, and the log its IMU would write (rsfix.sim.gyro) with unknown axes, clock offset, bias, noise and
sample-time jitter."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rsfix.gyro.sync import AXIS_MAPPINGS, synchronise
from rsfix.image.luma import luma_u8
from rsfix.lens import focal_from_fov
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, body_rates, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.timing import SensorTiming

W, H, F = 320, 240, 30.0


@pytest.fixture(scope="module")
def scene():
    return cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)


def _clip(scene, cam, fraction, n):
    t = SensorTiming.from_readout_fraction(H, W, fraction, F)
    return [luma_u8(rs) for rs, _ in render_clip(scene, cam, t, n)]


def test_body_rates_of_a_steady_turn_are_its_rate():
    cam = RotatingCamera((10.0, -20.0, 5.0), 300.0)
    np.testing.assert_allclose(body_rates(cam, np.linspace(0, 1, 5)), np.radians([[10.0, -20.0, 5.0]] * 5),
                               atol=1e-6)


def test_a_shaking_turning_camera_is_synchronised(scene):
    """3-axis shake of 3-9 Hz on a slow turn, a 70-degree lens, readout 0.7; the IMU at 500 Hz with its axes
    turned, 87 ms behind, biased, noisy and jittered: offset within 1 ms, the axes, readout within 0.02 of the
    frame period and the focal length within 3 % (issue #34's targets)."""
    f = focal_from_fov(W, 70.0)
    cam = RotatingCamera((4.0, -6.0, 3.0), f, shake=((3.1, (0.6, -0.5, 0.4), 0.3), (5.7, (0.3, 0.4, -0.3), 1.1),
                                                     (8.9, (-0.2, 0.2, 0.3), 2.0)))
    axes = AXIS_MAPPINGS[17]
    imu = ImuSetup(axes=tuple(map(tuple, axes)), offset_s=0.087, rate_hz=500.0, noise_rad_s=0.01,
                   bias_rad_s=(0.01, -0.015, 0.005), jitter_s=1e-4)
    clip = _clip(scene, cam, 0.7, 36)
    log = simulated_log(cam, -0.5, 36 / F + 0.5, imu, seed=3)
    s = synchronise(clip, np.arange(36) / F, log)
    assert s.synced, s.reason
    assert abs(s.offset_s - 0.087) < 0.001, s.offset_s
    np.testing.assert_array_equal(s.axes, axes)
    assert abs(s.readout_fraction - 0.7) < 0.02, s.readout_fraction
    assert abs(s.focal_px / f - 1) < 0.03, (s.focal_px, f)
    assert s.match > 0.95 and s.to_json()["offset_ms"] == pytest.approx(s.offset_s * 1e3, abs=1e-3)


def test_a_wide_lens_focal_length_is_found(scene):
    """An 88-degree lens, where a band's flow grows off-centre by a quarter across it and a turn's image motion is
    ``theta (f + m / f)``: the focal length within 3 % (issue #34), with the offset within 1 ms, the axes and the
    readout within 0.02 of the frame period.  (The clip ``benchmarks/gyro_sync.py --seed 4`` draws, rounded, its
    first 30 frames: a median displacement modelled at a fixed column spread, with the wide-angle terms iterated
    about a fixed point, said -4.1 % here; now +0.6 %.)"""
    f = focal_from_fov(W, 87.72)
    tones = ((10.79, (0.26, 0.69, 0.5), 5.23), (6.9, (-0.92, -0.58, 0.54), 5.9), (5.33, (-0.98, 0.94, -0.34), 5.66))
    cam = RotatingCamera((5.0, -11.0, -0.1), f, shake=tones)
    axes = AXIS_MAPPINGS[16]
    imu = ImuSetup(axes=tuple(map(tuple, axes)), offset_s=-0.0026, rate_hz=600.0, noise_rad_s=0.01,
                   bias_rad_s=(0.0183, -0.006, -0.011), jitter_s=1e-4)
    clip = _clip(scene, cam, 0.756, 30)
    s = synchronise(clip, np.arange(30) / F, simulated_log(cam, -0.5, 30 / F + 0.5, imu, seed=4))
    assert s.synced, s.reason
    assert abs(s.focal_px / f - 1) < 0.03, (s.focal_px, f)
    assert abs(s.offset_s + 0.0026) < 0.001 and abs(s.readout_fraction - 0.756) < 0.02, (s.offset_s, s.readout_fraction)
    np.testing.assert_array_equal(s.axes, axes)


def test_what_cannot_be_synchronised_says_so(scene):
    """A still camera shows too little motion; a log of another camera's motion does not explain the footage."""
    f = focal_from_fov(W, 70.0)
    still = RotatingCamera((0.0, 0.0, 0.0), f)
    s = synchronise(_clip(scene, still, 0.7, 12), np.arange(12) / F, simulated_log(still, -0.5, 1.0))
    assert not s.synced and "too little motion" in s.reason
    moving = RotatingCamera((0.0, 0.0, 0.0), f, shake=((4.0, (0.6, 0.6, 0.3), 0.0),))
    other = RotatingCamera((0.0, 0.0, 0.0), f, shake=((6.3, (0.5, -0.6, 0.4), 1.0),))
    s = synchronise(_clip(scene, moving, 0.7, 24), np.arange(24) / F, simulated_log(other, -0.5, 1.5))
    assert not s.synced and s.reason, s


def test_the_command_line_reads_synchronises_and_reports_the_gyro(scene, tmp_path, capsys):
    """rsfix correct with --gyro LOG.csv of the simulated camera that shot the clip: the gyro block says what was
    found (synchronised, the offset within 1 ms) and that it drove the correction (every frame along the gyro);
    --no-gyro leaves it alone; a camera file's own gyro that does not match its frames cannot be synchronised."""
    import json

    from rsfix._cli.main import main
    from tests.helpers import make_clip
    from tests.media.camera_files import camera_file

    f = focal_from_fov(W, 70.0)
    cam = RotatingCamera((3.0, -5.0, 2.0), f, shake=((3.3, (0.6, -0.5, 0.4), 0.3), (6.1, (0.3, 0.4, -0.3), 1.1)))
    t = SensorTiming.from_readout_fraction(H, W, 0.8, F)
    clip = tmp_path / "clip.mp4"
    make_clip(clip, [rs for rs, _ in render_clip(scene, cam, t, 36)], fps=30, crf=12)
    log = simulated_log(cam, -0.5, 36 / F + 0.5, ImuSetup(offset_s=-0.042, rate_hz=400.0, noise_rad_s=0.005))
    csv = tmp_path / "gyro.csv"
    csv.write_text("t,gx,gy,gz\n" + "\n".join(f"{a},{w[0]},{w[1]},{w[2]}" for a, w in zip(log.t_s, log.rate_rad_s)))
    assert main(["correct", str(clip), "-o", str(tmp_path / "o.mp4"), "--gyro", str(csv), "--json"]) == 0
    said = capsys.readouterr()
    doc = json.loads(said.out)
    g = doc["gyro"]
    assert g["synced"] and g["used"] and "along the gyro" in g["reason"], g
    assert doc["frames_by_model"] == {"gyro": 36} and doc["readout_source"] == "gyro"
    assert abs(g["offset_ms"] - (-42.0)) < 1.0 and g["axes"] == "x=x, y=y, z=z" and g["match"] > 0.9
    assert "gyro synchronised" in said.err and "corrected along the gyro" in said.err
    assert main(["correct", str(clip), "-o", str(tmp_path / "p.mp4"), "--gyro", str(csv), "--no-gyro",
                 "--json", "--readout-fraction", "0.8"]) == 0
    assert json.loads(capsys.readouterr().out)["gyro"] is None
    pytest.importorskip("telemetry_parser")
    img = cv2.resize(scene, (128, 96))
    cam_file = camera_file(tmp_path / "gopro.mp4", [np.roll(img, 3 * i, axis=1) for i in range(30)])
    assert main(["correct", str(cam_file), "-o", str(tmp_path / "q.mp4"), "--json", "--readout-ms", "20"]) == 0
    g = json.loads(capsys.readouterr().out)["gyro"]
    assert g["source"].startswith("embedded gyro") and not g["synced"] and not g["used"] and g["sync_reason"]


def test_where_the_readout_is_not_observable_the_offsets_uncertainty_says_so(scene):
    """A slow, small shake (1.3 and 2.1 Hz, 0.3 degrees) seen through noisy frames: the readout (0.7) is not
    observable, and offset and readout trade off along a valley.  The offset's stated uncertainty is its profile
    over the readouts and covers the truth (+61 ms) within two of it, and the note says the readout was not
    observable; with the readout given it is fixed, the uncertainty smaller and the truth still covered.  (A
    profile on the fine grid about one readout said 59.5 ms +- 0.01.)"""
    f = focal_from_fov(W, 70.0)
    rng = np.random.default_rng(0)
    cam = RotatingCamera((2.0, -3.0, 1.0), f, shake=((1.3, (0.3, -0.3, 0.06), 0.3), (2.1, (0.3, 0.3, 0.0), 1.0)))
    t = SensorTiming.from_readout_fraction(H, W, 0.7, F)
    clip = [np.clip(luma_u8(rs) + rng.normal(0, 8.0, rs.shape[:2]), 0, 255).astype(np.uint8)
            for rs, _ in render_clip(scene, cam, t, 45)]
    imu = ImuSetup(axes=tuple(map(tuple, AXIS_MAPPINGS[5])), offset_s=0.061, rate_hz=400.0, noise_rad_s=0.01,
                   bias_rad_s=(0.01, -0.01, 0.004), jitter_s=1e-4)
    log = simulated_log(cam, -0.5, 45 / F + 0.5, imu, seed=2)
    s = synchronise(clip, np.arange(45) / F, log)
    assert s.synced and s.readout_fraction is None and "not observable" in s.readout_note, s
    np.testing.assert_array_equal(s.axes, AXIS_MAPPINGS[5])
    assert abs(s.offset_s - 0.061) < 2 * s.offset_sigma_s, (s.offset_s, s.offset_sigma_s)
    given = synchronise(clip, np.arange(45) / F, log, readout_fraction=0.7)
    assert given.synced and "given" in given.readout_note and given.readout_fraction is None
    assert given.offset_sigma_s < s.offset_sigma_s and abs(given.offset_s - 0.061) < 2 * given.offset_sigma_s
