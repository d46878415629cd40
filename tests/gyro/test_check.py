"""What a user checks a sync by: the gyro's turn per frame (the motion log's gyro_turn columns) against the
simulated camera's exact turn, and the gyro-predicted beside the measured band motion (the report's chart)."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest

from rsfix._cli.motion_log import gyro_turns, write_motion_log
from rsfix.gyro.sync import AXIS_MAPPINGS, GyroSync, band_check, frame_turns, synchronise
from rsfix.image.luma import luma_u8
from rsfix.lens import focal_from_fov
from rsfix.sim.demo import sample_image
from rsfix.sim.gyro import ImuSetup, simulated_log
from rsfix.sim.rotating import RotatingCamera
from rsfix.sim.simulate import render_clip
from rsfix.timing import SensorTiming

W, H, F, N = 320, 240, 30.0, 36


@pytest.fixture(scope="module")
def synced():
    scene = cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC)
    cam = RotatingCamera((4.0, -6.0, 3.0), focal_from_fov(W, 70.0),
                         shake=((3.1, (0.6, -0.5, 0.4), 0.3), (5.7, (0.3, 0.4, -0.3), 1.1)))
    t = SensorTiming.from_readout_fraction(H, W, 0.7, F)
    clip = [luma_u8(rs) for rs, _ in render_clip(scene, cam, t, N)]
    imu = ImuSetup(axes=tuple(map(tuple, AXIS_MAPPINGS[9])), offset_s=0.05, rate_hz=500.0, noise_rad_s=0.01,
                   bias_rad_s=(0.01, -0.015, 0.005), jitter_s=1e-4)
    log = simulated_log(cam, -0.5, N / F + 0.5, imu, seed=4)
    s = synchronise(clip, np.arange(N) / F, log)
    assert s.synced, s.reason
    return cam, log, s


def _rotvec(r: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix (small angles)."""
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return axis / (2 * np.sin(angle)) * angle if angle > 1e-12 else axis / 2


def test_the_gyros_turn_per_frame_is_the_cameras(synced):
    """Each frame's turn to the next, from the synchronised gyro (axes found, bias removed), against the exact
    ``R(t_k)^T R(t_k+1)`` of the simulated camera: within 0.5 mrad where turns are about 10 mrad."""
    cam, log, s = synced
    times = np.arange(N) / F
    turns = frame_turns(log, s, times)
    r = cam._rotations(times)
    truth = np.array([_rotvec(r[k].T @ r[k + 1]) for k in range(N - 1)])
    assert np.isnan(turns[-1]).all() and np.abs(truth).max() > 0.005
    assert np.abs(turns[:-1] - truth).max() < 5e-4, np.abs(turns[:-1] - truth).max()


def test_the_bands_predicted_by_the_gyro_are_the_measured(synced):
    _, _, s = synced
    c = band_check(s)
    assert c is not None and len(c.t_s) == len(c.row) > 100
    rms = float(np.sqrt(np.mean(c.measured_px ** 2)))
    assert rms > 1.0 and c.residual_px < 0.1 * rms, (rms, c.residual_px)
    assert c.residual_px == pytest.approx(s.residual_px, rel=0.5)
    assert band_check(GyroSync(False, "no")) is None


def test_the_motion_log_carries_the_gyros_turn_and_the_report_its_chart(synced, tmp_path):
    pytest.importorskip("matplotlib")
    from rsfix.report.build import _gyro_section
    from rsfix.report.page import Page

    class Motion:  # what write_motion_log and gyro_turns read of a frame's motion
        def __init__(self, k):
            self.k, self.time_s = k, k / F

        def to_json(self):
            return {"frame": self.k, "time_s": self.time_s, "band_shift_px": None}

    cam, log, s = synced
    motions = [Motion(k) for k in range(N)]
    turns = gyro_turns(log, s, motions)
    np.testing.assert_allclose(turns, frame_turns(log, s, np.arange(N) / F))
    write_motion_log(tmp_path / "m.csv", motions, gyro_turns=turns)
    with open(tmp_path / "m.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[3]["gyro_turn_y_rad"]) == pytest.approx(turns[3, 1], abs=1e-6)
    assert rows[-1]["gyro_turn_x_rad"] == ""  # no next frame
    write_motion_log(tmp_path / "m.json", motions, gyro_turns=turns)
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["frames"][0]["gyro_turn_rad"] == pytest.approx(list(turns[0]), abs=1e-6)
    assert "gyro_turn_x_rad, ... / gyro_turn_rad" in doc["units"]
    assert gyro_turns(log, GyroSync(False, "no"), motions) is None
    page = Page("t")
    _gyro_section(page, s)
    html = page.to_html()
    assert "Gyro synchronisation" in html and html.count("data:image/png;base64,") == 1 and s.to_json()["axes"] in html
    page = Page("t")
    _gyro_section(page, GyroSync(False, "the footage shows too little motion"))
    assert "cannot synchronise: the footage shows too little motion" in page.to_html()
