"""The CLI as a user meets it: results, and one-line errors with non-zero exits and no output."""

import json
import subprocess
import sys

import numpy as np
import pytest

from rsfix import SensorTiming, simulate_rolling_shutter
from rsfix._cli.main import main
from rsfix.rs.scaler import velocity_to_displacement
from rsfix.image.io import read_image, write_image


@pytest.fixture()
def pair(tmp_path, texture):
    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)
    f0, f1 = simulate_rolling_shutter(texture, (150.0, -60.0), t, frames=2)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_image(a, f0)
    write_image(b, f1)
    return a, b


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_motion_json(capsys, pair):
    code, out, err = run(capsys, "motion", *pair, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"global", "local", "valid", "windows", "group", "method", "whole_frame"}
    truth = velocity_to_displacement((150.0, -60.0), SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0))
    assert np.hypot(*(np.array(doc["global"]) - truth)) < 0.1
    assert len(doc["local"]) == 16


def test_motion_says_when_the_whole_frame_was_measured(capsys, tmp_path):
    """Smooth content no window can track: the motion printed is the whole frame's, and the line says so."""
    import cv2

    from rsfix import MotionPath
    from rsfix.sim.simulate import render_clip

    noise = cv2.GaussianBlur(np.random.default_rng(3).normal(0, 1, (900, 900)).astype(np.float32), (0, 0), 6)
    scene = np.dstack([np.clip(180 + 3 * noise / noise.std(), 0, 255).astype(np.uint8)] * 3)
    t = SensorTiming.from_readout_fraction(240, 320, 0.8, 50.0)
    paths = []
    for k, (rs, _) in enumerate(render_clip(scene, MotionPath.constant((300.0, 1900.0)), t, 2)):
        paths.append(tmp_path / f"{k}.png")
        write_image(paths[-1], rs)
    code, out, err = run(capsys, "motion", *paths)
    assert code == 0, err
    assert "(the whole frame's: too few windows textured enough to vote)" in out.splitlines()[-1]


def test_correct_velocity_negative_and_json(capsys, pair, tmp_path):
    out = tmp_path / "fixed.png"
    code, stdout, err = run(capsys, "correct", pair[1], "-o", out, "--velocity", "-12.5,3", "--readout-ms", "30",
                            "--json")
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["velocity"] == [-12.5, 3.0] and doc["clamped"] is False
    assert doc["tau_s"] == pytest.approx(0.030 / 240) and doc["anchor_row"] == 119.5
    assert np.array(doc["affine"]).shape == (2, 3)
    assert read_image(out).shape == (240, 320, 3)


def test_correct_preview(capsys, pair, tmp_path):
    out = tmp_path / "fixed.png"
    code, stdout, err = run(capsys, "correct", pair[1], "-o", out, "--preview", *pair, "--fps", "30",
                            "--readout-fraction", "1.0", "--json")
    assert code == 0, err
    v = json.loads(stdout)["velocity"]
    assert np.allclose(v, [150.0, -60.0], atol=3.0)


def _assert_clean_failure(code, out, err, path=None):
    assert code != 0
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err and "error" in lines[0]
    if path is not None:
        assert not path.exists()
        assert not list(path.parent.glob(f".{path.stem}.*"))


def test_bad_inputs(capsys, pair, tmp_path):
    out = tmp_path / "out.png"
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    small = tmp_path / "small.png"
    write_image(small, np.zeros((40, 60, 3), np.uint8))
    other = tmp_path / "other.png"
    write_image(other, np.zeros((200, 300, 3), np.uint8))
    flat = tmp_path / "flat.png"
    write_image(flat, np.full((240, 320, 3), 77, np.uint8))
    timing = ["--readout-ms", "30"]
    cases = [
        ["correct", tmp_path / "missing.png", "-o", out, "--velocity", "1,1", *timing],
        ["correct", junk, "-o", out, "--velocity", "1,1", *timing],
        ["correct", pair[1], "-o", out, "--preview", pair[0], other, "--fps", "30", *timing],
        ["correct", small, "-o", out, "--preview", small, small, "--fps", "30", "--search", "80x80", *timing],
        ["correct", flat, "-o", out, "--preview", flat, flat, "--fps", "30", *timing],
        ["correct", pair[1], "-o", out, "--velocity", "1,1", "--readout-ms", "nan"],
        ["correct", pair[1], "-o", out, "--velocity", "1,1", "--readout-ms", "-3"],
        ["correct", pair[1], "-o", out, "--velocity", "1,1", "--blank-ms", "40", "--fps", "30"],
        ["correct", pair[1], "-o", out, "--velocity", "1,1", "--readout-fraction", "0.5"],
        ["correct", pair[1], "-o", pair[1], "--velocity", "1,1", *timing],
        ["motion", pair[0], other],
        ["motion", flat, flat],
        ["motion", junk, pair[0]],
    ]
    before = pair[1].read_bytes()
    for argv in cases:
        code, o, e = run(capsys, *argv)
        _assert_clean_failure(code, o, e, out)
    assert pair[1].read_bytes() == before


def test_existing_output_needs_force(capsys, pair, tmp_path):
    out = tmp_path / "o.png"
    out.write_bytes(b"keep me")
    args = ["correct", pair[1], "-o", out, "--velocity", "1,1", "--readout-ms", "30"]
    code, o, e = run(capsys, *args)
    _assert_clean_failure(code, o, e)
    assert out.read_bytes() == b"keep me"
    code, o, e = run(capsys, *args, "--force")
    assert code == 0 and read_image(out).shape == (240, 320, 3)


