"""Dense model against exact simulation."""

import numpy as np
import pytest

from helpers import dense as settings

from rsfix import (MotionPath, SensorTiming, TimingSpec, correct_image, render_frame, render_global_shutter,
                   simulate_rolling_shutter)
from rsfix.dense import QUALITY, correct_dense, dense_source_map
from rsfix.dense.velocity import resample_velocity, velocity_from_flow
from rsfix.sim.metrics import psnr
from rsfix.rs.model import RollingShutterModel

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
A = 119.5


def interior(top=24, bottom=-24, left=24, right=-24):
    m = np.zeros((240, 320), bool)
    m[top:bottom, left:right] = True
    return m


def test_constant_field_is_the_affine_model():
    v = np.array([-420.0, 260.0])
    field = np.broadcast_to(v.astype(np.float32), (240, 320, 2)).copy()
    mx, my = dense_source_map(field, T.row_time_s, A, iterations=12)
    aff = RollingShutterModel(v[0], v[1], T.row_time_s, A).affine()
    gx, gy = np.meshgrid(np.arange(320.0), np.arange(240.0))
    ex = aff[0, 0] * gx + aff[0, 1] * gy + aff[0, 2]
    ey = aff[1, 0] * gx + aff[1, 1] * gy + aff[1, 2]
    assert np.abs(mx - ex).max() < 1e-3 and np.abs(my - ey).max() < 1e-3


def test_velocity_from_flow_inverts_the_timing():
    # content moving at v: between frames dt apart, a point at row r1 moved v (dt + (r1 - r0) tau)
    v = np.array([300.0, 120.0])
    d = v / F / (1 - v[1] * T.row_time_s)  # exact displacement to the next frame
    flow = np.broadcast_to(d.astype(np.float32), (4, 4, 2))
    assert np.allclose(velocity_from_flow(flow, 1 / F, T.row_time_s, later=True)[0, 0], v, rtol=1e-5)
    assert np.allclose(velocity_from_flow(-flow, 1 / F, T.row_time_s, later=False)[0, 0], v, rtol=1e-5)


@pytest.mark.parametrize("quality", list(QUALITY))
def test_dense_agrees_with_affine_on_constant_motion(texture, quality):
    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    glob = correct_image(rs1, velocity=v, timing=T)
    dense = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(quality))
    m = interior()
    p_glob, p_dense = psnr(glob, truth, mask=m), psnr(dense, truth, mask=m)
    assert abs(p_glob - p_dense) <= 0.5, (p_glob, p_dense)


def _two_regions(scene, v_top, v_bottom):
    """Top half moves with v_top, bottom half with v_bottom (horizontal motion: the regions never mix)."""
    size = (320, 240)
    out = []
    for i in (0, 1):
        top = render_frame(scene, MotionPath.constant(v_top), frame_time_s=i / F, row_time_s=T.row_time_s, size=size)
        bot = render_frame(scene, MotionPath.constant(v_bottom), frame_time_s=i / F, row_time_s=T.row_time_s,
                           size=size)
        out.append(np.where(np.arange(240)[:, None, None] < 120, top, bot))
    t = 1 / F + A * T.row_time_s
    gs_top = render_global_shutter(scene, v_top, t, size)
    gs_bot = render_global_shutter(scene, v_bottom, t, size)
    return out, np.where(np.arange(240)[:, None, None] < 120, gs_top, gs_bot)


def test_two_regions_moving_differently(texture):
    """The paper's Fig. 13 case: one global velocity cannot correct both regions; the dense model does."""
    from rsfix import estimate_motion
    from rsfix.rs.scaler import displacement_to_velocity

    (rs0, rs1), truth = _two_regions(texture, (330.0, 0.0), (-270.0, 0.0))
    est = estimate_motion(rs0, rs1)
    glob = correct_image(rs1, velocity=displacement_to_velocity(est.global_px, T), timing=T) \
        if est.global_px is not None else rs1
    dense = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings())
    regions = {"top": interior(24, 100), "bottom": interior(140, -24)}
    gains_dense = {k: psnr(dense, truth, mask=m) - psnr(rs1, truth, mask=m) for k, m in regions.items()}
    gains_glob = {k: psnr(glob, truth, mask=m) - psnr(rs1, truth, mask=m) for k, m in regions.items()}
    assert min(gains_dense.values()) > 8.0, gains_dense
    assert min(gains_glob.values()) < 3.0, gains_glob


