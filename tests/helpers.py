"""Shared test helpers (the one module tests import from each other): seeded scenes, settings shorthands,
masks, exactly simulated scenes and clips, and encoding / decoding of test videos.

``conftest.py`` puts this folder on ``sys.path``, so every test folder imports it as ``helpers``.
"""

from __future__ import annotations

from fractions import Fraction

import cv2
import numpy as np

from rsfix import CorrectionSettings, MotionPath, SensorTiming, WarpOptions, render_frame, render_global_shutter
from rsfix.sim.simulate import render_clip

# -- scenes and settings ----------------------------------------------------------------


def textured(shape=(400, 520), seed=0, sigma=1.5, channels=3) -> np.ndarray:
    """Band-limited random texture (uint8), so sub-pixel sampling is well defined."""
    rng = np.random.default_rng(seed)
    img = rng.random(shape + ((channels,) if channels > 1 else ())).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255 + 0.5).astype(np.uint8)


def dense(quality="balanced", trajectory="constant", **kw) -> CorrectionSettings:
    """The dense model's settings with ``quality`` (a name or a DenseSettings) and ``trajectory``."""
    return CorrectionSettings(model="dense", quality=quality, trajectory=trajectory, **kw)


def warp(interp="linear", border="replicate") -> WarpOptions:
    return WarpOptions(interp, border)


def luma(img: np.ndarray) -> np.ndarray:
    """OpenCV's luma of an RGB uint8 frame (what a decoded test clip's Y plane is compared with)."""
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


def interior(top=24, bottom=-24, left=24, right=-24, shape=(240, 320)) -> np.ndarray:
    """Mask of a 240 x 320 frame without its borders (slice bounds as given)."""
    m = np.zeros(shape, bool)
    m[top:bottom, left:right] = True
    return m


# -- exactly simulated scenes -----------------------------------------------------------


def two_regions(scene, v_top, v_bottom, timing: SensorTiming):
    """Top half of a 320 x 240 frame moves with v_top, bottom half with v_bottom (horizontal motion: the
    regions never mix).  Returns the two rolling-shutter frames and the truth of the second at the
    middle row's instant."""
    size = (320, 240)
    fps, tau, a = timing.fps, timing.row_time_s, (timing.rows - 1) / 2
    out = []
    for i in (0, 1):
        top = render_frame(scene, MotionPath.constant(v_top), frame_time_s=i / fps, row_time_s=tau, size=size)
        bot = render_frame(scene, MotionPath.constant(v_bottom), frame_time_s=i / fps, row_time_s=tau, size=size)
        out.append(np.where(np.arange(240)[:, None, None] < 120, top, bot))
    t = 1 / fps + a * tau
    gs_top = render_global_shutter(scene, v_top, t, size)
    gs_bot = render_global_shutter(scene, v_bottom, t, size)
    return out, np.where(np.arange(240)[:, None, None] < 120, gs_top, gs_bot)


def vibration(freq_hz, amp_px_s, pan_px_s=200.0, frames=5, fps=30.0) -> MotionPath:
    """A pan with a vertical vibration ``amp sin(2 pi f t)`` (jello), as finely sampled knots."""
    t = np.linspace(-0.1, frames / fps + 0.1, 400)
    pos = np.stack([pan_px_s * t, amp_px_s / (2 * np.pi * freq_hz) * (1 - np.cos(2 * np.pi * freq_hz * t))], -1)
    return MotionPath(t, pos)


#: A uniformly accelerating translation: velocity at t = 0 (px/s) and acceleration (px/s^2; the velocity
#: changes by (-50, +80) px/s per frame at 30 fps).
ACCEL_V0 = np.array([240.0, -90.0])
ACCEL_ACC = np.array([-1500.0, 2400.0])


def accelerating_position(t):
    """Content displacement of the uniformly accelerating translation, p(t) = v0 t + acc t^2 / 2."""
    t = np.asarray(t, np.float64)[..., None]
    return ACCEL_V0 * t + 0.5 * ACCEL_ACC * t * t


def accelerating_path(frames, fps=30.0) -> MotionPath:
    t = np.linspace(-0.1, frames / fps + 0.1, 600)
    return MotionPath(t, accelerating_position(t))


