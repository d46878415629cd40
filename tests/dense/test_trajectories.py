"""The accelerating trajectory: a velocity changing linearly in time, from a frame before and one after."""

import numpy as np
import pytest

from rsfix import MotionPath, SensorTiming
from rsfix._cli.main import main
from rsfix import CorrectionSettings
from rsfix.dense import NeighbourFlow, accelerating_velocity, correct_dense
from rsfix.dense.trajectories import check_both_sides
from rsfix.dense.velocity import flow_velocities
from rsfix.errors import InputError
from rsfix.image.io import write_image
from rsfix.sim.metrics import psnr
from rsfix.image.sampling import pixel_grid
from rsfix.sim.simulate import render_clip
from test_video import _luma, trajectory_scores

F = 30.0
H, W = 240, 320
T = SensorTiming.from_readout_fraction(H, W, 1.0, F)
TAU = T.row_time_s
A = (H - 1) / 2
V0 = np.array([240.0, -90.0])     # px/s at t = 0 (the frame's first row)
ACC = np.array([-1500.0, 2400.0])  # px/s^2: the velocity changes by (-50, +80) px/s per frame


def position(t):
    """Content displacement of a uniformly accelerating translation, p(t) = v0 t + acc t^2 / 2."""
    t = np.asarray(t, np.float64)[..., None]
    return V0 * t + 0.5 * ACC * t * t


def exact_flow(dt):
    """Flow from the frame starting at t = 0 to the one starting at ``dt``, solved for the row each point is read at."""
    gx, gy = pixel_grid(H, W)
    t1 = gy * TAU
    y = gy.astype(np.float64)
    for _ in range(40):
        d = position(dt + y * TAU) - position(t1)
        y = gy + d[..., 1]
    return d.astype(np.float32)


def test_exact_for_uniform_acceleration():
    flows = [NeighbourFlow(exact_flow(-1 / F), None, -1 / F), NeighbourFlow(exact_flow(1 / F), None, 1 / F)]
    gy = pixel_grid(H, W)[1]
    t1, ta = gy * TAU, A * TAU
    away = np.abs(gy - A) > 2
    truth = (position(ta) - position(t1))[away] / (ta - t1)[away][..., None]
    mean = np.mean(flow_velocities(flows, TAU), axis=0)
    got = accelerating_velocity(flows, mean, TAU, A)
    assert np.abs(got[away] - truth).max() < 0.01  # px/s, against |v| ~ 250 (measured 2e-4)
    # the mean of the two neighbours' velocities is off by up to (50, 80) px/s / 4 at the top and bottom rows
    assert np.abs(mean[away] - truth).max() > 10


def test_constant_motion_is_unchanged():
    flows = [NeighbourFlow(np.full((H, W, 2), f, np.float32), None, dt)
             for f, dt in (((-8.0, 3.0), -1 / F), ((8.0, -3.0), 1 / F))]
    cons = flow_velocities(flows, TAU)
    np.testing.assert_allclose(cons[0], cons[1], rtol=1e-5)
    np.testing.assert_allclose(accelerating_velocity(flows, cons[0], TAU, A), cons[0], rtol=1e-5)
    # one side only: nothing to measure the change from
    assert accelerating_velocity(flows[:1], cons[0], TAU, A) is cons[0]


def vibration(freq_hz, amp_px_s, pan_px_s=200.0, frames=5):
    """A pan with a vertical vibration ``amp sin(2 pi f t)`` (jello), as finely sampled knots."""
    t = np.linspace(-0.1, frames / F + 0.1, 400)
    pos = np.stack([pan_px_s * t, amp_px_s / (2 * np.pi * freq_hz) * (1 - np.cos(2 * np.pi * freq_hz * t))], -1)
    return MotionPath(t, pos)


def test_vibration_is_corrected_better(photo):
    """At 5 Hz the vertical velocity changes by up to 180 px/s per frame; measured (balanced): 34.7 -> 37.1 dB."""
    frames = list(render_clip(photo, vibration(5.0, 300.0), T, 5))
    m = np.zeros((H, W), bool)
    m[16:-16, 16:-16] = True
    gains = []
    for i in (1, 2, 3):
        nb = [(frames[i - 1][0], -1 / F), (frames[i + 1][0], 1 / F)]
        const, acc = (psnr(correct_dense(frames[i][0], nb, TAU, A, CorrectionSettings(model="dense", trajectory=tr)), frames[i][1], mask=m)
                      for tr in ("constant", "accelerating"))
        gains.append(acc - const)
    assert np.mean(gains) > 1.0, gains


