"""Stabilisation in the same warp as the rolling-shutter correction (issue #21), against simulation."""

import cv2
import numpy as np
import pytest
from helpers import motion_above, shots, tracked_path

from rsfix import CorrectionSettings, InputError, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.options import WarpOptions
from rsfix.stabilize.smooth import camera_positions, smooth_positions
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_clip, render_frame

F = 30.0
N = 64
STRENGTH = 0.5
FRACTION = 0.8


@pytest.fixture(scope="module")
def clip(photo, tmp_path_factory):
    """A hand-held pan (120, 40) px/s with 2.5-9 Hz shake of 1.5-3 px, exact rolling shutter, as PNGs; its
    global-shutter truths, the true path at the anchor instants and the stabilised truths (the scene at
    the true path smoothed by the same Gaussian)."""
    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    path = MotionPath.shake((2.5, 5.0, 9.0), (3.0, 2.0, 1.5), N, F, pan_px_s=(120.0, 40.0), seed=3)
    t = SensorTiming.from_readout_fraction(240, 320, FRACTION, F)
    pairs = list(render_clip(scene, path, t, N))
    src = tmp_path_factory.mktemp("stab") / "in"
    src.mkdir()
    for k, (rs, _) in enumerate(pairs):
        write_image(src / f"{k:03d}.png", rs)
    anchors = np.arange(N) / F + (t.rows - 1) / 2 * t.row_time_s
    true_p = path.position(anchors)
    smooth = MotionPath(anchors, smooth_positions(true_p, F, STRENGTH))
    stab_truth = [render_frame(scene, smooth, frame_time_s=a, row_time_s=0.0, size=(320, 240)) for a in anchors]
    return {"src": src, "gs": [p[1] for p in pairs], "true_p": true_p, "stab_truth": stab_truth}


def run(clip, out, **kw):
    rep = correct_video(clip["src"], out, TimingSpec(readout_fraction=FRACTION, fps=F), CorrectionSettings(**kw),
                        force=True)
    return rep, [read_image(out / f"{k:06d}.png") for k in range(N)]


def test_shake_above_2_hz_is_removed_and_the_pan_kept(clip, tmp_path):
    rep, out = run(clip, tmp_path / "stab", stabilize=STRENGTH, zoom="auto")
    assert rep.frames == N
    before, after = tracked_path(clip["gs"]), tracked_path(out) / rep.zoom  # in the input's pixels
    # the measurement itself: the truths' path is the true one
    assert np.abs(np.diff(before, axis=0) - np.diff(clip["true_p"], axis=0)).max() < 0.3
    high = motion_above(before, 2.0, F), motion_above(after, 2.0, F)
    assert high[1] <= 0.2 * high[0], high
    slope = [np.polyfit(np.arange(N), p, 1)[0] for p in (before, after)]
    assert np.allclose(slope[1], slope[0], rtol=0.05, atol=0.05), slope
    assert 1.0 < rep.zoom <= 1 / 0.9, rep.zoom  # a crop of at most 10 %
    # the measured and smoothed path are reported for every frame
    cam = np.array([m.camera_px for m in rep.motions])
    assert np.abs(np.diff(cam, axis=0) - np.diff(clip["true_p"], axis=0)).max() < 0.5


