"""The video pipeline (rsfix.video.pipeline) end to end on simulated clips with known motion."""

import json

import numpy as np
import pytest

from helpers import FPS, READOUT_MS, H, W, clip_frames, decode_y, interior, make_clip, trajectory_scores, vibration
from helpers import dense as settings
from helpers import luma as _luma

from rsfix import CorrectionSettings, EncodeOptions, MotionPath, SensorTiming, TimingSpec, WarpOptions, correct_still
from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image
from rsfix.stabilize.framing import auto_zoom
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_clip
from rsfix.media.probe import is_video_file
from rsfix.video.pipeline import correct_video

SPEC = TimingSpec(readout_ms=READOUT_MS)            # a video file says its frame rate
SPEC_FPS = TimingSpec(readout_ms=READOUT_MS, fps=FPS)  # an image sequence does not


@pytest.mark.parametrize("kind", ["constant", "changing"])
def test_video_matches_exact_per_frame_correction(tmp_path, texture, kind):
    n = 16
    if kind == "constant":
        path = MotionPath.constant((210.0, -75.0))
        true_v = np.tile([210.0, -75.0], (n, 1))
    else:
        k = np.arange(n + 1)
        true_v = np.stack([150 + 90 * np.sin(k / 3.0), -40 + 50 * np.cos(k / 4.0)], axis=1)
        path = MotionPath.per_frame(true_v, FPS)
    rs, gs, t = clip_frames(texture, path, n)
    src = tmp_path / "in.mp4"
    make_clip(src, rs)
    out = tmp_path / "out.mp4"
    rep = correct_video(src, out, SPEC, CorrectionSettings(warp=WarpOptions("cubic")), encode=EncodeOptions(crf=0, preset="ultrafast"))
    assert rep.frames == n and rep.uncorrected == 0
    decoded_in, decoded_out = decode_y(src), decode_y(out)
    assert len(decoded_out) == n
    mask = np.zeros((H, W), bool)
    mask[30:-30, 30:-30] = True
    gaps = []
    for i in range(n):
        exact = correct_still(decoded_in[i][0], t, CorrectionSettings(warp=WarpOptions("cubic")),
                              velocity=true_v[i]).image
        truth = _luma(gs[i])
        p_ours = psnr(decoded_out[i][0], truth, mask=mask)
        p_exact = psnr(exact, truth, mask=mask)
        p_raw = psnr(decoded_in[i][0], truth, mask=mask)
        assert p_ours >= p_exact - 1.5, (i, p_ours, p_exact)
        assert p_ours > p_raw + 6
        gaps.append(p_exact - p_ours)
    assert np.median(gaps) < 0.5


def test_image_sequences_odd_size_and_log(tmp_path, texture):
    t = SensorTiming.from_readout_ms(121, 161, READOUT_MS, fps=FPS)
    frames = [p[0] for p in render_clip(texture, MotionPath.constant((90.0, 20.0)), t, 6)]
    seq = tmp_path / "seq"
    seq.mkdir()
    for i, f in enumerate(frames):
        write_image(seq / f"f_{i:03d}.png", f)
    assert not is_video_file(seq / "f_000.png")
    out = tmp_path / "odd.mp4"
    log = tmp_path / "log.json"
    assert main(["correct", str(seq), "-o", str(out), "--fps", "30", "--readout-ms", "30", "--quiet",
                 "--motion-log", str(log), "--template", "8x8", "--search", "40x40"]) == 0
    assert is_video_file(out)
    dec = decode_y(out)
    assert len(dec) == 6 and dec[0][0].shape == (122, 162)  # padded to even (x264 takes whole chroma samples)
    assert main(["correct", str(seq), "-o", str(tmp_path / "odd.mkv"), "--fps", "30", "--readout-ms", "30", "--quiet",
                 "--codec", "ffv1", "--template", "8x8", "--search", "40x40"]) == 0
    assert decode_y(tmp_path / "odd.mkv")[0][0].shape == (121, 161)  # FFV1 takes the odd size as it is
    doc = json.loads(log.read_text())
    assert len(doc["frames"]) == 6 and all(f["valid"] for f in doc["frames"])
    outseq = tmp_path / "outseq" / "%04d.png"
    outseq.parent.mkdir()
    assert main(["correct", str(seq / "f_%03d.png"), "-o", str(outseq), "--fps", "30", "--readout-ms", "30",
                 "--quiet", "--motion-log", str(tmp_path / "log.csv"), "--template", "8x8", "--search",
                 "40x40"]) == 0
    assert read_image(tmp_path / "outseq" / "0005.png").shape == (121, 161, 3)
    assert (tmp_path / "log.csv").read_text().startswith("frame,time_s,dx_px")


