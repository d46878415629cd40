"""Motion over time (rsfix.video.temporal): the Theil-Sen line and the tracker on exactly simulated clips.

Tolerance of a tracked velocity: 3 px/s, i.e. 0.1 px/frame at 30 fps (the detector's accuracy).
"""

import numpy as np
import pytest

from helpers import ACCEL_ACC as ACC
from helpers import ACCEL_V0 as V0
from helpers import FPS, H, W, accelerating_path, clip_frames, textured, vibration
from helpers import luma as _luma

from rsfix import MotionPath, SensorTiming, render_frame
from rsfix.sim.simulate import render_clip
from rsfix.video.temporal import MotionTracker, theil_sen_at

F = 30.0
T = SensorTiming.from_readout_fraction(H, W, 1.0, F)  # no blanking
TAU = T.row_time_s
V = np.array([-260.0, 110.0])  # a pan to the right and up (content moves left and down), px/s


def track(frames, times, tau, **kw):
    """Feed luma frames at ``times``; every FrameMotion, and how many came out after each push."""
    tr = MotionTracker(tau, **kw)
    ms, counts = [], []
    for t, f in zip(times, frames):
        out = tr.push(t, _luma(f))
        counts.append(len(out))
        ms += out
    ms += tr.finish()
    return tr, ms, counts


def test_theil_sen_is_exact_on_a_line_and_ignores_one_outlier():
    x = np.arange(6.0) + 0.5
    y = np.stack([3.0 - 2.0 * x, 10.0 + 0.25 * x], axis=1)
    np.testing.assert_allclose(theil_sen_at(x, y, 7.0), [3.0 - 14.0, 10.0 + 1.75], atol=1e-12)
    np.testing.assert_allclose(theil_sen_at(x, y[:, 0], -1.0), [5.0], atol=1e-12)  # one column
    bad = y.copy()
    bad[2] = (500.0, -80.0)  # one wild point: the medians of slopes and intercepts never pick it
    np.testing.assert_allclose(theil_sen_at(x, bad, 7.0), [3.0 - 14.0, 10.0 + 1.75], atol=1e-12)
    assert np.abs(np.polyfit(x, bad[:, 0], 1)[0] + 2.0) > 10  # least squares would be far off
    np.testing.assert_allclose(theil_sen_at([2.0], [[4.0, -1.0]], 9.0), [4.0, -1.0])  # one point: its value


@pytest.mark.parametrize("smooth", [True, False])
def test_tracker_follows_a_constant_pan(photo, smooth):
    """Every frame's velocity within 3 px/s of the truth (measured <= 1.8), from both its pairs inside the
    clip; each frame comes out once the pairs that check it are known (3 more with smoothing)."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)
    clip = [rs for rs, _ in render_clip(photo, MotionPath.constant(V), t, 8)]
    tr, ms, counts = track(clip, np.arange(8) / FPS, t.row_time_s, smooth=smooth)
    assert counts == ([0, 0, 0, 0, 1, 1, 1, 1] if smooth else [0, 1, 1, 1, 1, 1, 1, 1])
    assert [m.index for m in ms] == list(range(8)) and [m.time_s for m in ms] == list(np.arange(8) / FPS)
    assert all(m.valid for m in ms) and [m.pairs_used for m in ms] == [1, 2, 2, 2, 2, 2, 2, 1]
    v = np.array([m.velocity_px_s for m in ms])
    assert np.hypot(*(v - V).T).max() < 3.0, v - V
    # the displacement to the next frame is the exact one, D = v / (F (1 - vy tau)), within 0.1 px
    exact = V / FPS / (1 - V[1] * t.row_time_s)
    d = np.array([m.displacement_px for m in ms[:-1]])
    assert ms[-1].displacement_px is None and np.hypot(*(d - exact).T).max() < 0.1
    # interior frames: the mean of their two pairs; the last frame: extrapolated from the last two pairs
    pairs = np.array(tr.pair_v)
    np.testing.assert_allclose(v[1:-1], (pairs[:-1] + pairs[1:]) / 2, atol=1e-9)
    np.testing.assert_allclose(v[-1], 1.5 * pairs[-1] - 0.5 * pairs[-2], atol=1e-9)
    if smooth:
        np.testing.assert_allclose(v[0], 1.5 * pairs[0] - 0.5 * pairs[1], atol=1e-9)
    # no acceleration: what is measured is noise (1 px/s per frame is 30 px/s^2; measured <= 40)
    assert np.abs([m.acceleration_px_s2 for m in ms]).max() < 100.0
    doc = ms[3].to_json()
    assert doc["frame"] == 3 and doc["vx_px_s"] == v[3, 0] and doc["pairs_used"] == 2 and doc["valid"] is True


def test_tracker_uses_each_pairs_own_interval(photo):
    """Variable frame rate (intervals of 1/20 and 1/30 s): each velocity within 3 px/s (measured 1.3); with
    the nominal interval the 1/20 s pairs would be 50 % too fast."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, FPS)
    times = np.cumsum([0.0] + [1 / 30 if k % 2 else 1 / 20 for k in range(7)])
    frames = [render_frame(photo, MotionPath.constant(V), frame_time_s=ti, row_time_s=t.row_time_s, size=(W, H))
              for ti in times]
    tr, ms, _ = track(frames, times, t.row_time_s)
    assert [m.time_s for m in ms] == list(times)
    assert np.hypot(*(np.array(tr.pair_v) - V).T).max() < 3.0
    assert np.hypot(*(np.array([m.velocity_px_s for m in ms]) - V).T).max() < 3.0


