"""--frame-times (rsfix.gyro.read.read_frame_times): the frames' times on a gyro log's clock, in the forms logging
apps write them, placing a folder of frames for synchronisation (the truth from the simulator)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from rsfix._cli.main import main
from rsfix.errors import InputError
from rsfix.gyro.read import GyroAxes, GyroLog, read_frame_times, read_gyro
from rsfix.image.io import write_image
from rsfix.sim.demo import sample_image

#: A log on a phone's clock: its seconds since boot, like the shared phone clip's.
BOOT_S = 4328040.0


def _log(start: float = BOOT_S, seconds: float = 3.0) -> GyroLog:
    t = start + np.arange(int(seconds * 400)) / 400.0
    return GyroLog(t, np.zeros((len(t), 3)), None, GyroAxes.IMU, "test")


@pytest.mark.parametrize("text, scale", [
    ("{s}\n", 1.0),                       # seconds, one a line (the phone clip's framestamp.txt)
    ("{ns}\n", 1.0),                      # nanoseconds (Android's elapsedRealtimeNanos)
    ("{ms}\n", 1.0),                      # milliseconds
    ("{i} {s}\n", 1.0),                   # an index column, then the time
    ("frame,timestamp\n{i},{ns}\n", 1.0),  # a header naming the time
])
def test_frame_times_in_the_forms_apps_write(tmp_path, text, scale):
    want = BOOT_S + 0.25 + np.arange(20) / 30.02
    head, line = (text.split("\n")[0] + "\n", text.split("\n")[1]) if text.count("\n") == 2 else ("", text.strip())
    body = "".join(line.format(i=i, s=repr(float(t)), ns=int(round(t * 1e9)), ms=repr(float(t * 1e3))) + "\n"
                   for i, t in enumerate(want))
    p = tmp_path / "times.txt"
    p.write_text(head + body)
    np.testing.assert_allclose(read_frame_times(p, _log()), want * scale, atol=1e-6)


def test_frame_times_that_cannot_be_placed_say_why(tmp_path):
    p = tmp_path / "times.txt"
    p.write_text("1 2 3\n2 3 4\n")
    with pytest.raises(InputError, match="columns") as e:
        read_frame_times(p, _log())
    assert e.value.param == "frame_times"
    p.write_text(f"{BOOT_S + 1}\n{BOOT_S + 0.5}\n")
    with pytest.raises(InputError, match="increase"):
        read_frame_times(p, _log())
    p.write_text("0.0\n0.033\n0.066\n")  # another clock: not within the log in any unit
    with pytest.raises(InputError, match="log's own clock"):
        read_frame_times(p, _log())
    with pytest.raises(InputError, match="no such"):
        read_frame_times(tmp_path / "missing.txt", _log())


def test_a_folder_of_frames_is_placed_on_the_logs_clock(tmp_path, capsys):
    """A simulated camera's frames as a folder and its IMU's CSV moved to a phone's clock (its seconds since boot):
    without --frame-times the log does not cover the clip; with the frames' times (in ns) the offset (-30 ms) is
    found within 1 ms; a file of the wrong length is refused before any work on the frames."""
    scene = tmp_path / "scene.png"
    write_image(scene, cv2.resize(sample_image(), (1400, 1400), interpolation=cv2.INTER_CUBIC))
    frames, log = tmp_path / "frames", tmp_path / "imu.csv"
    assert main(["simulate", str(scene), "-o", str(frames), "--size", "320x240", "--fps", "30", "--readout-ms", "25",
                 "--frames", "36", "--rotation", "3,-5,2", "--fov", "65", "--shake", "3.3:0.6,-0.5,0.4:0.3",
                 "--shake", "6.1:0.3,0.4,-0.3:1.1", "--gyro-log", str(log), "--gyro-offset-ms", "-30"]) == 0
    raw = read_gyro(log)
    log.write_text("t,gx,gy,gz\n" + "".join(f"{float(BOOT_S + t)!r},{w[0]:.12g},{w[1]:.12g},{w[2]:.12g}\n"
                                            for t, w in zip(raw.t_s, raw.rate_rad_s)))
    times = tmp_path / "times.txt"
    times.write_text("".join(f"{int(round((BOOT_S + k / 30) * 1e9))}\n" for k in range(36)))
    capsys.readouterr()
    base = ["correct", str(frames), "-o", str(tmp_path / "out"), "--fps", "30", "--gyro", str(log), "--json",
            "--readout-fraction", "0.75"]
    assert main(base) == 0
    g = json.loads(capsys.readouterr().out)["gyro"]
    assert not g["synced"] and "does not cover" in g["sync_reason"] and "--frame-times FILE" in g["sync_reason"], g
    assert main(base + ["--frame-times", str(times), "--force"]) == 0
    doc = json.loads(capsys.readouterr().out)
    g = doc["gyro"]
    assert g["synced"] and abs(g["offset_ms"] - (-30.0)) < 1.0 and g["axes"] == "x=x, y=y, z=z", g
    # the orientation moved onto the clock the frames are corrected at: every frame along the gyro
    assert g["used"] and doc["frames_by_model"] == {"gyro": 36}, doc["frames_by_model"]
    # without --fps, a folder's frame rate comes from the frame times (and is said)
    no_fps = [a for a in base if a not in ("--fps", "30")]
    assert main(no_fps + ["--frame-times", str(times), "--force"]) == 0
    said = capsys.readouterr()
    assert json.loads(said.out)["frames_by_model"] == {"gyro": 36} and "frame rate 30 fps, from --frame-times" in said.err
    # rsfix readout places the frames alike; a given --readout-ms is held in the sync as a fraction is
    main(["readout", str(frames), "--fps", "30", "--gyro", str(log), "--frame-times", str(times), "--json"])
    doc = json.loads(capsys.readouterr().out)
    g = doc["gyro"]
    assert g["synced"] and abs(g["offset_ms"] - (-30.0)) < 1.0 and g["used"], g
    assert doc["answer"]["source"] == "gyro and footage" and doc["answer"]["readout_fraction"] == g["readout_fraction"]
    assert main(base[:-2] + ["--readout-ms", "25", "--frame-times", str(times), "--force"]) == 0
    g = json.loads(capsys.readouterr().out)["gyro"]
    assert g["synced"] and g["readout_note"] and "given" in g["readout_note"], g
    short = tmp_path / "short.txt"
    short.write_text("".join(times.read_text().splitlines(keepends=True)[:30]))
    assert main(base + ["--frame-times", str(short), "--force"]) != 0
    err = capsys.readouterr().err
    assert f"--frame-times {short}: 30 frame times for the 36 frames" in err, err
