"""Rigid-scene trajectories (rsfix.dense.rigid) against an exactly simulated approach to a textured plane."""

import cv2
import numpy as np
import pytest

from helpers import dense, interior, textured, trajectory_scores, two_regions

from rsfix import SensorTiming, render_global_shutter, simulate_rolling_shutter
from rsfix.dense import correct_dense
from rsfix.dense.rigid import RigidMotion, fit_rigid_motion, rigid_velocity
from rsfix.dense.velocity import velocity_from_flow
from rsfix.errors import InputError
from rsfix.image.sampling import pixel_grid
from rsfix.evaluate.metrics import psnr

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
TAU = T.row_time_s
A = 119.5
FOE = (-60.0, 100.0)   # left of the frame: content streams to the right and grows
CONTACT_S = 0.4        # time to contact at t = 0 (the plane is fronto-parallel)


def plane_position(p, t, t_ref):
    """Where a point seen at ``p`` at time ``t_ref`` is at time ``t`` (the exact hyperbolic trajectory)."""
    e = np.asarray(FOE)
    return e + (p - e) * (1 - t_ref / CONTACT_S) / (1 - t / CONTACT_S)


def render_approach(texture, frame_time_s, rows_read: bool):
    """Frame starting at ``frame_time_s``: each row at its own instant (RS) or all at once (GS)."""
    gx, gy = pixel_grid(240, 320)
    t = frame_time_s + (gy * TAU if rows_read else 0.0)
    e = np.asarray(FOE, np.float32)
    k = np.float32(1) - (np.asarray(t, np.float32) / np.float32(CONTACT_S))
    # plane coordinates of what the pixel sees; the texture is centred on the frame
    px = e[0] + (gx - e[0]) * k + 100.0
    py = e[1] + (gy - e[1]) * k + 80.0
    return cv2.remap(texture, px, py, cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def exact_flow_to_previous(h=240, w=320):
    """Flow from frame 1 to frame 0 of the approach, solved exactly for the row the point is read at."""
    gx, gy = pixel_grid(h, w)
    p1 = np.dstack([gx, gy]).astype(np.float64)
    t1 = 1 / F + gy * TAU
    y0 = gy.astype(np.float64)
    for _ in range(30):
        p0 = plane_position(p1, (y0 * TAU)[..., None], t1[..., None])
        y0 = p0[..., 1]
    return (p0 - p1).astype(np.float32)


def test_effective_velocity_is_the_exact_trajectory():
    flow = exact_flow_to_previous()
    motion = RigidMotion(FOE, (0.0, 0.0, 0.0), 0.0, 0)
    # the pair's frame 1 starts at 0 in the dense model's time (rows at y tau, the neighbour at -1/F)
    v = rigid_velocity(flow, -1 / F, TAU, A, motion, max_change=None)
    gx, gy = pixel_grid(240, 320)
    p1 = np.dstack([gx, gy]).astype(np.float64)
    truth = plane_position(p1, 1 / F + A * TAU, (1 / F + gy * TAU)[..., None]) - p1
    model = -v * ((gy - A) * TAU)[..., None]
    assert np.abs(model - truth).max() < 1e-3
    # the constant velocity misses the acceleration by up to a pixel here
    const = velocity_from_flow(flow, 1 / F, TAU, later=False)
    assert np.abs(-const * ((gy - A) * TAU)[..., None] - truth).max() > 0.5


def test_no_motion_along_the_axis_is_the_constant_velocity():
    flow = np.broadcast_to(np.float32([-6.0, 2.0]), (240, 320, 2)).copy()
    const = velocity_from_flow(flow, 1 / F, TAU, later=False)
    for foe in (None, (1e7, 100.0)):
        v = rigid_velocity(flow, -1 / F, TAU, A, RigidMotion(foe, (0.0, 0.0, 0.0), 0.0, 0), max_change=None)
        assert np.allclose(v, const, rtol=1e-4)


def test_change_is_limited():
    flow = exact_flow_to_previous()
    motion = RigidMotion(FOE, (0.0, 0.0, 0.0), 0.0, 0)
    const = velocity_from_flow(flow, 1 / F, TAU, later=False)
    v = rigid_velocity(flow, -1 / F, TAU, A, motion, max_change=0.02)
    change = np.hypot(*(v - const).transpose(2, 0, 1)) / np.hypot(*const.transpose(2, 0, 1))
    assert change.max() <= 0.02 + 1e-5 and change.max() > 0.015


def test_fit_finds_the_focus_of_expansion(texture):
    frame = render_approach(texture, 1 / F, True)
    luma = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    v = velocity_from_flow(exact_flow_to_previous(), 1 / F, TAU, later=False)
    m = fit_rigid_motion(v, luma, -1 / F)
    assert m.foe is not None and np.hypot(m.foe[0] - FOE[0], m.foe[1] - FOE[1]) < 10, m
    assert np.abs(m.rotation[:2]).max() < 5.0 and abs(m.rotation[2]) < 0.05, m  # px/s, rad/s
    # a pan: over one plane it looks like a moved FOE (lambda (p - e) + w, lambda constant), so the prior
    # picks no rotation; with two depths only the true FOE and pan explain the field
    gx, gy = pixel_grid(240, 320)
    lam = np.where(gy < 120, 2.5, 6.0)[..., None]  # 1/s: a far and a near plane
    pan = np.float32([-150.0, 60.0])
    field = (lam * np.dstack([gx - FOE[0], gy - FOE[1]]) + pan).astype(np.float32)
    m2 = fit_rigid_motion(field, luma, -1 / F)
    assert m2.foe is not None and np.hypot(m2.foe[0] - FOE[0], m2.foe[1] - FOE[1]) < 10, m2
    # the FOE grid's last step is w/54 = 6 px; lambda times the FOE error trades into the pan
    assert np.allclose(m2.rotation[:2], pan, atol=25.0) and abs(m2.rotation[2]) < 0.01, m2
    # straight trajectories: lateral motion fits a direction at infinity (no motion along the axis)
    lateral = np.broadcast_to(np.float32([200.0, -40.0]), v.shape)
    assert fit_rigid_motion(lateral + 0, luma, -1 / F).foe is None


def test_rigid_corrects_an_approach_better(texture):
    rs0, rs1 = (render_approach(texture, i / F, True) for i in (0, 1))
    truth = render_approach(texture, 1 / F + A * TAU, False)
    m = np.zeros((240, 320), bool)
    m[16:-16, 16:-16] = True
    out = {tr: psnr(correct_dense(rs1, [(rs0, -1 / F)], TAU, A, dense("balanced", tr)),
                    truth, mask=m) for tr in ("constant", "rigid", "auto")}
    assert out["rigid"] > out["constant"] + 1.0, out
    assert out["auto"] == out["rigid"], out  # the default: rigid for a frame with one neighbour


def test_rigid_keeps_constant_motion(texture):
    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    m = np.zeros((240, 320), bool)
    m[24:-24, 24:-24] = True
    out = {tr: psnr(correct_dense(rs1, [(rs0, -1 / F)], TAU, A, dense("balanced", tr)),
                    truth, mask=m) for tr in ("constant", "rigid")}
    assert abs(out["rigid"] - out["constant"]) < 0.1, out


def test_rigid_video_and_cli_errors(tmp_path, texture, capsys):
    from rsfix._cli.main import main

    frames = [render_approach(texture, i / F, True) for i in range(5)]
    truths = [render_approach(texture, i / F + A * TAU, False) for i in range(5)]
    scores = trajectory_scores(tmp_path, frames, truths, ["--readout-fraction", "1.0", "--model", "dense"],
                               ("constant", "rigid"), fps=int(F))
    score = {tr: s[1:4].mean() for tr, s in scores.items()}  # the frames with two neighbours
    assert score["rigid"] > score["constant"] + 1.0, score
    src = tmp_path / "in.mp4"
    capsys.readouterr()
    assert main(["correct", str(src), "-o", str(tmp_path / "g.mp4"), "--readout-fraction", "1.0",
                 "--trajectory", "rigid", "--quiet"]) == 1
    assert "add --model dense" in capsys.readouterr().err
    # a still corrected with the frame before it: the same pair path (views, trajectories) as correct_dense
    from rsfix.image.io import read_image, write_image

    f0, f1, f2 = (tmp_path / f"f{i}.png" for i in range(3))
    for f, img in zip((f0, f1, f2), frames):
        write_image(f, img)
    out = tmp_path / "o.png"
    assert main(["correct", str(f1), "-o", str(out), "--preview", str(f0), str(f1), "--fps", "30",
                 "--readout-fraction", "1.0", "--model", "dense", "--trajectory", "rigid"]) == 0
    expect = correct_dense(frames[1], [(frames[0], -1 / F)], TAU, A, dense("balanced", "rigid"))
    assert np.array_equal(read_image(out), expect)
    capsys.readouterr()
    # another image than the second preview frame: capture mode, which has no trajectories
    assert main(["correct", str(f2), "-o", str(tmp_path / "o2.png"), "--preview", str(f0), str(f1), "--fps", "30",
                 "--readout-fraction", "1.0", "--model", "dense", "--trajectory", "rigid"]) == 1
    assert "trajectory 'rigid' needs the frame the flow is measured on" in capsys.readouterr().err
    assert not (tmp_path / "o2.png").exists()


def test_views_of_two_neighbours_under_changing_motion(texture):
    """The points speed up between the pairs: each neighbour's view must be placed with its own flow's
    velocity, not the mean of both (placed with the mean, blending the views cost 10 dB here)."""
    from dataclasses import replace

    from rsfix.dense import QUALITY

    fr = [render_approach(texture, i / F, True) for i in range(3)]
    truth = render_approach(texture, 1 / F + A * TAU, False)
    m = np.zeros((240, 320), bool)
    m[16:-16, 16:-16] = True
    both = [(fr[0], -1 / F), (fr[2], 1 / F)]
    blended = psnr(correct_dense(fr[1], both, TAU, A, dense()), truth, mask=m)
    alone = psnr(correct_dense(fr[1], both, TAU, A, dense(replace(QUALITY["balanced"], agreement_levels=None))),
                 truth, mask=m)
    assert blended > alone - 0.5, (blended, alone)


def test_rigid_leaves_two_regions_of_straight_motion(texture):
    """The paper's Fig. 13 scene (two regions sliding apart): straight trajectories, nothing to change."""
    (rs0, rs1), truth = two_regions(texture, (330.0, 0.0), (-270.0, 0.0), T)
    for region in (interior(24, 100), interior(140, -24)):
        out = [psnr(correct_dense(rs1, [(rs0, -1 / F)], TAU, A, dense("balanced", tr)),
                    truth, mask=region) for tr in ("constant", "rigid")]
        assert abs(out[1] - out[0]) < 0.1, out


def test_wide_lens_rotation_needs_the_focal_length():
    """A pan seen through a 90 degree lens grows off-centre; with the focal length the fit separates it from
    the expansion, with the narrow-angle model it misplaces the FOE."""
    from rsfix.lens import focal_from_fov
    from rsfix.dense.rigid import rotation_flow

    focal = focal_from_fov(320, 90.0)
    assert focal == pytest.approx(160.0)
    gx, gy = pixel_grid(240, 320)
    lam = np.where(gy < 120, 2.5, 6.0)[..., None]
    pan = (-240.0, 90.0, 0.0)
    rot = np.dstack(rotation_flow(gx - 159.5, gy - 119.5, pan, focal))
    field = (lam * np.dstack([gx - FOE[0], gy - FOE[1]]) + rot).astype(np.float32)
    luma = cv2.cvtColor(textured((240, 320), seed=3), cv2.COLOR_RGB2GRAY)
    wide = fit_rigid_motion(field, luma, -1 / F, focal_px=focal)
    assert wide.foe is not None and np.hypot(wide.foe[0] - FOE[0], wide.foe[1] - FOE[1]) < 10, wide
    assert np.allclose(wide.rotation[:2], pan[:2], atol=25.0), wide
    narrow = fit_rigid_motion(field, luma, -1 / F)
    assert narrow.foe is None or np.hypot(narrow.foe[0] - FOE[0], narrow.foe[1] - FOE[1]) > 30, narrow
    with pytest.raises(InputError, match="field of view"):
        focal_from_fov(320, 180.0)


def test_fov_options_are_checked(tmp_path, texture, capsys):
    from rsfix._cli.main import main
    from rsfix.image.io import write_image

    f0, f1 = tmp_path / "a.png", tmp_path / "b.png"
    write_image(f0, render_approach(texture, 0.0, True))
    write_image(f1, render_approach(texture, 1 / F, True))
    base = ["correct", str(f1), "-o", str(tmp_path / "o.png"), "--preview", str(f0), str(f1), "--fps", "30",
            "--readout-fraction", "1.0", "--model", "dense"]
    assert main(base + ["--fov", "70"]) == 1
    assert "--fov is used by" in (err := capsys.readouterr().err) and "add --trajectory rigid+accelerating" in err
    assert main(base + ["--trajectory", "rigid", "--fov", "200"]) == 1
    assert "between 1 and 179 degrees" in capsys.readouterr().err
    assert not (tmp_path / "o.png").exists()
    assert main(base + ["--trajectory", "rigid", "--fov", "70"]) == 0
    assert main(base + ["--trajectory", "rigid+accelerating", "--fov", "70", "--force"]) == 0
    assert main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--model", "dense", "--fov", "70"]) == 1
    assert "add --trajectory rigid+accelerating (or rigid), or --model global" in capsys.readouterr().err
    # a given velocity is the global model's; the dense model measures its own from preview frames
    assert main(["correct", str(f1), "-o", str(tmp_path / "v.png"), "--velocity", "100,0", "--readout-ms", "30",
                 "--model", "dense"]) == 1
    assert "give --preview PREV CURR --fps F instead of --velocity" in capsys.readouterr().err
    assert not (tmp_path / "v.png").exists()


def test_rigid_and_accelerating_combined(tmp_path, texture, capsys):
    """``rigid+accelerating``: a frame with a neighbour on each side is corrected as ``accelerating`` does, the ends
    of the clip (and a still) as ``rigid`` does, frame for frame."""
    frames = [render_approach(texture, i / F, True) for i in range(5)]
    truths = [render_approach(texture, i / F + A * TAU, False) for i in range(5)]
    scores = trajectory_scores(tmp_path, frames, truths, ["--readout-fraction", "1.0", "--model", "dense"],
                               ("rigid", "accelerating", "rigid+accelerating", "constant"), fps=int(F))
    both, rigid, acc = scores["rigid+accelerating"], scores["rigid"], scores["accelerating"]
    assert np.array_equal(both[1:4], acc[1:4]) and np.array_equal(both[[0, 4]], rigid[[0, 4]]), scores
    assert not np.array_equal(acc[[0, 4]], rigid[[0, 4]])  # at the ends accelerating is constant: they differ
    assert both.mean() > scores["constant"].mean() + 1.0, scores
    pair = correct_dense(frames[1], [(frames[0], -1 / F)], TAU, A, dense("balanced", "rigid+accelerating"))
    assert np.array_equal(pair, correct_dense(frames[1], [(frames[0], -1 / F)], TAU, A, dense("balanced", "rigid")))
    from rsfix import CorrectionSettings

    with pytest.raises(InputError, match="'rigid\\+accelerating' is part of the dense model"):
        CorrectionSettings(trajectory="rigid+accelerating")
    CorrectionSettings(model="dense", trajectory="rigid+accelerating", hfov_deg=90.0)  # the field of view is used