def test_resample_velocity_scales_to_the_capture_grid():
    v = np.zeros((120, 160, 2), np.float32)
    v[..., 0], v[..., 1] = 10.0, -4.0
    r = resample_velocity(v, (320, 240))
    assert r.shape == (240, 320, 2) and np.allclose(r[..., 0], 20.0) and np.allclose(r[..., 1], -8.0)


def test_dense_video(tmp_path, texture):
    from rsfix.image.io import read_image, write_image
    from rsfix.sim.simulate import render_clip
    from rsfix.video.pipeline import correct_video

    t = SensorTiming.from_readout_ms(240, 320, 30.0, fps=F)
    pairs = list(render_clip(texture, MotionPath.constant((200.0, 60.0)), t, 5))
    src = tmp_path / "in"
    src.mkdir()
    for i, (rs, _) in enumerate(pairs):
        write_image(src / f"{i:03d}.png", rs)
    out = tmp_path / "out"
    rep = correct_video(src, out, TimingSpec(readout_ms=30.0, fps=F), settings("fast"))
    assert rep.frames == 5 and rep.uncorrected == 0
    m = interior()
    for i in (0, 2, 4):  # the ends (one neighbour) and the middle (two)
        fixed = read_image(out / f"{i:06d}.png")
        assert psnr(fixed, pairs[i][1], mask=m) > psnr(pairs[i][0], pairs[i][1], mask=m) + 10
    # zoom: every view's map goes through the zoom grid, so the result is the unzoomed one, zoomed
    from rsfix.rs.framing import zoom_grid
    from rsfix.image.sampling import remap_image

    zoomed = tmp_path / "zoomed"
    correct_video(src, zoomed, TimingSpec(readout_ms=30.0, fps=F), settings(zoom=1.1))
    plain = tmp_path / "plain"
    correct_video(src, plain, TimingSpec(readout_ms=30.0, fps=F), settings())
    for i in (0, 2, 4):
        expect = remap_image(read_image(plain / f"{i:06d}.png"), *zoom_grid(1.1, 320, 240))
        assert psnr(read_image(zoomed / f"{i:06d}.png"), expect, mask=m) > 40


def test_content_that_left_the_frame_comes_from_the_neighbour(photo):
    """Fast leftward motion: the bottom-left of the anchor-instant view was out of rs_1's frame, but rs_0 saw it."""
    from rsfix.dense import dense_source_map, neighbour_maps, velocity_field
    from rsfix.image.sampling import outside
    from rsfix.image.sampling import remap_image

    v = (-900.0, 0.0)  # 30 px/frame to the left
    rs0, rs1 = simulate_rolling_shutter(photo, v, T, frames=2)
    truth = render_global_shutter(photo, v, 1 / F + A * T.row_time_s, (320, 240))
    field = velocity_field(rs1, [(rs0, -1 / F)], T.row_time_s, quality="balanced").velocity
    mx, my = dense_source_map(field, T.row_time_s, A)
    (nx, ny), = neighbour_maps(field, mx, my, [-1 / F], T.row_time_s)
    use = outside(mx, my) & ~outside(nx, ny)
    assert use[200:, :5].all() and not use[:100].any()  # bottom-left only, as the model says
    filled = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings())
    unfilled = remap_image(rs1, mx, my)
    assert psnr(filled, truth, mask=use) > 30.0
    assert psnr(filled, truth, mask=use) > psnr(unfilled, truth, mask=use) + 10


def test_view_fractions_weigh_views_by_agreement():
    from rsfix.dense import view_fractions

    h, w = 4, 6
    inside = (np.zeros((h, w), np.float32), np.zeros((h, w), np.float32))  # every source at pixel (0, 0)
    off = (np.full((h, w), -5.0, np.float32), np.zeros((h, w), np.float32))
    own = np.full((h, w), 100, np.uint8)
    same, differs = own.copy(), own + np.uint8(20)
    (f,) = view_fractions(own, inside, [(same, inside)], 20.0)
    assert np.allclose(f, 0.5)  # two equal views: their mean
    (f,) = view_fractions(own, inside, [(differs, inside)], 20.0)
    assert np.allclose(f, np.exp(-1) / (1 + np.exp(-1)))
    (f,) = view_fractions(own, inside, [(differs, inside)], None)
    assert not f.any()  # no blending: the frame's own view stays
    (f,) = view_fractions(own, off, [(differs, inside)], None)
    assert np.all(f == 1)  # the frame did not see the point: the neighbour's view
    f1, f2 = view_fractions(own, inside, [(same, off), (same, inside)], 20.0)
    assert not f1.any() and np.allclose(f2, 0.5)  # a neighbour that did not see it adds nothing