def test_simulate_and_demo(capsys, tmp_path, pair):
    code, o, e = run(capsys, "simulate", pair[0], "-o", tmp_path / "sim" / "rs_%02d.png", "--velocity", "-100,20",
                     "--fps", "30", "--readout-ms", "25", "--frames", "3", "--size", "200x150",
                     "--truth", tmp_path / "sim" / "gs_%02d.png")
    assert code == 0, e
    assert read_image(tmp_path / "sim" / "rs_02.png").shape == (150, 200, 3)
    assert (tmp_path / "sim" / "gs_00.png").exists()
    assert "warning" not in e  # 3 frames of a 200x150 window inside the 320x240 image
    # 900 px/s: frame 2's last row is 83 px off, past the 60 px margin (frame 1's: 53)
    code, o, e = run(capsys, "simulate", pair[0], "-o", tmp_path / "far" / "rs_%02d.png", "--velocity", "-900,0",
                     "--fps", "30", "--readout-ms", "25", "--frames", "3", "--size", "200x150")
    assert code == 0 and "from frame 2 on the 200x150 window moves past the edge of the 320x240 image" in e, e
    code, o, e = run(capsys, "demo", "-o", tmp_path / "demo")
    assert code == 0, e
    assert "PSNR" in o and (tmp_path / "demo" / "compare.png").exists()
    gain = float(o.split("(")[-1].split(" dB")[0])
    assert gain > 10


def test_python_m_and_help():
    r = subprocess.run([sys.executable, "-m", "rsfix", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "correct" in r.stdout and "demo" in r.stdout


def test_still_scan_and_zoom(capsys, tmp_path, texture):
    from rsfix import render_global_shutter
    from rsfix.evaluate.metrics import psnr

    # a sensor read left to right: simulate in its own orientation (rows = columns), store turned
    t = SensorTiming.from_readout_ms(320, 240, 30.0, fps=30.0)
    v = (200.0, 120.0)
    rs = simulate_rolling_shutter(texture, v, t, frames=2)[1]
    gs = render_global_shutter(texture, v, 1 / 30 + 159.5 * t.row_time_s, (240, 320))
    stored, truth = np.ascontiguousarray(rs.swapaxes(0, 1)), np.ascontiguousarray(gs.swapaxes(0, 1))
    src, out = tmp_path / "in.png", tmp_path / "out.png"
    write_image(src, stored)
    code, o, e = run(capsys, "correct", src, "-o", out, "--velocity", "200,120", "--readout-ms", "30",
                     "--scan", "left-to-right", "--interp", "cubic")
    assert code == 0, e
    fixed = read_image(out)
    m = np.zeros(fixed.shape[:2], bool)
    m[24:-24, 24:-24] = True
    assert fixed.shape == stored.shape and psnr(fixed, truth, mask=m) > psnr(stored, truth, mask=m) + 10
    # zoom auto hides the undefined borders (constant border would show black)
    z = tmp_path / "zoomed.png"
    code, o, e = run(capsys, "correct", src, "-o", z, "--velocity", "600,200", "--readout-ms", "30",
                     "--border", "constant", "--zoom", "auto", "--json")
    assert code == 0, e
    doc = json.loads(o)
    assert doc["zoom"] > 1.0
    assert not np.any(np.all(read_image(z) == 0, axis=-1))
    code, o, e = run(capsys, "correct", src, "-o", tmp_path / "bad.png", "--velocity", "1,1", "--readout-ms", "30",
                     "--zoom", "0.5")
    _assert_clean_failure(code, o, e, tmp_path / "bad.png")


def test_outputs_get_the_usual_file_mode(pair, tmp_path):
    """Atomic writes go through a private temporary file; the result must not stay private (0600)."""
    import os
    import stat

    from rsfix.media.sequence import SequenceWriter

    old = os.umask(0o022)
    try:
        out = tmp_path / "fixed.png"
        assert main(["correct", str(pair[1]), "-o", str(out), "--velocity", "10,0", "--readout-ms", "30"]) == 0
        assert stat.S_IMODE(out.stat().st_mode) == 0o644
        frames = tmp_path / "frames"
        w = SequenceWriter(frames, force=False)
        w.close()
        assert stat.S_IMODE(frames.stat().st_mode) == 0o755
    finally:
        os.umask(old)


def test_a_failed_simulate_leaves_no_frames_nor_the_folders_it_made(capsys, tmp_path, pair, monkeypatch):
    import rsfix.sim.simulate as sim

    real = sim.render_clip

    def broken(*a, **k):  # the second frame fails (as Ctrl-C would)
        for i, frames in enumerate(real(*a, **k)):
            if i == 1:
                raise KeyboardInterrupt
            yield frames

    monkeypatch.setattr(sim, "render_clip", broken)
    out = tmp_path / "new" / "deeper" / "rs_%02d.png"
    code, o, e = run(capsys, "simulate", pair[0], "-o", out, "--velocity", "-100,20", "--fps", "30",
                     "--readout-ms", "25", "--frames", "3")
    assert code == 130 and not (tmp_path / "new").exists(), e