def test_frames_without_motion_are_left_uncorrected():
    flat = [np.full((H, W, 3), 120, np.uint8)] * 4
    for smooth in (True, False):
        _, ms, _ = track(flat, np.arange(4) / FPS, TAU, smooth=smooth)
        assert [m.index for m in ms] == [0, 1, 2, 3]
        assert all(not m.valid and m.velocity_px_s == (0.0, 0.0) and m.pairs_used == 0 for m in ms)
        assert all(m.displacement_px is None for m in ms)


@pytest.mark.parametrize("bad", ["unrelated", "shifted"])
def test_tracker_robust_to_one_bad_pair(texture, bad):
    """Replace one frame by an unrelated image (no reliable motion) or shift it by 12 px (a valid but
    wrong estimate for both its pairs): the check keeps every other frame's velocity."""
    rs, _, t = clip_frames(texture, MotionPath.constant((200.0, 50.0)), 10)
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


def test_tracker_keeps_a_vibrating_camera(photo):
    """A pan with a 5 Hz vertical vibration at 30 fps: the velocity swings by up to 260 px/s from
    pair to pair, and every estimate is right.  The check must not take them for outliers (with a
    fixed tolerance it dropped them all and the clip was corrected to 25.3 dB instead of 34.4 dB)."""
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


def test_tracker_measures_the_acceleration(photo):
    """Uniform acceleration: the tracker's acceleration and the velocity at the instant it reports.

    The instant assumes the windows' centre row; PMVselect's median of the windows it keeps comes
    from rows about 20 lower here (the acceleration makes the lower windows' vectors longer, and the
    vote drops extremes unevenly), i.e. 3 ms later: 4-10 px/s at this acceleration."""
    clip = list(render_clip(photo, accelerating_path(8), T, 8))
    tr = MotionTracker(TAU)
    ms = []
    for i, (f, _) in enumerate(clip):
        ms += tr.push(i / F, _luma(f))
    ms += tr.finish()
    for m in ms[1:-1]:
        np.testing.assert_allclose(m.acceleration_px_s2, ACC, rtol=0.05, atol=40)
        t = m.time_s + m.velocity_offset_s
        np.testing.assert_allclose(m.velocity_px_s, V0 + ACC * t, atol=12.0)
    assert ms[0].acceleration_px_s2 == (0.0, 0.0) and ms[-1].acceleration_px_s2 == (0.0, 0.0)
