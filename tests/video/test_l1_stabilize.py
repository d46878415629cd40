"""The L1-optimal path (--stabilize-path l1) and the dynamic zoom (--zoom dynamic) in the correction's warp
(issue #21), against simulated hand-held clips of the shipped photo."""

import csv
import json

import cv2
import numpy as np
import pytest
from helpers import motion_above, shots, tracked_path

from rsfix import CorrectionSettings, InputError, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.sim.simulate import render_clip

F = 30.0
N = 64
FRACTION = 0.8
SHAKE = ((2.5, 5.0, 9.0), (3.0, 2.0, 1.5))
CROP = 0.1


def _write(scene, path, n, folder):
    folder.mkdir()
    pairs = list(render_clip(scene, path, SensorTiming.from_readout_fraction(240, 320, FRACTION, F), n))
    for k, (rs, _) in enumerate(pairs):
        write_image(folder / f"{k:03d}.png", rs)
    return folder, [gs for _, gs in pairs]


@pytest.fixture(scope="module")
def scene(photo):
    return np.maximum(cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC), 60)  # dark only in borders


@pytest.fixture(scope="module")
def clips(scene, tmp_path_factory):
    """Rolling-shutter clips and their global-shutter truths: a still camera with shake, a steady pan at
    100 px/s, and a hand-held pan (120, 40) px/s with shake."""
    root = tmp_path_factory.mktemp("l1")
    return {"still": _write(scene, MotionPath.shake(*SHAKE, N, F, seed=3), N, root / "still"),
            "pan": _write(scene, MotionPath.constant((100.0, 0.0)), N, root / "pan"),
            "hand": _write(scene, MotionPath.shake(*SHAKE, N, F, pan_px_s=(120.0, 40.0), seed=3), N, root / "hand")}


def run(src, out, n=N, **kw):
    rep = correct_video(src, out, TimingSpec(readout_fraction=FRACTION, fps=F),
                        CorrectionSettings(stabilize=0.5, stabilize_path="l1", **kw), force=True)
    frames = [read_image(out / f"{k:06d}.png") for k in range(n)]
    zooms = np.array([rep.zoom if m.zoom is None else m.zoom for m in rep.motions])
    return rep, frames, tracked_path(frames) / zooms[:, None]  # in the input's pixels


def test_a_still_camera_with_shake_is_held_still(clips, tmp_path):
    src, gs = clips["still"]
    rep, _, after = run(src, tmp_path / "out", zoom="auto")
    smoothed = np.array([m.smoothed_px for m in rep.motions])
    assert np.abs(np.diff(smoothed, axis=0)).max() < 1e-4  # the path itself: one position
    before = tracked_path(gs)
    assert np.abs(after).max() < 0.3, np.abs(after).max()  # measured 0.075 px from the first frame at most
    assert motion_above(after, 2.0, F) <= 0.01 * motion_above(before, 2.0, F)
    assert rep.zoom <= 1 / (1 - CROP)


def test_a_steady_pan_keeps_a_constant_speed(clips, tmp_path):
    """No chatter (the step's spread 0.012 px); the speed is lowered by 4.7 % in these 64 frames: the
    programme's |D1 S| term slows a pan as far as the crop allows (less in longer shots)."""
    rep, _, after = run(clips["pan"][0], tmp_path / "out", zoom="auto")
    step = np.diff(after, axis=0)
    assert step[:, 0].std() < 0.05 and step[:, 1].std() < 0.05, step.std(axis=0)
    assert step[:, 0].mean() == pytest.approx(100 / F, rel=0.06)
    assert rep.zoom <= 1 / (1 - CROP)


def test_hand_held_shake_is_removed_within_the_crop(clips, tmp_path):
    src, gs = clips["hand"]
    rep, out, after = run(src, tmp_path / "out", zoom="auto")
    high = motion_above(tracked_path(gs), 2.0, F), motion_above(after, 2.0, F)
    assert high[1] <= 0.2 * high[0], high  # measured 99.4 % removed
    assert 1.0 < rep.zoom <= 1 / (1 - CROP), rep.zoom
    shift = np.abs([np.subtract(m.camera_px, m.smoothed_px) for m in rep.motions])
    assert (shift.max(axis=0) <= CROP * np.array([319, 239]) / 2).all()  # within the crop, every frame
    assert all(int((f.max(axis=2) < 6).sum()) == 0 for f in out)  # no border shows


def test_a_fixed_zoom_is_the_crop(clips, tmp_path):
    rep, out, _ = run(clips["hand"][0], tmp_path / "out", zoom=1.06)
    assert rep.zoom == 1.06
    assert all(int((f.max(axis=2) < 6).sum()) == 0 for f in out)