@pytest.mark.parametrize("scan", ["bottom-to-top", "left-to-right"])
def test_scan_directions(tmp_path, texture, scan):
    # render in the sensor's own orientation (rows read top to bottom), then store as the camera would
    rows, cols = (H, W) if scan == "bottom-to-top" else (W, H)
    t = SensorTiming.from_readout_ms(rows, cols, READOUT_MS, fps=FPS)
    pairs = list(render_clip(texture, MotionPath.constant((160.0, 70.0)), t, 8))
    store = (lambda a: a[::-1]) if scan == "bottom-to-top" else (lambda a: np.swapaxes(a, 0, 1))
    rs = [np.ascontiguousarray(store(p[0])) for p in pairs]
    gs = [np.ascontiguousarray(store(p[1])) for p in pairs]
    src = tmp_path / "in"
    src.mkdir()
    for i, f in enumerate(rs):
        write_image(src / f"{i:03d}.png", f)
    out = tmp_path / "out"
    rep = correct_video(src, out, SPEC_FPS, CorrectionSettings(scan=scan, warp=WarpOptions("cubic")))
    assert rep.frames == 8
    mask = np.zeros(rs[0].shape[:2], bool)
    mask[30:-30, 30:-30] = True
    for i in (2, 5):
        fixed = read_image(out / f"{i:06d}.png")
        assert psnr(fixed, gs[i], mask=mask) > psnr(rs[i], gs[i], mask=mask) + 8


def test_zoom_auto_hides_borders(tmp_path, texture):
    rs, _, t = clip_frames(texture, MotionPath.constant((400.0, 150.0)), 6)
    src = tmp_path / "seq"
    src.mkdir()
    for i, f in enumerate(rs):
        write_image(src / f"{i:03d}.png", f)
    out = tmp_path / "out"
    rep = correct_video(src, out, SPEC_FPS, CorrectionSettings(warp=WarpOptions(border="constant"), zoom="auto"))
    assert 1.0 < rep.zoom < 1.3
    for i in range(6):
        img = read_image(out / f"{i:06d}.png")
        assert not np.any(np.all(img[[0, -1]] == 0, axis=-1)) and not np.any(np.all(img[:, [0, -1]] == 0, axis=-1))
    plain = tmp_path / "plain"
    correct_video(src, plain, SPEC_FPS, CorrectionSettings(warp=WarpOptions(border="constant")))
    img = read_image(plain / "000003.png")
    assert np.any(np.all(img == 0, axis=-1))  # without zoom the constant border shows
    a = np.array([[1.0, 0.1, -12.0], [0.0, 1.05, -6.0]])
    z = auto_zoom([a], 320, 240)
    assert z > 1.0


@pytest.mark.parametrize("quality", ["fast", "balanced", "best"])
def test_dense_on_a_video_file(tmp_path, texture, quality):
    """Decoded planes carry line padding (here 232 wide): the dense path must handle them (balanced also
    blends the neighbours' YUV views; best checks each pair's flows forward-backward)."""
    t = SensorTiming.from_readout_ms(176, 232, READOUT_MS, fps=FPS)
    pairs = list(render_clip(texture, MotionPath.constant((150.0, 40.0)), t, 6))
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, [p[0] for p in pairs])
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--model", "dense", "--quality", quality,
                 "--quiet", "--crf", "0", "--preset", "ultrafast", "--template", "8x8", "--search", "40x40"]) == 0
    dec = decode_y(out)
    assert len(dec) == 6
    m = np.zeros((176, 232), bool)
    m[24:-24, 24:-24] = True
    for i in (0, 3, 5):
        truth, raw = _luma(pairs[i][1]), decode_y(src)[i][0]
        assert psnr(dec[i][0], truth, mask=m) > psnr(raw, truth, mask=m) + 6


