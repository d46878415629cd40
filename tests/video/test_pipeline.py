"""Video end to end on simulated clips with known motion."""

import json
from fractions import Fraction

import av
import numpy as np
import pytest

from rsfix import (CorrectionSettings, EncodeOptions, MotionOptions, MotionPath, SensorTiming, TimingSpec,
                   WarpOptions, correct_image)
from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image
from rsfix.sim.metrics import psnr
from rsfix.sim.simulate import render_clip
from rsfix.video.temporal import MotionTracker
from rsfix.rs.framing import auto_zoom
from rsfix.video.pipeline import correct_video
from rsfix.video.io import is_video_file

FPS = 30
READOUT_MS = 30.0
W, H = 320, 240


def make_clip(path, frames, *, fps=FPS, audio=False, rotation=0, pts=None, crf=0, size=None):
    """Encode RGB frames (H.264, lossless by default), optionally with AAC audio and rotation."""
    out = av.open(str(path), "w")
    out.metadata["title"] = "rsfix test clip"
    vs = out.add_stream("libx264", rate=fps)
    h, w = frames[0].shape[:2]
    vs.width, vs.height, vs.pix_fmt = w, h, "yuv420p"
    vs.codec_context.time_base = Fraction(1, 90000)
    vs.options = {"crf": str(crf), "preset": "ultrafast"}
    if rotation:
        vs.set_display_rotation(rotation)
    if audio:
        aus = out.add_stream("aac", rate=48000)
        aus.layout = "mono"
    for i, img in enumerate(frames):
        f = av.VideoFrame.from_ndarray(img, format="rgb24")
        f.pts = int(round((pts[i] if pts is not None else i / fps) * 90000))
        f.time_base = Fraction(1, 90000)
        for p in vs.encode(f):
            out.mux(p)
    for p in vs.encode():
        out.mux(p)
    if audio:
        n = int(48000 * len(frames) / fps)
        t = np.arange(n) / 48000
        samples = (0.3 * np.sin(2 * np.pi * 440 * t)).astype(np.float32)
        for k in range(0, n - 1024, 1024):
            af = av.AudioFrame.from_ndarray(samples[k:k + 1024].reshape(1, -1), format="fltp", layout="mono")
            af.sample_rate, af.pts = 48000, k
            for p in aus.encode(af):
                out.mux(p)
        for p in aus.encode():
            out.mux(p)
    out.close()


def decode_y(path):
    c = av.open(str(path))
    out = [(f.to_ndarray(format="gray"), f.time, f.rotation) for f in c.decode(video=0)]
    c.close()
    return out


def clip_frames(scene, path: MotionPath, n):
    t = SensorTiming.from_readout_ms(H, W, READOUT_MS, fps=FPS)
    pairs = list(render_clip(scene, path, t, n))
    return [p[0] for p in pairs], [p[1] for p in pairs], t


def _luma(img):
    import cv2

    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


def trajectory_scores(tmp_path, frames, truths, options, trajectories, *, fps=FPS) -> dict:
    """Encode ``frames`` (RGB), correct the clip with each of ``trajectories`` through the command line
    (plus ``options``), and score each frame's luma against ``truths`` (RGB, one per frame), a 16 px
    margin left out: ``{trajectory: array of PSNR}``."""
    src = tmp_path / "in.mp4"
    make_clip(src, frames, fps=fps)
    h, w = frames[0].shape[:2]
    m = np.zeros((h, w), bool)
    m[16:-16, 16:-16] = True
    scores = {}
    for tr in trajectories:
        out = tmp_path / f"{tr}.mp4"
        assert main(["correct", str(src), "-o", str(out), *options, "--trajectory", tr,
                     "--quiet", "--crf", "0", "--preset", "ultrafast"]) == 0
        dec = decode_y(out)
        assert len(dec) == len(frames)
        scores[tr] = np.array([psnr(f, _luma(t), mask=m) for (f, _, _), t in zip(dec, truths)])
    return scores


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
        exact = correct_image(decoded_in[i][0], velocity=true_v[i], timing=t, warp=WarpOptions("cubic"))
        truth = _luma(gs[i])
        p_ours = psnr(decoded_out[i][0], truth, mask=mask)
        p_exact = psnr(exact, truth, mask=mask)
        p_raw = psnr(decoded_in[i][0], truth, mask=mask)
        assert p_ours >= p_exact - 1.5, (i, p_ours, p_exact)
        assert p_ours > p_raw + 6
        gaps.append(p_exact - p_ours)
    assert np.median(gaps) < 0.5


def test_timestamps_audio_rotation_metadata(tmp_path, texture):
    n = 20
    rs, _, _ = clip_frames(texture, MotionPath.constant((120.0, 30.0)), n)
    pts = np.cumsum([0] + [1 / 30 if i % 3 else 1 / 20 for i in range(n - 1)])  # variable frame rate
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, rs, audio=True, rotation=90, pts=pts)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet", "--crf", "30",
                 "--preset", "ultrafast"]) == 0
    a, b = decode_y(src), decode_y(out)
    assert len(a) == len(b) == n
    assert np.allclose([x[1] for x in a], [x[1] for x in b], atol=1e-6)
    assert all(x[2] == 90 for x in b)
    ca, cb = av.open(str(src)), av.open(str(out))
    assert cb.metadata.get("title") == "rsfix test clip"
    pa = [bytes(p) for p in ca.demux(audio=0) if p.size]
    pb = [bytes(p) for p in cb.demux(audio=0) if p.size]
    assert len(pa) > 10 and pa == pb
    ca.close()
    cb.close()


