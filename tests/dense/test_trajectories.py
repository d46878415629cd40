"""The accelerating trajectory (rsfix.dense.trajectories): a velocity changing linearly in time, from a frame
before and one after; and the check of the trajectory option."""

import numpy as np
import pytest

from helpers import accelerating_position as position
from helpers import trajectory_scores, vibration

from rsfix import CorrectionSettings, SensorTiming
from rsfix._cli.main import main
from rsfix.dense import NeighbourFlow, accelerating_velocity, correct_dense
from rsfix.dense.trajectories import check_both_sides
from rsfix.dense.velocity import flow_velocities
from rsfix.errors import InputError
from rsfix.image.io import write_image
from rsfix.image.sampling import pixel_grid
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_clip

F = 30.0
H, W = 240, 320
T = SensorTiming.from_readout_fraction(H, W, 1.0, F)
TAU = T.row_time_s
A = (H - 1) / 2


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
                               ["--readout-fraction", "1.0", "--model", "dense"], ("constant", "accelerating", "auto"))
    c, a = scores["constant"], scores["accelerating"]
    assert abs(a[0] - c[0]) < 0.01 and abs(a[5] - c[5]) < 0.01  # one neighbour: unchanged
    assert (a[1:5] - c[1:5]).mean() > 1.0, (c, a)
    assert np.array_equal(scores["auto"], a)  # the dense model's default in video


def test_auto_is_constant_for_a_pair(photo):
    frames = list(render_clip(photo, vibration(5.0, 300.0), T, 2))
    nb = [(frames[0][0], -1 / F)]
    auto, const = (correct_dense(frames[1][0], nb, TAU, A, CorrectionSettings(model="dense", trajectory=tr))
                   for tr in ("auto", "constant"))
    assert np.array_equal(auto, const)


def test_trajectory_is_checked(texture):
    with pytest.raises(InputError, match="unknown trajectory 'curvy'"):
        CorrectionSettings(trajectory="curvy")
    with pytest.raises(InputError, match="part of the dense model"):
        CorrectionSettings(trajectory="rigid")
    img = texture[:64, :64]
    with pytest.raises(InputError, match="unknown trajectory"):
        from rsfix.dense import measure_flows, dense_maps
        dense_maps(measure_flows(img, [(img, -1 / F)]), TAU, 31.5, trajectory="curvy")


def test_each_frame_says_which_trajectory_corrected_it(photo):
    """The motion log's model: ``dense-rigid`` at the ends, ``dense-accelerating`` between, by default (as with
    ``rigid+accelerating``)."""
    from rsfix import Corrector, TimingSpec

    frames = [f for f, _ in render_clip(photo, vibration(5.0, 300.0), T, 4)]
    models = {}
    for tr in ("auto", "constant", "rigid+accelerating"):
        c = Corrector(TimingSpec(readout_fraction=1.0, fps=F), CorrectionSettings(model="dense", quality="fast",
                                                                              trajectory=tr))
        out = [o for f in frames for o in c.push(f)] + list(c.finish())
        models[tr] = [o.motion.corrected_by for o in out]
    assert models["auto"] == ["dense-rigid", "dense-accelerating", "dense-accelerating", "dense-rigid"]
    assert models["constant"] == ["dense"] * 4
    assert models["rigid+accelerating"] == ["dense-rigid", "dense-accelerating", "dense-accelerating", "dense-rigid"]
