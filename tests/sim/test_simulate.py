"""The exact rolling-shutter simulator (rsfix.sim.simulate): row r of frame i is read at i / F + r tau, and at
time t the content is displaced by p(t) (``docs/conventions.md``)."""

import numpy as np
import pytest

from helpers import decode_y, textured

from rsfix import MotionOptions, MotionPath, SensorTiming, render_frame, render_global_shutter, simulate_rolling_shutter
from rsfix._cli.main import main
from rsfix.errors import InputError
from rsfix.image.io import write_image
from rsfix.sim.simulate import render_clip

SCENE = textured((200, 260), seed=2)  # the output window (160 x 120) sits at offset (50, 40) by default
SIZE = (160, 120)
T = SensorTiming.from_readout_fraction(120, 160, 0.9, 30.0)
TAU = T.row_time_s


def test_motion_path_constant():
    path = MotionPath.constant((120.0, -45.0))
    t = np.array([-0.5, 0.0, 0.01, 1.0, 3.25])  # before, at and beyond the knots: the same straight line
    np.testing.assert_allclose(path.position(t), np.outer(t, [120.0, -45.0]), atol=1e-12)
    np.testing.assert_allclose(path.velocity(t), np.tile([120.0, -45.0], (5, 1)), atol=1e-12)
    assert path.position(np.zeros((2, 3))).shape == (2, 3, 2) and path.position(0.5).shape == (2,)


def test_motion_path_per_frame_and_knots():
    v = np.array([[30.0, 0.0], [-60.0, 90.0], [0.0, -30.0]])
    path = MotionPath.per_frame(v, 30.0)
    knots = np.arange(4) / 30.0
    np.testing.assert_allclose(path.times_s, knots)
    expect = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 3.0], [-1.0, 2.0]])  # p(0) = 0, then v_k / fps per frame
    np.testing.assert_allclose(path.position(knots), expect, atol=1e-12)
    # within a frame interval: that interval's velocity (at a knot, the one that starts there)
    np.testing.assert_allclose(path.velocity(knots[:3]), v, atol=1e-9)
    np.testing.assert_allclose(path.velocity(knots[:3] + 0.5 / 30), v, atol=1e-9)
    np.testing.assert_allclose(path.position(1.5 / 30), (expect[1] + expect[2]) / 2, atol=1e-12)
    # before the first and after the last knot: the first and last segment's velocity
    np.testing.assert_allclose(path.position(-1 / 30), -expect[1], atol=1e-12)
    np.testing.assert_allclose(path.position(5 / 30), expect[3] + 2 * v[2] / 30, atol=1e-12)
    np.testing.assert_allclose(path.velocity([-1.0, 9.0]), v[[0, 2]], atol=1e-9)
    # any knots
    free = MotionPath([0.0, 0.5, 2.0], [[0.0, 0.0], [5.0, -5.0], [5.0, 10.0]])
    np.testing.assert_allclose(free.position([0.25, 1.25]), [[2.5, -2.5], [5.0, 2.5]], atol=1e-12)
    np.testing.assert_allclose(free.velocity([0.25, 1.25]), [[10.0, -10.0], [0.0, 10.0]], atol=1e-12)