# -- test videos ------------------------------------------------------------------------

#: The test clips' frame rate, readout time and size.
FPS = 30
READOUT_MS = 30.0
W, H = 320, 240


def make_clip(path, frames, *, fps=FPS, audio=False, rotation=0, pts=None, crf=0, size=None):
    """Encode RGB frames (H.264, lossless by default), optionally with AAC audio and rotation."""
    import av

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
    """``[(luma plane, time in s, rotation)]`` of every frame of a video file."""
    import av

    c = av.open(str(path))
    out = [(f.to_ndarray(format="gray"), f.time, f.rotation) for f in c.decode(video=0)]
    c.close()
    return out


def clip_frames(scene, path: MotionPath, n):
    """``n`` rolling-shutter frames, their truths and the timing of a W x H clip at FPS, READOUT_MS."""
    from rsfix.sim.simulate import render_clip

    t = SensorTiming.from_readout_ms(H, W, READOUT_MS, fps=FPS)
    pairs = list(render_clip(scene, path, t, n))
    return [p[0] for p in pairs], [p[1] for p in pairs], t


def trajectory_scores(tmp_path, frames, truths, options, trajectories, *, fps=FPS) -> dict:
    """Encode ``frames`` (RGB), correct the clip with each of ``trajectories`` through the command line
    (plus ``options``), and score each frame's luma against ``truths`` (RGB, one per frame), a 16 px
    margin left out: ``{trajectory: array of PSNR}``."""
    from rsfix._cli.main import main
    from rsfix.evaluate.metrics import psnr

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
        scores[tr] = np.array([psnr(f, luma(t), mask=m) for (f, _, _), t in zip(dec, truths)])
    return scores


def shots(photo):
    """Three shots of different scenes and motions: (rolling-shutter frames, global-shutter truths)."""
    darker = (photo.astype(np.float32) * 0.55).astype(np.uint8)
    tex = textured((700, 900), seed=11, sigma=3.0)
    out = []
    for scene, v, n in ((photo, (300.0, 60.0), 5), (tex, (-250.0, 120.0), 4), (darker[::-1], (40.0, -210.0), 5)):
        timing = SensorTiming.from_readout_ms(240, 320, 30.0, fps=30.0)
        pairs = list(render_clip(scene, MotionPath.constant(v), timing, n))
        out.append(([p[0] for p in pairs], [p[1] for p in pairs]))
    return out


# -- stabilisation: the output's path, measured independently of rsfix -------------------------------------


def tracked_path(frames) -> np.ndarray:
    """The content's position in each frame (K, 2): the median Lucas-Kanade motion of corners in the centre
    of consecutive frames, summed."""
    y = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]
    steps = []
    for a, b in zip(y, y[1:]):
        p0 = cv2.goodFeaturesToTrack(a[40:-40, 40:-40], 200, 0.01, 6) + np.float32([40, 40])
        p1, st, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, winSize=(21, 21), maxLevel=3)
        steps.append(np.median((p1 - p0)[st[:, 0] == 1, 0], axis=0))
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def motion_above(p: np.ndarray, hz: float, fps: float = FPS) -> float:
    """RMS of a path's motion above ``hz`` (linear trend removed, Hann window)."""
    k = np.arange(len(p))
    rest = p - np.array([np.polyval(np.polyfit(k, p[:, c], 1), k) for c in (0, 1)]).T
    spec = np.fft.rfft(rest * np.hanning(len(p))[:, None], axis=0)
    return float(np.sqrt((np.abs(spec[np.fft.rfftfreq(len(p), 1 / fps) > hz]) ** 2).sum()))


def octave_texture(size: int, seed: int = 0) -> np.ndarray:
    """Colour noise with structure at every scale from a quarter of the image to two pixels, each octave as strong
    (the harness's generated content: :mod:`rsfix.evaluate.harness`)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((size, size, 3))
    for octave in range(2, int(np.log2(size))):
        n = 2 ** octave
        img += cv2.resize(rng.random((n, n, 3)), (size, size), interpolation=cv2.INTER_CUBIC)
    return ((img - img.min()) / (np.ptp(img) + 1e-9) * 255).astype(np.uint8)
