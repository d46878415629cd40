"""Reading gyroscope logs (rsfix.gyro.read): CSV logs with a header, and a camera's embedded gyro through
telemetry-parser (a GoPro-like file with a GPMF track, made with PyAV)."""

from __future__ import annotations

import numpy as np
import pytest

from rsfix.errors import InputError
from rsfix.gyro.read import GyroAxes, embedded_gyro, read_csv_log, read_gyro
from tests.helpers import textured
from tests.media.camera_files import camera_file


def test_a_csv_log_with_its_columns_in_any_order(tmp_path):
    p = tmp_path / "log.csv"
    t = np.arange(50) / 400.0
    rows = ["gz,t,ay,gx,ax,gy,az"] + [f"{0.3},{ti},{-9.8},{0.1 * i},{0.0},{-0.2},{0.5}" for i, ti in enumerate(t)]
    p.write_text("\n".join(rows) + "\n")
    log = read_gyro(p)
    assert log.axes is GyroAxes.IMU and log.samples == 50 and log.rate_hz == pytest.approx(400.0)
    np.testing.assert_allclose(log.rate_rad_s[7], [0.7, -0.2, 0.3])
    np.testing.assert_allclose(log.accel_m_s2[0], [0.0, -9.8, 0.5])
    p.write_text("gx,gy,gz,t\n0,0,0,0.0\n0,0,0,0.01\n")  # no accelerometer: None
    assert read_csv_log(p).accel_m_s2 is None


def test_bad_logs_say_what_is_wrong(tmp_path):
    p = tmp_path / "gyro.txt"
    p.write_text("0.1,0.2,0.3,0.0\n0.1,0.2,0.3,0.01\n")  # the phone clip's layout: no header
    with pytest.raises(InputError, match="header") as e:
        read_gyro(p)
    assert e.value.param == "gyro" and "gx,gy,gz,t" in str(e.value)
    p.write_text("t,gx,gy,gz\n0.0,1,2,3\n0.01,1,x,3\n")
    with pytest.raises(InputError, match="not numbers"):
        read_gyro(p)
    p.write_text("t,gx,gy,gz\n0.02,1,2,3\n0.01,1,2,3\n")
    with pytest.raises(InputError, match="must increase"):
        read_gyro(p)
    with pytest.raises(InputError, match="no such gyro log"):
        read_gyro(tmp_path / "missing.csv")


def test_a_cameras_embedded_gyro_is_read(tmp_path):
    """The synthetic file's GPMF track holds (0.5 sin 2 pi t, 0.2 cos 2 pi t, 0.1) rad/s at 200 Hz: read back with
    the same rate and magnitudes (the magnitude does not depend on the axes' mapping), to the track's 1/1000 rad/s
    resolution; a file without telemetry has none."""
    pytest.importorskip("telemetry_parser")
    img = textured((96, 128), seed=2)
    cam = camera_file(tmp_path / "cam.mp4", [np.roll(img, i, axis=1) for i in range(30)])  # 1 s: one payload
    log = embedded_gyro(cam)
    assert log is not None and log.axes is GyroAxes.CAMERA and log.samples == 200
    assert log.rate_hz == pytest.approx(200.0, rel=0.02)
    t = np.arange(200) / 200.0
    want = np.sqrt((0.5 * np.sin(2 * np.pi * t)) ** 2 + (0.2 * np.cos(2 * np.pi * t)) ** 2 + 0.1 ** 2)
    np.testing.assert_allclose(np.linalg.norm(log.rate_rad_s, axis=1), want, atol=2e-3)
    assert np.linalg.norm(log.accel_m_s2, axis=1).mean() == pytest.approx(9.81, abs=0.01)
    plain = camera_file(tmp_path / "plain.mp4", [img, img], gpmf=False)
    assert embedded_gyro(plain) is None