def test_corrupt_and_truncated(tmp_path, texture, capsys):
    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 8)
    src = tmp_path / "in.mp4"
    make_clip(src, rs)
    data = src.read_bytes()
    trunc = tmp_path / "trunc.mp4"
    trunc.write_bytes(data[: len(data) // 2])
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\x00\x00\x00\x18ftypisom" + bytes(range(256)) * 40)
    for bad in (trunc, junk):
        out = tmp_path / "out.mp4"
        code = main(["correct", str(bad), "-o", str(out), "--readout-ms", "30", "--quiet"])
        err = capsys.readouterr().err
        assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert not out.exists() and not list(tmp_path.glob(".out*"))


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
    assert len(dec) == 6 and dec[0][0].shape == (122, 162)  # padded to even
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


@pytest.mark.parametrize("bad", ["unrelated", "shifted"])
def test_tracker_robust_to_one_bad_pair(texture, bad):
    """Replace one frame by an unrelated image (no reliable motion) or shift it by 12 px (a valid but
    wrong estimate for both its pairs): the check keeps every other frame's velocity."""
    rs, _, t = clip_frames(texture, MotionPath.constant((200.0, 50.0)), 10)
    from helpers import textured

    rs[5] = textured((240, 320), seed=99) if bad == "unrelated" else np.roll(rs[5], 12, axis=1)
    for smooth in (True, False):
        tr = MotionTracker(t.row_time_s, smooth=smooth)
        ms = []
        for i, f in enumerate(rs):
            ms += tr.push(i / FPS, _luma(f))
        ms += tr.finish()
        assert [m.index for m in ms] == list(range(10))
        v = np.array([m.velocity_px_s for m in ms])
        good = np.hypot(*(v - [200.0, 50.0]).T) < 3.0
        if smooth:
            assert good[[0, 1, 2, 3, 4, 6, 7, 8, 9]].all()  # only the replaced frame itself may be off
        else:
            assert not good.all()  # without smoothing the bad pairs show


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


def test_interrupt_leaves_no_output(tmp_path, texture, monkeypatch):
    """Ctrl-C in the middle of a clip: no output file, no temporary file left behind."""
    import rsfix.video.io as vio

    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 8)
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, rs)
    real = vio.VideoWriter.write
    calls = {"n": 0}

    def interrupted(self, frame):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        real(self, frame)

    monkeypatch.setattr(vio.VideoWriter, "write", interrupted)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet"]) == 130
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["in.mp4"]


def test_other_encoder(tmp_path, texture):
    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 5)
    src, out = tmp_path / "in.mp4", tmp_path / "out.mkv"
    make_clip(src, rs)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet", "--codec", "mpeg4"]) == 0
    c = av.open(str(out))
    assert c.streams.video[0].codec_context.name == "mpeg4" and len(list(c.decode(video=0))) == 5
    c.close()
    assert main(["correct", str(src), "-o", str(tmp_path / "x.mp4"), "--readout-ms", "30", "--quiet", "--codec",
                 "no-such-codec"]) == 1
    assert not (tmp_path / "x.mp4").exists()


def test_simulate_clip_cli(tmp_path, capsys):
    from rsfix.sim.demo import sample_image

    src = tmp_path / "photo.png"
    write_image(src, sample_image())
    path = tmp_path / "path.csv"
    path.write_text("vx,vy\n" + "\n".join(f"{100 + 20 * k},{-10 * k}" for k in range(6)) + "\n")
    rs, gs = tmp_path / "rs.mp4", tmp_path / "gs.mp4"
    assert main(["simulate", str(src), "-o", str(rs), "--truth", str(gs), "--path", str(path), "--fps", "25",
                 "--readout-ms", "30", "--frames", "8", "--size", "200x150", "--crf", "0"]) == 0
    a, b = decode_y(rs), decode_y(gs)
    assert len(a) == len(b) == 8 and a[0][0].shape == (150, 200)
    assert np.allclose([x[1] for x in a], np.arange(8) / 25, atol=1e-6)
    # motion measured on the clip matches the path: frame 3 -> 4 moves about (160, -30) px/s / 25 fps
    from rsfix import estimate_motion

    d = estimate_motion(a[3][0], a[4][0], MotionOptions(template=(8, 8), search=(40, 40))).global_px
    assert np.allclose(d, [160 / 25, -30 / 25], atol=0.5)
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\nthree,4\n")
    capsys.readouterr()
    assert main(["simulate", str(src), "-o", str(tmp_path / "x.mp4"), "--path", str(bad), "--fps", "25",
                 "--readout-ms", "30"]) == 1
    assert "vx,vy" in capsys.readouterr().err and not (tmp_path / "x.mp4").exists()


def test_tracker_keeps_a_vibrating_camera(photo):
    """A pan with a 5 Hz vertical vibration at 30 fps: the velocity swings by up to 260 px/s from
    pair to pair, and every estimate is right.  The check must not take them for outliers (with a
    fixed tolerance it dropped them all and the clip was corrected to 25.3 dB instead of 34.4 dB)."""
    from test_accelerating import vibration

    t = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)
    clip = list(render_clip(photo, vibration(5.0, 300.0, frames=14), t, 14))
    tr = MotionTracker(t.row_time_s)
    ms = []
    for i, (f, _) in enumerate(clip):
        ms += tr.push(i / FPS, _luma(f))
    ms += tr.finish()
    assert all(m.pairs_used == 2 for m in ms[1:-1]), [m.pairs_used for m in ms]
    pairs = np.array(tr.pair_v)
    v = np.array([m.velocity_px_s for m in ms])
    np.testing.assert_allclose(v[1:-1], (pairs[:-1] + pairs[1:]) / 2, atol=1e-6)