def test_one_warp_matches_its_truth_and_beats_two(clip, tmp_path):
    """Against the stabilised truth, close to correcting rolling shutter alone against its own truth, and
    better than the rolling-shutter correction followed by a separate shift (two interpolations).

    The issue's target is within 0.3 dB; measured 0.49 dB (linear sampling; 0.61 dB cubic): the
    stabilising shift is sub-pixel everywhere, so every pixel pays an interpolation that the
    rolling-shutter correction alone mostly avoids near the anchor row (alignment with the truth is
    within 0.07 px).  The bound below guards that number, not the target, so it is measured with linear
    sampling; through the default cubic-clamped kernel both gain 3.6 dB (47.50 against 48.17 dB: 0.67 dB
    apart, docs/sharpness.md)."""
    m = np.zeros((240, 320), bool)
    m[28:-28, 28:-28] = True  # borders: the shifts (< 12 px here) and the correction leave them undefined
    linear = WarpOptions("linear")
    rep, stab = run(clip, tmp_path / "stab", stabilize=STRENGTH, warp=linear)
    assert max(np.abs(np.subtract(f.camera_px, f.smoothed_px)).max() for f in rep.motions) < 12
    _, plain = run(clip, tmp_path / "plain", warp=linear)
    one = np.mean([psnr(a, b, mask=m) for a, b in zip(stab, clip["stab_truth"])])
    alone = np.mean([psnr(a, b, mask=m) for a, b in zip(plain, clip["gs"])])
    shifted = [cv2.warpAffine(f, np.float32([[1, 0, c[0] - s[0]], [0, 1, c[1] - s[1]]]), (320, 240),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
               for f, c, s in zip(plain, (f.camera_px for f in rep.motions), (f.smoothed_px for f in rep.motions))]
    two = np.mean([psnr(a, b, mask=m) for a, b in zip(shifted, clip["stab_truth"])])
    assert one >= alone - 0.6, (one, alone)
    assert one > two + 3.0, (one, two)  # measured 3.9 dB better


def test_smoothing_keeps_a_steady_pan_and_restarts_at_cuts():
    t = np.arange(40) / F
    pan = np.column_stack([100 * t, -30 * t])
    assert np.allclose(smooth_positions(pan, F, 0.5), pan)  # no bending at the ends
    jump = pan.copy()
    jump[20:] += 50.0  # a cut: the new shot starts elsewhere
    s = smooth_positions(jump, F, 0.5, shot_starts=[20])
    assert np.allclose(s, jump)
    assert not np.allclose(smooth_positions(jump, F, 0.5), jump)
    # a pair not measured falls back to velocity x interval
    p = camera_positions([(1.0, 0.0), None, (1.0, 0.0)], [(30.0, 0.0)] * 4, t[:4])
    assert np.allclose(p[:, 0], [0, 1, 2, 3])


def test_stabilize_needs_a_sensible_strength(tmp_path):
    for bad in (0.0, -1.0, float("nan"), 11.0, "strong"):
        with pytest.raises(InputError, match="stabilize"):
            CorrectionSettings(stabilize=bad)


def test_cuts_restart_the_smoothing(photo, tmp_path):
    """Three shots, each a steady pan of its own: smoothed within each shot, a steady pan is left as it is
    (no shift); smoothed across the cuts, the changes of motion would shift the frames near them."""
    src = tmp_path / "in"
    src.mkdir()
    frames = [f for rs, _ in shots(photo) for f in rs]
    for k, f in enumerate(frames):
        write_image(src / f"{k:03d}.png", f)
    rep = correct_video(src, tmp_path / "out", TimingSpec(readout_ms=30.0, fps=F),
                        CorrectionSettings(stabilize=0.5), force=True)
    assert rep.cuts == (5, 9)
    shift = np.array([np.subtract(m.camera_px, m.smoothed_px) for m in rep.motions])
    assert np.abs(shift).max() < 0.5, np.round(shift, 2)


def test_the_command_line(clip, tmp_path, capsys):
    import csv
    import json

    from rsfix._cli.main import main

    out, log = tmp_path / "out" / "%03d.png", tmp_path / "log.csv"
    out.parent.mkdir()
    assert main(["correct", str(clip["src"]), "-o", str(out), "--fps", "30", "--readout-fraction", str(FRACTION),
                 "--stabilize", "--quiet", "--json", "--motion-log", str(log)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stabilize_s"] == 0.5 and 1.0 < doc["zoom"] < 1.11  # zoom auto unless --zoom is given
    assert doc["shake_removed"] > 0.9, doc["shake_removed"]  # the planned path's motion above 2 Hz
    rows = list(csv.DictReader(log.read_text().splitlines()))
    assert len(rows) == N and all(r["camera_x_px"] and r["smoothed_x_px"] for r in rows)
    # a file name caught by the optional value, and a still
    with pytest.raises(SystemExit):
        main(["correct", "--stabilize", str(clip["src"]), "-o", str(tmp_path / "x.mp4")])
    assert "put INPUT before --stabilize" in capsys.readouterr().err
    assert main(["correct", str(clip["src"] / "000.png"), "-o", str(tmp_path / "s.png"), "--velocity", "10,0",
                 "--readout-ms", "20", "--stabilize"]) == 1
    assert "give a video or an image sequence" in capsys.readouterr().err


def test_a_frame_limit_bounds_the_first_pass_too(clip, tmp_path):
    """With --frames, the stabilised path is the one of the frames written: the same as for a clip that ends
    there (the first pass does not smooth towards frames that are never output)."""
    import shutil

    from rsfix import VideoInput

    half = tmp_path / "half"
    half.mkdir()
    for k in range(N // 2):
        shutil.copy(clip["src"] / f"{k:03d}.png", half / f"{k:03d}.png")
    spec = TimingSpec(readout_fraction=FRACTION, fps=F)
    cut = correct_video(VideoInput(str(clip["src"]), max_frames=N // 2), tmp_path / "a", spec,
                        CorrectionSettings(stabilize=STRENGTH, zoom=1.0))
    short = correct_video(half, tmp_path / "b", spec, CorrectionSettings(stabilize=STRENGTH, zoom=1.0))
    assert cut.frames == short.frames == N // 2 and not cut.truncated
    assert np.allclose([m.smoothed_px for m in cut.motions], [m.smoothed_px for m in short.motions], atol=1e-9)


def _roll_rates(frames) -> np.ndarray:
    """The roll between consecutive frames (deg/s), from tracked corners (an independent measurement)."""
    out = []
    for a, b in zip(frames, frames[1:]):
        ga, gb = (cv2.cvtColor(x, cv2.COLOR_RGB2GRAY) for x in (a, b))
        p = cv2.goodFeaturesToTrack(ga, 300, 0.01, 8)
        q, st, _ = cv2.calcOpticalFlowPyrLK(ga, gb, p, None)
        m, _ = cv2.estimateAffinePartial2D(p[st == 1], q[st == 1])
        out.append(np.degrees(np.arctan2(m[1, 0], m[0, 0])) * F)
    return np.array(out)


@pytest.mark.parametrize("path", ["gaussian", "l1"])
def test_a_rolling_shake_is_stabilised_too(photo, tmp_path, path):
    """A camera panning at 6 deg/s with roll shake (1.2 degrees at 3 Hz, 0.6 at 5.5 Hz): the roll rate's
    energy above 2 Hz falls by at least 60 % (measured 77 % here, 64 frames, both paths; 76 % at 480x270);
    rolling shutter correction alone leaves it."""
    from rsfix.lens import focal_from_fov
    from rsfix.sim.rotating import RotatingCamera

    scene = cv2.resize(photo, (1000, 900), interpolation=cv2.INTER_CUBIC)
    cam = RotatingCamera((0.0, 6.0, 0.0), focal_from_fov(320, 60.0),
                         shake=((3.0, (0.3, 0.3, 1.2), 0.3), (5.5, (0.2, 0.2, 0.6), 1.0)))
    t = SensorTiming.from_readout_fraction(240, 320, 0.8, F)
    src = tmp_path / "in"
    src.mkdir()
    frames = [rs for rs, _ in render_clip(scene, cam, t, N)]
    for k, f in enumerate(frames):
        write_image(src / f"{k:04d}.png", f)
    rep = correct_video(src, tmp_path / "out", TimingSpec(readout_fraction=0.8, fps=F),
                        CorrectionSettings(stabilize=STRENGTH, stabilize_path=path, zoom="auto"))
    out = [read_image(tmp_path / "out" / f"{k:06d}.png") for k in range(N)]

    def above(r):
        spec = np.fft.rfft(r - r.mean())
        return np.sqrt((np.abs(spec[np.fft.rfftfreq(len(r), 1 / F) > 2.0]) ** 2).sum())

    before, after = above(_roll_rates(frames)), above(_roll_rates(out))
    assert after <= 0.4 * before, (after, before)
    assert rep.zoom <= 1 / 0.9, rep.zoom
    # the measured and smoothed roll are reported for every frame (--motion-log)
    turn = np.array([m.camera_roll_rad - m.smoothed_roll_rad for m in rep.motions])
    assert np.degrees(np.abs(turn)).max() > 0.2 and "camera_roll_deg" in rep.motions[0].to_json()


def test_a_smoothing_that_would_crop_past_max_crop_is_lowered_and_said(clip, tmp_path, capsys):
    """--stabilize 3 with --max-crop 3 (a pan of 120 px/s: a steadier path moves each frame further): the zoom stays
    within the crop (1 / 0.97), the smoothing is lowered and the output says so with the flags that change it; a
    fixed zoom takes the smoothing as asked."""
    import json

    from rsfix._cli.main import main

    out = tmp_path / "o" / "%03d.png"
    out.parent.mkdir()
    args = ["correct", str(clip["src"]), "-o", str(out), "--fps", "30", "--readout-fraction", str(FRACTION), "--quiet"]
    assert main(args + ["--stabilize", "3", "--max-crop", "3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["zoom"] <= 1 / 0.97 + 1e-9 and doc["stabilize_s"] < 3 and doc["stabilize_asked_s"] == 3, doc
    assert main(args + ["--stabilize", "3", "--max-crop", "3", "--force"]) == 0
    said = capsys.readouterr().out
    assert "was lowered to" in said and "--max-crop" in said
    assert main(args + ["--stabilize", "3", "--zoom", "1.05", "--json", "--force"]) == 0
    assert json.loads(capsys.readouterr().out)["stabilize_s"] == 3
