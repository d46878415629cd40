"""The dense model's working resolution (rsfix.dense.working): flow on a reduced grid, maps at full size."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from helpers import FPS, decode_y, luma, make_clip
from helpers import dense as settings

from rsfix import MotionPath, SensorTiming, TimingSpec, render_frame
from rsfix.dense import QUALITY, DenseSettings, correct_dense, dense_source_map
from rsfix.dense.flow import dense_flow_both
from rsfix.dense.velocity import measure_flows
from rsfix.dense.working import WorkingGrid, working_level, working_luma, working_settings
from rsfix.errors import InputError
from rsfix.evaluate.metrics import psnr

W, H = 320, 240
T = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)


def at(quality: str, width) -> DenseSettings:
    return replace(QUALITY[quality], working_width=width)


def test_working_level_halves_to_the_width_and_keeps_rows():
    assert working_level((1080, 1920), 640) == 2          # 480 wide
    assert working_level((2160, 3840), 640) == 3
    assert working_level((480, 640), 640) == 0
    assert working_level((768, 1024), 640) == 1           # 512
    assert working_level((1080, 1920), None) == 0
    assert working_level((100, 4000), 640) == 0           # never below 64 rows
    assert WorkingGrid((1081, 1921), 2).work == (271, 481)


def test_working_settings_keep_lengths_in_full_pixels_and_dis_grid():
    s = working_settings(QUALITY["best"], 2)
    assert s.fb_tolerance_px == QUALITY["best"].fb_tolerance_px / 4
    assert s.fill_sigma_px == QUALITY["best"].fill_sigma_px / 4
    assert s.flow.fusion_window_px == 9 and s.flow.fusion_window_px % 2 == 1
    assert working_settings(QUALITY["fast"], 2).flow.finest_scale == 0     # the fast preset stops at 1/4
    assert working_settings(QUALITY["balanced"], 2).flow.finest_scale == 0
    assert working_settings(QUALITY["fast"], 1).flow.finest_scale == 1
    assert working_settings(QUALITY["fast"], 0) is QUALITY["fast"]


@pytest.mark.parametrize("width", [0, 32, 100.5, True])
def test_a_working_width_below_the_minimum_is_refused(width):
    with pytest.raises(InputError, match="working_width"):
        DenseSettings(working_width=width)


@pytest.mark.parametrize("working_filter", ["gaussian", "area"])
def test_upsampled_map_is_the_full_grids_for_a_smooth_field(working_filter):
    """A velocity that varies linearly over the frame: the map solved on the working grid and upsampled
    matches the one solved at full size to a small fraction of a pixel, wherever the grid's pixels sit."""
    grid = WorkingGrid((H, W), 2, working_filter)
    h, w = grid.work
    o = grid.offset
    assert o == {"gaussian": 0.0, "area": 1.5}[working_filter]
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    full_v = np.dstack([300 + 0.4 * xx, -120 + 0.3 * yy]).astype(np.float32)
    wy, wx = np.mgrid[0:h, 0:w].astype(np.float32) * 4 + o  # working pixel p sits on full pixel 4 p + offset
    work_v = grid.velocity(np.dstack([300 + 0.4 * wx, -120 + 0.3 * wy]))
    assert work_v.shape[:2] == (h, w)
    a = (H - 1) / 2
    mx, my = grid.upsample(*dense_source_map(work_v, grid.row_time(T.row_time_s), grid.row(a)))
    fx, fy = dense_source_map(full_v, T.row_time_s, a)
    inner = (slice(int(np.ceil(o)), int(4 * (h - 1) + o) + 1), slice(int(np.ceil(o)), int(4 * (w - 1) + o) + 1))
    assert mx.shape == (H, W) and mx.dtype == np.float32
    assert np.abs(mx - fx)[inner].max() < 0.02 and np.abs(my - fy)[inner].max() < 0.02
    px, py = grid.upsample_points(*dense_source_map(work_v, grid.row_time(T.row_time_s), grid.row(a)),
                                  xx[inner].ravel(), yy[inner].ravel())
    assert np.abs(px - mx[inner].ravel()).max() < 0.01 and np.abs(py - my[inner].ravel()).max() < 0.01


def test_area_reduction_averages_whole_blocks_and_replicates_the_edge():
    """``area``: each working pixel is the mean of its 2**level block; a frame of odd size is padded with its
    edge to whole blocks (the grid's size is pyrDown's either way)."""
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (37, 53), dtype=np.uint8)
    out = working_luma(img, 2, "area")
    assert out.shape == WorkingGrid((37, 53), 2).work == (10, 14) == working_luma(img, 2).shape
    padded = np.pad(img.astype(np.float64), ((0, 3), (0, 3)), mode="edge")
    means = padded.reshape(10, 4, 14, 4).mean(axis=(1, 3))
    assert np.abs(out - means).max() <= 0.5 + 1e-9
    with pytest.raises(InputError, match="working filter"):
        DenseSettings(working_filter="bicubic")


def test_flows_of_a_reduced_frame_carry_its_size(texture):
    img = cv2.resize(texture, (640, 480))
    f, = measure_flows(img, [(np.roll(img, 4, axis=1), -1 / FPS)], at("fast", 320))
    assert f.flow.shape == (240, 320, 2) and f.full_shape == (480, 640)
    assert f.grid.level == 1
    assert abs(float(np.median(f.flow[..., 0])) - 2.0) < 0.2  # 4 full px = 2 working px
    with pytest.raises(InputError, match="no halving"):
        WorkingGrid.between((480, 640), (250, 320))