@pytest.mark.parametrize("times, positions", [
    ([0.0], [[0.0, 0.0]]),                                  # one knot
    ([0.0, 1.0], [[0.0, 0.0]]),                             # lengths differ
    ([0.0, 1.0, 1.0], [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),  # a repeated time
    ([1.0, 0.0], [[0.0, 0.0], [1.0, 1.0]]),                 # decreasing
    ([0.0, 1.0], [[0.0, 0.0], [np.nan, 1.0]]),              # not finite
    ([0.0, 1.0], [[0.0, 0.0], [np.inf, 1.0]]),
])
def test_bad_knots_are_refused(times, positions):
    with pytest.raises(InputError, match="knots"):
        MotionPath(np.array(times), np.array(positions))


def test_global_shutter_frame_is_the_shifted_scene():
    """tau = 0, an integer displacement: the frame is the scene window moved by p(t), exactly."""
    path = MotionPath.constant((-90.0, 60.0))  # (-3, 2) px per 1/30 s
    for k in range(4):
        px, py = -3 * k, 2 * k
        frame = render_frame(SCENE, path, frame_time_s=k / 30.0, row_time_s=0.0, size=SIZE)
        assert frame.dtype == SCENE.dtype and frame.shape == (120, 160, 3)
        # output (x, y) shows the scene at (x + 50 - px, y + 40 - py)
        assert np.array_equal(frame, SCENE[40 - py:160 - py, 50 - px:210 - px])
    # the sign convention: content at (x, y) at t = 0 is at (x + dx, y + dy) at t = 1/30 s
    a = render_global_shutter(SCENE, (-90.0, 60.0), 0.0, SIZE)
    b = render_global_shutter(SCENE, (-90.0, 60.0), 1 / 30.0, SIZE)
    assert np.array_equal(b[2:, :-3], a[:-2, 3:])
    # an explicit window offset, and the full size by default
    at = render_frame(SCENE, path, frame_time_s=0.0, row_time_s=0.0, size=(40, 30), offset=(7, 11))
    assert np.array_equal(at, SCENE[11:41, 7:47])
    assert np.array_equal(render_frame(SCENE, path, frame_time_s=0.0, row_time_s=0.0), SCENE)


def test_rolling_shutter_row_is_the_global_frame_at_its_instant():
    """Row r of a frame starting at t0 is row r of the global-shutter frame at t0 + r tau (exactly: the same
    samples), along a path whose velocity changes from frame to frame."""
    path = MotionPath.per_frame([[250.0, -80.0], [-120.0, 200.0], [40.0, 30.0]], 30.0)
    for t0 in (0.0, 1 / 30.0):
        rs = render_frame(SCENE, path, frame_time_s=t0, row_time_s=TAU, size=SIZE)
        for r in (0, 1, 37, 60, 119):
            gs = render_frame(SCENE, path, frame_time_s=t0 + r * TAU, row_time_s=0.0, size=SIZE)
            assert np.array_equal(rs[r], gs[r]), (t0, r)
        # and not the global frame at the frame's start, except row 0
        gs0 = render_frame(SCENE, path, frame_time_s=t0, row_time_s=0.0, size=SIZE)
        assert np.array_equal(rs[0], gs0[0]) and not np.array_equal(rs[119], gs0[119])


def test_constant_velocity_helpers_and_clips():
    v = (150.0, -40.0)
    frames = simulate_rolling_shutter(SCENE, v, T, frames=3)
    assert len(frames) == 3 and frames[0].shape == (120, 160, 3)
    for i, f in enumerate(frames):  # frame i starts at i / fps
        expect = render_frame(SCENE, MotionPath.constant(v), frame_time_s=i / 30.0, row_time_s=TAU, size=SIZE)
        assert np.array_equal(f, expect)
    truth = render_global_shutter(SCENE, v, 0.02, SIZE)
    assert np.array_equal(truth, render_frame(SCENE, MotionPath.constant(v), frame_time_s=0.02, row_time_s=0.0,
                                              size=SIZE))
    # a clip: each rolling-shutter frame with its truth at the anchor row's instant (default the middle row)
    path = MotionPath.constant(v)
    for anchor, a in ((None, 59.5), (0.0, 0.0)):
        for i, (rs, gs) in enumerate(render_clip(SCENE, path, T, 2, anchor_row=anchor)):
            assert np.array_equal(rs, frames[i])
            assert np.array_equal(gs, render_global_shutter(SCENE, v, i / 30.0 + a * TAU, SIZE))


def test_simulator_needs_fps_and_an_image():
    no_fps = SensorTiming.from_readout_ms(120, 160, 30.0)
    with pytest.raises(InputError, match="fps|frame rate"):
        simulate_rolling_shutter(SCENE, (1.0, 0.0), no_fps)
    with pytest.raises(InputError, match="fps|frame rate"):
        next(render_clip(SCENE, MotionPath.constant((1.0, 0.0)), no_fps, 2))
    with pytest.raises(InputError, match="not an image"):
        render_frame(np.zeros((2, 3, 4, 5)), MotionPath.constant((1.0, 0.0)), frame_time_s=0.0, row_time_s=0.0)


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