def test_mix_images_keeps_dtype_and_ends():
    from rsfix.image.sampling import mix_images

    a = np.array([[0, 1000], [65535, 7]], np.uint16)
    b = np.array([[10, 0], [0, 8]], np.uint16)
    assert np.array_equal(mix_images(a, b, np.zeros((2, 2), np.float32)), a)
    assert np.array_equal(mix_images(a, b, np.ones((2, 2), np.float32)), b)
    half = mix_images(a, b, np.full((2, 2), 0.5, np.float32))
    assert half.dtype == np.uint16 and half.tolist() == [[5, 500], [32768, 8]]
    img = np.arange(8 * 8 * 3, dtype=np.uint8).reshape(8, 8, 3)
    frac = np.zeros((8, 8), np.float32)
    frac[2, 5] = 0.25  # one pixel: the sparse path must give what the formula gives
    sparse = mix_images(img, 255 - img, frac)
    expect = img.copy()
    expect[2, 5] = np.rint(img[2, 5] + 0.25 * (255.0 - 2 * img[2, 5].astype(np.float32)))
    assert np.array_equal(sparse, expect)
    rgb = np.zeros((2, 2, 3), np.float32)
    assert mix_images(rgb, rgb + 1, np.full((2, 2), 0.25, np.float32)).dtype == np.float32


@pytest.mark.parametrize("noise", [0.0, 4.0])
def test_blending_neighbour_views(texture, noise):
    """Exact frames: the neighbour's view agrees, blending costs nothing.  Sensor noise (sigma 4 levels,
    independent per frame): averaging two views of each point gains (measured 1.9 dB; asserted >= 1)."""
    import dataclasses

    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    rng = np.random.default_rng(1)
    rs0, rs1 = (np.clip(f + rng.normal(0, noise, f.shape), 0, 255).astype(np.uint8) for f in (rs0, rs1))
    s = QUALITY["balanced"]
    assert s.agreement_levels is not None
    m = interior()
    blended = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(s))
    alone = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(dataclasses.replace(s, agreement_levels=None)))
    gain = psnr(blended, truth, mask=m) - psnr(alone, truth, mask=m)
    assert gain >= (1.0 if noise else -0.1), gain


def test_capture_mode_paths(texture):
    """A frame corrected with the one before it is the pair path (views included); a larger capture is
    corrected with the preview's velocity field, resampled (and zoom applies to both)."""
    import cv2

    from rsfix import Preview, TimingSpec, correct_still
    from rsfix.dense import correct_dense_from_preview
    from rsfix.image.sampling import remap_image
    from rsfix.rs.framing import zoom_grid

    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    spec = TimingSpec(readout_fraction=1.0, fps=F)
    same = correct_still(rs1, spec, settings(), preview=Preview(rs0, rs1, is_input=True)).image
    assert np.array_equal(same, correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings()))
    zoomed = correct_still(rs1, spec, settings(zoom=1.1), preview=Preview(rs0, rs1, is_input=True)).image
    m = interior()
    assert psnr(zoomed, remap_image(same, *zoom_grid(1.1, 320, 240)), mask=m) > 40
    # capture twice the preview's size: its own timing, the preview's velocity scaled up
    big = cv2.resize(rs1, (640, 480), interpolation=cv2.INTER_CUBIC)
    tc = SensorTiming.from_readout_fraction(480, 640, 1.0, F)
    fixed = correct_dense_from_preview(big, rs0, rs1, T, tc, settings())
    assert np.array_equal(fixed, correct_still(big, spec, settings(), preview=Preview(rs0, rs1)).image)
    truth = cv2.resize(render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240)), (640, 480),
                       interpolation=cv2.INTER_CUBIC)
    mb = np.zeros((480, 640), bool)
    mb[48:-48, 48:-48] = True
    assert psnr(fixed, truth, mask=mb) > psnr(big, truth, mask=mb) + 8