def test_warm_start_takes_the_given_flow_as_its_first_guess(texture):
    """A warm start from the true flow keeps DIS on it when the motion is beyond its coarse-to-fine reach."""
    a = cv2.cvtColor(texture, cv2.COLOR_RGB2GRAY)
    b = np.roll(a, 60, axis=1)
    s = QUALITY["fast"].flow
    true = np.zeros(a.shape + (2,), np.float32)
    true[..., 0] = 60
    cold, _ = dense_flow_both(a, b, s)
    warm, back = dense_flow_both(a, b, s, init=(true, -true))
    inner = (slice(40, -40), slice(80, -80))
    assert np.median(np.abs(warm[..., 0] - 60)[inner]) < 0.5
    assert np.median(np.abs(back[..., 0] + 60)[inner]) < 0.5
    assert np.median(np.abs(warm[..., 0] - 60)[inner]) < np.median(np.abs(cold[..., 0] - 60)[inner])


@pytest.mark.parametrize("trajectory", ["constant", "rigid", "accelerating"])
def test_a_frame_at_working_resolution_is_corrected_at_full_size(texture, trajectory):
    """Every trajectory on the working grid: a constant pan of 6 px per frame (3 working px) is corrected as at
    full resolution, to a small fraction of a level."""
    img = cv2.resize(texture, (640, 480))
    t = SensorTiming.from_readout_fraction(480, 640, 0.9, FPS)
    nb = [(np.roll(img, 6, axis=1), -1 / FPS), (np.roll(img, -6, axis=1), 1 / FPS)]
    out = {w: correct_dense(img, nb, t.row_time_s, 239.5, settings(at("balanced", w), trajectory=trajectory,
                                                                 hfov_deg=70.0 if trajectory == "rigid" else None))
           for w in (None, 320)}
    assert out[320].shape == img.shape and out[320].dtype == img.dtype
    inner = (slice(32, -32), slice(32, -32))
    assert psnr(out[320][inner], out[None][inner]) > 35


# -- against full-resolution flow on a simulated clip ------------------------------------------------------

def _scene(photo, frames: int):
    """A hand-held camera over the photo and a disc of the flipped photo moving its own way: RS frames and the
    global-shutter truth of each at its middle row's instant."""
    camera = MotionPath.shake((1.3, 2.9), (9.0, 4.0), frames, FPS, pan_px_s=(120.0, 20.0), seed=3)
    disc_path = MotionPath.shake((1.7,), (5.0,), frames, FPS, pan_px_s=(-240.0, 60.0), seed=4)
    disc = np.zeros(photo.shape[:2], np.uint8)
    cv2.circle(disc, (photo.shape[1] // 2, photo.shape[0] // 2), 60, 255, -1)
    disc = cv2.GaussianBlur(disc, (0, 0), 1.0)
    other = np.ascontiguousarray(photo[::-1, ::-1])

    def render(t0, tau):
        kw = dict(frame_time_s=t0, row_time_s=tau, size=(W, H), interp="linear")
        bg = render_frame(photo, camera, **kw).astype(np.float32)
        fg = render_frame(other, disc_path, **kw).astype(np.float32)
        k = render_frame(disc, disc_path, **kw)[..., None].astype(np.float32) / 255
        return (bg + k * (fg - bg) + 0.5).astype(np.uint8)

    tau, a = T.row_time_s, (H - 1) / 2
    return [render(i / FPS, tau) for i in range(frames)], [render(i / FPS + a * tau, 0.0) for i in range(frames)]


def test_best_measures_at_full_resolution():
    """``best`` measures DIS at its finest scale 0: any halving coarsens its grid (on the clip below, halved:
    -0.30 dB, measured), so it keeps full resolution; ``fast`` and ``balanced`` halve where DIS's grid is kept."""
    assert QUALITY["best"].working_width is None
    assert QUALITY["best"].flow.finest_scale == 0


@pytest.mark.parametrize("quality", ["fast", "balanced"])
def test_video_at_working_resolution_stays_near_full_resolution_flow(tmp_path, photo, quality):
    """Ground truth: on a simulated hand-held clip with two regions moving differently, the flow measured on
    the frame halved (160 x 120) corrects within 0.3 dB of the flow measured at full size, and far better
    than no correction (frames 1-4 of 6, a margin of 16 px left out)."""
    from rsfix.video.pipeline import correct_video

    frames, truths = _scene(photo, 6)
    src = tmp_path / "in.mp4"
    make_clip(src, frames)
    m = np.zeros((H, W), bool)
    m[16:-16, 16:-16] = True
    score = {}
    for width in (None, 160):
        out = tmp_path / f"{width}.mp4"
        correct_video(src, out, TimingSpec(readout_fraction=0.9), settings(at(quality, width)))
        ys = [y for y, _, _ in decode_y(out)]
        score[width] = np.mean([psnr(ys[i], luma(truths[i]), mask=m) for i in range(1, 5)])
    raw = np.mean([psnr(luma(frames[i]), luma(truths[i]), mask=m) for i in range(1, 5)])
    assert score[160] >= score[None] - 0.3, score
    assert score[160] >= raw + 3.0, (score, raw)
