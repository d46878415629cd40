"""The gyro log a simulated camera writes (rsfix simulate --gyro-log, rsfix.gyro.write): read back exactly (CSV)
or through telemetry-parser (Gyroflow's .gcsv, its orientation stated), and synchronised by rsfix correct with
the offset and the axes the simulation was given (issue #34's targets: offset within 1 ms)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from rsfix._cli.main import main
from rsfix.errors import InputError
from rsfix.gyro.read import GyroAxes, GyroLog, read_gyro
from rsfix.gyro.sync import AXIS_MAPPINGS, parse_axes
from rsfix.gyro.write import gcsv_orientation, write_gyro_log
from rsfix.image.io import write_image
from rsfix.sim.demo import sample_image

SHAKE = ("--shake", "3.1:0.6,-0.5,0.4:0.3", "--shake", "5.7:0.3,0.4,-0.3:1.1", "--shake", "8.9:-0.2,0.2,0.3:2")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    p = tmp_path_factory.mktemp("scene") / "scene.png"
    write_image(p, cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC))
    return p


def _log(seed: int = 0, n: int = 40) -> GyroLog:
    rng = np.random.default_rng(seed)
    return GyroLog(0.3 + np.arange(n) / 400.0, rng.normal(0, 0.5, (n, 3)), None, GyroAxes.IMU, "test")


def test_a_csv_log_reads_back_as_written(tmp_path):
    log = _log()
    write_gyro_log(tmp_path / "g.csv", log)
    back = read_gyro(tmp_path / "g.csv")
    np.testing.assert_allclose(back.t_s, log.t_s, atol=1e-9)
    np.testing.assert_allclose(back.rate_rad_s, log.rate_rad_s, rtol=1e-8)
    with pytest.raises(InputError, match="exists"):
        write_gyro_log(tmp_path / "g.csv", log)
    with pytest.raises(InputError, match=".gcsv"):
        write_gyro_log(tmp_path / "g.txt", log)


def test_a_gcsv_log_states_its_orientation_and_telemetry_parser_reads_it_in_the_cameras_axes(tmp_path):
    """Every one of the 24 IMU orientations: the file's orientation string turns the IMU's rates into the camera's
    (camera = axes @ imu), its clock starting at its first sample."""
    pytest.importorskip("telemetry_parser")
    log = _log(1)
    for k, axes in enumerate(AXIS_MAPPINGS):
        p = tmp_path / f"g{k}.gcsv"
        write_gyro_log(p, log, axes=axes, readout_ms=20.0)
        back = read_gyro(p)
        assert back.axes is GyroAxes.CAMERA and back.samples == log.samples
        np.testing.assert_allclose(back.t_s, log.t_s - log.t_s[0], atol=2e-6)
        np.testing.assert_allclose(back.rate_rad_s, log.rate_rad_s @ axes.T, atol=1e-7, err_msg=gcsv_orientation(axes))


def test_axes_are_read_as_json_writes_them():
    assert np.array_equal(parse_axes("x=-y, y=x, z=z"), [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    with pytest.raises(InputError, match="rotation"):
        parse_axes("x=-y, y=x, z=-z")  # a mirror
    with pytest.raises(InputError):
        parse_axes("x=y")


def _simulate(capsys, scene, out, log, *extra) -> str:
    argv = ["simulate", str(scene), "-o", str(out), "--size", "320x240", "--fps", "30", "--readout-ms", "23",
            "--frames", "40", "--rotation", "4,-6,3", "--fov", "70", *SHAKE, "--crf", "12", "--gyro-log", str(log),
            *extra]
    assert main(argv) == 0
    return capsys.readouterr().out


def _gyro_json(capsys, clip, log, out):
    assert main(["correct", str(clip), "-o", str(out), "--gyro", str(log), "--json"]) == 0
    return json.loads(capsys.readouterr().out)["gyro"]


def test_a_simulated_cameras_gcsv_is_synchronised_within_a_millisecond(scene, tmp_path, capsys):
    """The IMU turned (x=-y, y=x, z=z) and stated so in the .gcsv, logging from 87 ms before frame 0, biased:
    the log read through telemetry-parser is in the camera's axes, and the offset is -87 ms within 1 ms; the
    readout (23 ms of 33.3: 0.69) within 0.02 of the frame period."""
    pytest.importorskip("telemetry_parser")
    clip, log = tmp_path / "clip.mp4", tmp_path / "imu.gcsv"
    _simulate(capsys, scene, clip, log, "--imu-axes", "x=-y, y=x, z=z", "--gyro-offset-ms", "-87", "--gyro-bias",
              "-0.01,0.02,0.005")
    assert "orientation,xYz" in log.read_text()
    g = _gyro_json(capsys, clip, log, tmp_path / "o.mp4")
    assert g["synced"], g
    assert abs(g["offset_ms"] - (-87.0)) < 1.0 and g["axes"] == "x=x, y=y, z=z", g
    assert abs(g["readout_fraction"] - 0.69) < 0.02, g


def test_a_simulated_phones_csv_starting_after_frame_0_is_synchronised(scene, tmp_path, capsys):
    """A CSV in the IMU's own axes, its clock's 0 at video time +60 ms (the first frames have no gyro: their
    pairs are left out): offset +60 ms within 1 ms, the axes found."""
    clip, log = tmp_path / "clip.mp4", tmp_path / "imu.csv"
    said = _simulate(capsys, scene, clip, log, "--imu-axes", "x=z, y=-y, z=x", "--gyro-offset-ms", "60",
                     "--gyro-rate", "250", "--gyro-noise", "0.01")
    assert "starts after frame 0" in said
    assert log.read_text().startswith("t,gx,gy,gz\n0.000000000,")
    g = _gyro_json(capsys, clip, log, tmp_path / "o.mp4")
    assert g["synced"], g
    assert abs(g["offset_ms"] - 60.0) < 1.0 and g["axes"] == "x=z, y=-y, z=x", g


def test_gyro_log_settings_that_cannot_be_are_refused(scene, tmp_path, capsys):
    base = ["simulate", str(scene), "-o", str(tmp_path / "c.mp4"), "--fps", "30", "--readout-ms", "20",
            "--frames", "3", "--size", "64x48"]
    assert main(base + ["--velocity", "10,0", "--gyro-log", str(tmp_path / "g.csv")]) != 0
    assert "--rotation" in capsys.readouterr().err
    rot = base + ["--rotation", "1,2,3", "--fov", "60"]
    assert main(rot + ["--gyro-log", str(tmp_path / "g.txt")]) != 0
    assert ".gcsv" in capsys.readouterr().err
    assert main(rot + ["--gyro-log", str(tmp_path / "g.csv"), "--imu-axes", "x=x, y=y, z=-z"]) != 0
    assert "rotation" in capsys.readouterr().err
    assert main(rot + ["--gyro-log", str(tmp_path / "g.csv"), "--gyro-offset-ms", "500"]) != 0
    assert "after the clip" in capsys.readouterr().err
    assert not (tmp_path / "c.mp4").exists() and not (tmp_path / "g.csv").exists()


def test_a_fisheye_cameras_log_is_synchronised_within_a_millisecond(scene, tmp_path, capsys):
    """Through a GoPro-like fisheye profile (the sync's model is a pinhole: its focal length is not the lens's,
    and is not checked here), the offset (-120 ms) within 1 ms and the axes (x=y, y=-x, z=z)."""
    profile = tmp_path / "gopro.json"
    profile.write_text(json.dumps({"calib_dimension": {"w": 1920, "h": 1080}, "fisheye_params": {
        "camera_matrix": [[879.574, 0, 953.486], [0, 879.948, 538.389], [0, 0, 1]],
        "distortion_coeffs": [0.0460807, 0.0463912, -0.0572097, 0.0280224]}}))
    clip, log = tmp_path / "fish.mp4", tmp_path / "fish.csv"
    assert main(["simulate", str(scene), "-o", str(clip), "--size", "320x180", "--fps", "30", "--readout-ms", "20",
                 "--frames", "45", "--rotation", "4,-6,3", "--lens", str(profile), *SHAKE[:4], "--crf", "12",
                 "--gyro-log", str(log), "--imu-axes", "x=y, y=-x, z=z", "--gyro-offset-ms", "-120"]) == 0
    capsys.readouterr()
    g = _gyro_json(capsys, clip, log, tmp_path / "o.mp4")
    assert g["synced"] and abs(g["offset_ms"] - (-120.0)) < 1.0 and g["axes"] == "x=y, y=-x, z=z", g


def test_the_dense_model_takes_the_gyro_and_says_so(scene, tmp_path, capsys):
    """``--model dense`` with a gyro: the gyro drives the rows, the dense model works on top of its rotation; said
    on stderr and in ``gyro.reason``, every frame's motion-log model ``gyro+dense``."""
    clip, log, out, mlog = tmp_path / "clip.mp4", tmp_path / "imu.csv", tmp_path / "o.mp4", tmp_path / "m.csv"
    _simulate(capsys, scene, clip, log, "--frames", "24")
    assert main(["correct", str(clip), "-o", str(out), "--gyro", str(log), "--model", "dense", "--json",
                 "--motion-log", str(mlog)]) == 0
    said = capsys.readouterr()
    g = json.loads(said.out)["gyro"]
    assert g["synced"] and g["used"] and "dense model on top" in g["reason"], g
    assert "the dense model on top" in said.err
    rows = mlog.read_text().splitlines()
    col = rows[0].split(",").index("model")
    assert {r.split(",")[col] for r in rows[1:]} == {"gyro+dense"}