def test_cuts_restart_the_l1_path(photo, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for k, f in enumerate(f for rs, _ in shots(photo) for f in rs):
        write_image(src / f"{k:03d}.png", f)
    rep = correct_video(src, tmp_path / "out", TimingSpec(readout_ms=30.0, fps=F),
                        CorrectionSettings(stabilize=0.5, stabilize_path="l1", zoom="auto"), force=True)
    assert rep.cuts == (5, 9)
    shift = np.array([np.subtract(m.camera_px, m.smoothed_px) for m in rep.motions])
    assert np.abs(shift).max() < 0.5, np.round(shift, 2)  # steady pans of their own (across the cuts: 26 px)


@pytest.fixture(scope="module")
def calm_then_shaky(scene, tmp_path_factory):
    """96 frames: a pan (60, 20) px/s with 0.3 px of 3 Hz shake for 1.6 s, then 4 px."""
    t = np.arange(0, 96 / F + 1, 1 / 600)
    amp = np.where(t < 1.6, 0.3, 4.0)
    pos = np.column_stack([60 * t + amp * np.sin(2 * np.pi * 3 * t), 20 * t + amp * np.cos(2 * np.pi * 3 * t + 0.5)])
    return _write(scene, MotionPath(t, pos), 96, tmp_path_factory.mktemp("dyn") / "in")[0]


def test_a_dynamic_zoom_hides_each_frame_s_borders_and_changes_slowly(calm_then_shaky, tmp_path):
    spec = TimingSpec(readout_fraction=FRACTION, fps=F)
    fixed = correct_video(calm_then_shaky, tmp_path / "fixed", spec, CorrectionSettings(stabilize=0.5, zoom="auto"))
    rep = correct_video(calm_then_shaky, tmp_path / "dyn", spec, CorrectionSettings(stabilize=0.5, zoom="dynamic"))
    z = np.array([m.zoom for m in rep.motions])
    assert rep.zoom == pytest.approx(z.max()) and z.max() <= fixed.zoom + 1e-9
    assert z.mean() < fixed.zoom - 0.005, (z.mean(), fixed.zoom)  # measured 1.0345 against 1.0424
    assert z[:10].mean() < z[-10:].mean() - 0.02  # the calm start is cropped less
    assert np.abs(np.diff(z)).max() < 0.002  # measured 0.0007 per frame
    for k in range(96):
        frame = read_image(tmp_path / "dyn" / f"{k:06d}.png")
        assert int((frame.max(axis=2) < 6).sum()) == 0, k  # no border shows in any frame


def test_settings_and_the_command_line(clips, tmp_path, capsys):
    from rsfix._cli.main import main

    for bad in (dict(stabilize_path="l2", stabilize=0.5), dict(stabilize_path="l1"),
                dict(stabilize_path="l1", stabilize=0.5, zoom=1.0), dict(stabilize=0.5, max_crop=0.0),
                dict(stabilize=0.5, max_crop=0.9), dict(zoom="dynamc")):
        with pytest.raises(InputError, match="stabilize|crop|zoom"):
            CorrectionSettings(**bad)
    out, log = tmp_path / "out" / "%03d.png", tmp_path / "log.csv"
    out.parent.mkdir()
    assert main(["correct", str(clips["hand"][0]), "-o", str(out), "--fps", "30", "--readout-fraction", str(FRACTION),
                 "--stabilize-path", "l1", "--zoom", "dynamic", "--quiet", "--json", "--motion-log", str(log)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stabilize_path"] == "l1" and 1.0 < doc["zoom_mean"] <= doc["zoom"] <= 1 / (1 - CROP)
    rows = list(csv.DictReader(log.read_text().splitlines()))
    assert len(rows) == N and all(r["zoom"] and r["smoothed_x_px"] for r in rows)
    # a crop too tight to hold the hand-held view: the output says how little of the shake was removed
    assert main(["correct", str(clips["hand"][0]), "-o", str(out), "--fps", "30", "--readout-fraction", str(FRACTION),
                 "--stabilize-path", "l1", "--max-crop", "0.5", "--quiet", "--force"]) == 0
    said = capsys.readouterr().out
    assert "of the shake above 2 Hz" in said and "--max-crop" in said, said
    with pytest.raises(SystemExit):
        main(["correct", str(clips["hand"][0]), "-o", str(out), "--stabilize-path", "l1", "--max-crop", "80"])
    assert "percent" in capsys.readouterr().err
    assert main(["correct", str(clips["hand"][0] / "000.png"), "-o", str(tmp_path / "s.png"), "--velocity", "10,0",
                 "--readout-ms", "20", "--zoom", "dynamic"]) == 1
    assert "dynamic" in capsys.readouterr().err