def test_options_and_video(tmp_path, photo, capsys):
    with pytest.raises(InputError, match="works on video"):
        check_both_sides("accelerating", False)
    frames = list(render_clip(photo, vibration(5.0, 300.0), T, 2))
    with pytest.raises(InputError, match="works on video"):
        correct_dense(frames[1][0], [(frames[0][0], -1 / F)], TAU, A, CorrectionSettings(model="dense", trajectory="accelerating"))
    f0, f1 = tmp_path / "a.png", tmp_path / "b.png"
    write_image(f0, frames[0][0])
    write_image(f1, frames[1][0])
    assert main(["correct", str(f1), "-o", str(tmp_path / "o.png"), "--preview", str(f0), str(f1), "--fps", "30",
                 "--readout-fraction", "1.0", "--model", "dense", "--trajectory", "accelerating"]) == 1
    assert "works on video" in capsys.readouterr().err
    assert not (tmp_path / "o.png").exists()
    assert main(["correct", str(f1), "-o", str(tmp_path / "o.png"), "--preview", str(f0), str(f1), "--fps", "30",
                 "--readout-fraction", "1.0", "--trajectory", "accelerating"]) == 1
    assert "works on video" in capsys.readouterr().err

    # a video: every frame but the first and last has both neighbours
    clip = list(render_clip(photo, vibration(5.0, 300.0), T, 6))
    scores = trajectory_scores(tmp_path, [p[0] for p in clip], [p[1] for p in clip],
                               ["--readout-fraction", "1.0", "--model", "dense"], ("constant", "accelerating"))
    c, a = scores["constant"], scores["accelerating"]
    assert abs(a[0] - c[0]) < 0.01 and abs(a[5] - c[5]) < 0.01  # one neighbour: unchanged
    assert (a[1:5] - c[1:5]).mean() > 1.0, (c, a)


def accelerating_path(frames):
    t = np.linspace(-0.1, frames / F + 0.1, 600)
    return MotionPath(t, position(t))


def test_global_map_without_acceleration_is_the_affine_model():
    from rsfix.rs.model import RollingShutterModel, accelerating_source_map

    for v, a in (((240.0, -90.0), A), ((-500.0, 300.0), 0.0)):
        mx, my = accelerating_source_map(v, (0.0, 0.0), T, a, velocity_row=A)
        m = RollingShutterModel(*v, TAU, a).affine()
        gx, gy = pixel_grid(H, W)
        np.testing.assert_allclose(mx, m[0, 0] * gx + m[0, 1] * gy + m[0, 2], atol=1e-3)
        np.testing.assert_allclose(my, m[1, 0] * gx + m[1, 1] * gy + m[1, 2], atol=1e-3)


def test_tracker_measures_the_acceleration(photo):
    """Uniform acceleration: the tracker's acceleration and the velocity at the instant it reports.

    The instant assumes the windows' centre row; PMVselect's median of the windows it keeps comes
    from rows about 20 lower here (the acceleration makes the lower windows' vectors longer, and the
    vote drops extremes unevenly), i.e. 3 ms later: 4-10 px/s at this acceleration."""
    from rsfix.video.temporal import MotionTracker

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


def test_global_video_follows_a_vibration(tmp_path, photo):
    """The paper's global model in video with --trajectory accelerating: a per-row map from the
    velocity changing between the pairs before and after each frame (5 Hz vibration, measured
    34.4 -> 36.6 dB over 18 frames)."""
    t = SensorTiming.from_readout_fraction(H, W, 0.9, F)
    clip = list(render_clip(photo, vibration(5.0, 300.0, frames=10), t, 10))
    scores = trajectory_scores(tmp_path, [p[0] for p in clip], [p[1] for p in clip], ["--readout-fraction", "0.9"],
                               ("constant", "accelerating"))
    gain = scores["accelerating"][1:-1] - scores["constant"][1:-1]
    assert gain.mean() > 1.0, gain
    assert abs(scores["accelerating"][0] - scores["constant"][0]) < 0.01  # the ends: no acceleration