def test_dense_video(tmp_path, texture):
    t = SensorTiming.from_readout_ms(240, 320, 30.0, fps=FPS)
    pairs = list(render_clip(texture, MotionPath.constant((200.0, 60.0)), t, 5))
    src = tmp_path / "in"
    src.mkdir()
    for i, (rs, _) in enumerate(pairs):
        write_image(src / f"{i:03d}.png", rs)
    out = tmp_path / "out"
    rep = correct_video(src, out, TimingSpec(readout_ms=30.0, fps=FPS), settings("fast"))
    assert rep.frames == 5 and rep.uncorrected == 0
    m = interior()
    for i in (0, 2, 4):  # the ends (one neighbour) and the middle (two)
        fixed = read_image(out / f"{i:06d}.png")
        assert psnr(fixed, pairs[i][1], mask=m) > psnr(pairs[i][0], pairs[i][1], mask=m) + 10
    # zoom: every view's map goes through the zoom grid, so the result is the unzoomed one, zoomed
    from rsfix.stabilize.framing import zoom_grid
    from rsfix.image.sampling import remap_image

    zoomed = tmp_path / "zoomed"
    correct_video(src, zoomed, TimingSpec(readout_ms=30.0, fps=FPS), settings(zoom=1.1))
    plain = tmp_path / "plain"
    correct_video(src, plain, TimingSpec(readout_ms=30.0, fps=FPS), settings())
    for i in (0, 2, 4):
        expect = remap_image(read_image(plain / f"{i:06d}.png"), *zoom_grid(1.1, 320, 240))
        assert psnr(read_image(zoomed / f"{i:06d}.png"), expect, mask=m) > 40


def test_global_video_follows_a_vibration(tmp_path, photo):
    """The paper's global model in video with --trajectory accelerating: a per-row map from the
    velocity changing between the pairs before and after each frame (5 Hz vibration, measured
    34.4 -> 36.6 dB over 18 frames)."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)
    clip = list(render_clip(photo, vibration(5.0, 300.0, frames=10), t, 10))
    scores = trajectory_scores(tmp_path, [p[0] for p in clip], [p[1] for p in clip], ["--readout-fraction", "0.9"],
                               ("constant", "accelerating"))
    gain = scores["accelerating"][1:-1] - scores["constant"][1:-1]
    assert gain.mean() > 1.0, gain
    assert abs(scores["accelerating"][0] - scores["constant"][0]) < 0.01  # the ends: no acceleration


def test_the_sharpness_kept_is_measured_as_the_clip_is_corrected(tmp_path, texture):
    """VideoReport.sharpness_kept (every 5th frame, output detail over the input's): a known motion of zero keeps
    every pixel (1.0); a slow pan's correction (rows shifted by fractions of a pixel) softens through bilinear
    sampling (measured 0.957) and keeps the detail through the default cubic-clamped kernel (1.006)."""
    frames, _, _ = clip_frames(texture, MotionPath.constant((0.0, 0.0)), 12)
    src = tmp_path / "in"
    src.mkdir()
    for k, f in enumerate(frames):
        write_image(src / f"{k:03d}.png", f)
    spec = TimingSpec(readout_ms=READOUT_MS, fps=FPS)
    rep = correct_video(src, tmp_path / "a", spec, velocity=(0.0, 0.0), force=True)
    assert rep.sharpness_kept["frames"] == 3 and rep.sharpness_kept["min"] == pytest.approx(1.0, abs=1e-6)
    pan = (15.0, 0.0)
    soft = correct_video(src, tmp_path / "b", spec, CorrectionSettings(warp=WarpOptions("linear")), velocity=pan,
                         force=True).sharpness_kept
    sharp = correct_video(src, tmp_path / "c", spec, velocity=pan, force=True).sharpness_kept
    assert soft["mean"] < 0.99 and sharp["mean"] > soft["mean"] + 0.02, (soft, sharp)
