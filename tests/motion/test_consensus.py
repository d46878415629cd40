"""Motion that holds on hard input (issue #12): large displacements, blur, moving objects, unrelated frames.

Ground truth from the exact simulator (row r of frame i read at t = i/F + r tau); tolerances stated per test.
"""

import cv2
import numpy as np
import pytest

from helpers import textured
from rsfix import MotionOptions, MotionPath, SensorTiming, estimate_motion
from rsfix.motion.consensus import MIN_GROUP, choose_group, group_windows
from rsfix.rs.scaler import displacement_to_velocity, velocity_to_displacement
from rsfix.sim.simulate import render_frame

T = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)


def rs_pair(scene, d, offset=None):
    """Two rolling-shutter frames of ``scene`` whose exact displacement is ``d`` (px/frame)."""
    v = displacement_to_velocity(d, T).as_array()
    path = MotionPath.constant(v)
    frames = [render_frame(scene, path, frame_time_s=i / T.fps, row_time_s=T.row_time_s, size=(320, 240),
                           offset=offset) for i in (0, 1)]
    return frames, velocity_to_displacement(v, T)


@pytest.mark.parametrize("scene_name", ["photo", "texture"])
def test_reach_a_quarter_of_the_frame(scene_name, request):
    """Displacements up to 1/4 of the frame (80 x 60 px at 320 x 240) in every direction: median error
    <= 0.1 px, and no estimate more than 2 px off is reported (measured: median 0.03 px, max 0.1 px)."""
    scene = request.getfixturevalue(scene_name)
    rng = np.random.default_rng(3)
    errors = []
    for k in range(24):
        ang = rng.uniform(0, 2 * np.pi)
        frac = (k + 1) / 24
        d = (80.0 * frac * np.cos(ang), 60.0 * frac * np.sin(ang))
        (f0, f1), truth = rs_pair(scene, d)
        est = estimate_motion(f0, f1)
        if est.global_px is None:
            errors.append(np.inf)  # "no reliable motion" is allowed, but counts against the median
            continue
        err = float(np.hypot(*(est.global_px - truth)))
        assert err <= 2.0, (d, est.global_px, truth)
        errors.append(err)
    assert np.median(errors) <= 0.1, errors
    assert np.isfinite(errors).mean() >= 0.9, errors


def test_the_papers_detector_does_not_reach_that_far(photo):
    (f0, f1), truth = rs_pair(photo, (70.0, -40.0))
    paper = estimate_motion(f0, f1, MotionOptions("paper"))
    assert paper.global_px is None or np.hypot(*(paper.global_px - truth)) > 2.0
    assert np.hypot(*(estimate_motion(f0, f1).global_px - truth)) < 0.2


def test_blurred_frame_still_gives_its_motion(photo):
    """The second frame blurred (motion blur, 7 px long): residuals are large, the windows still agree."""
    (f0, f1), truth = rs_pair(photo, (7.2, 4.2))
    kernel = np.zeros((7, 7), np.float32)
    kernel[3, :] = 1 / 7
    f1 = cv2.filter2D(f1, -1, kernel)
    est = estimate_motion(f0, f1)
    assert est.global_px is not None and np.hypot(*(est.global_px - truth)) < 0.5, (est.global_px, truth)
    assert est.valid.sum() >= 8


def test_unrelated_frames_give_no_motion(photo, texture):
    rng = np.random.default_rng(0)
    noise = [rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(2)]
    smooth_noise = [cv2.GaussianBlur(n, (0, 0), 2) for n in noise]
    cases = {"two photos": (photo[:240, :320], photo[380:620, 300:620]),
             "photo and texture": (photo[:240, :320], texture[:240, :320]),
             "noise": tuple(noise), "smooth noise": tuple(smooth_noise)}
    for name, (a, b) in cases.items():
        est = estimate_motion(a, b)
        assert est.global_px is None, (name, est.global_px, est.group)
        assert est.reason and not est.valid.any(), name


def two_motions(scene, d_background, d_object, object_rows):
    """The left half's top ``object_rows`` of 240 move by ``d_object`` (an object), the rest by ``d_background``."""
    (b0, b1), _ = rs_pair(scene, d_background)
    (o0, o1), _ = rs_pair(scene, d_object, offset=(900.0, 100.0))  # another part of the scene
    f0, f1 = b0.copy(), b1.copy()
    f0[:object_rows, :160], f1[:object_rows, :160] = o0[:object_rows, :160], o1[:object_rows, :160]
    return f0, f1


def scene():
    """Texture at several scales (LK's coarse levels need some)."""
    layers = [textured((1000, 1400), seed=5 + k, sigma=s).astype(np.float32) for k, s in enumerate((1.5, 4, 10))]
    return np.clip(sum(layers) / 3 * 1.6 - 0.3 * 255, 0, 255).astype(np.uint8)


def test_moving_object_background_is_the_larger_group():
    big = scene()
    f0, f1 = two_motions(big, (3.0, 1.0), (17.0, 0.0), 175)  # 6 of the 16 windows on the object
    est = estimate_motion(f0, f1)
    assert est.global_px is not None and np.hypot(*(est.global_px - (3.0, 1.0))) < 0.3, est.global_px
    assert (est.group == 1).sum() >= 5 and np.allclose(est.local_px[est.group == 1], (17.0, 0.0), atol=0.5)
    assert set(est.to_json()["group"]) >= {0, 1}
    # in video, the group consistent with the previous pair's motion is kept when it is substantial
    obj = estimate_motion(f0, f1, prefer=(16.5, 0.2))
    assert obj.global_px is not None and np.hypot(*(obj.global_px - (17.0, 0.0))) < 0.5, obj.global_px


def test_even_split_is_no_motion():
    big = scene()
    f0, f1 = two_motions(big, (3.0, 1.0), (17.0, 0.0), 240)  # half and half
    est = estimate_motion(f0, f1)
    assert est.global_px is None and "groups" in est.reason


def test_grouping_rules():
    rng = np.random.default_rng(1)
    centres = np.stack(np.meshgrid(np.arange(4) * 80 + 40.0, np.arange(4) * 60 + 30.0), -1).reshape(-1, 2)
    c = centres - centres.mean(axis=0)
    parallax = np.column_stack([5 + 0.05 * c[:, 0] - 0.01 * c[:, 1], 2 + 0.05 * c[:, 1] + 0.01 * c[:, 0]])  # zoom, roll
    every = np.ones(16, bool)
    assert (group_windows(parallax, centres, every, 320) == 0).all()
    scattered = rng.uniform(-30, 30, (16, 2))
    labels = group_windows(scattered, centres, every, 320)
    assert choose_group(labels, scattered, 16)[0] is None
    few = every.copy()
    few[MIN_GROUP - 1:] = False
    assert (group_windows(parallax, centres, few, 320) == -1).all()  # fewer than MIN_GROUP windows: no group


def test_a_wide_lenss_turn_is_one_group():
    """Issue #33: a 106-degree pinhole turning moves the windows at the edges up to twice as fast as those at the
    centre (the rotation flow's growth); no similarity field relates them, and the old grouping split them (11
    central windows against 5 edge ones, which the video's preference then chose).  With the frame's centre given,
    they are one group; a moving object beside the same turn stays apart."""
    from rsfix.lens import focal_from_fov
    from rsfix.rs.rotation import rotation_flow

    centres = np.stack(np.meshgrid(np.arange(4) * 80 + 40.0, np.arange(4) * 60 + 30.0), -1).reshape(-1, 2)
    c = centres - (159.5, 119.5)
    u, v = rotation_flow(c[:, 0], c[:, 1], (2.4, -0.7, 0.016), focal_from_fov(320, 106.0))  # px/frame, rad/frame
    turn = np.column_stack([u, v])
    every = np.ones(16, bool)
    assert (group_windows(turn, centres, every, 320) == 0).sum() <= 11  # the similarity field alone splits it
    assert (group_windows(turn, centres, every, 320, (159.5, 119.5)) == 0).all()
    moving = turn.copy()
    moving[[0, 1, 4, 5, 8]] += (12.0, 3.0)  # an object over five windows of the left
    labels = group_windows(moving, centres, every, 320, (159.5, 119.5))
    assert (labels[[0, 1, 4, 5, 8]] != 0).all() and (np.delete(labels, [0, 1, 4, 5, 8]) == 0).all()


def test_windows_in_a_column_do_not_break_the_turning_field():
    """Five windows left of a lit frame's pair (four in one column), all disagreeing: the turning field's refit on
    the column was a singular system (LinAlgError in a fresh flash case); now no group, no crash."""
    centres = np.array([[280.0, 40], [280, 93], [280, 147], [200, 200], [280, 200]])
    v = np.array([[-8.96, 11.07], [14.6, -11.28], [-13.08, -21.67], [-28.52, -11.48], [-2.47, 31.51]])
    labels = group_windows(v, centres, np.ones(5, bool), 320, centre=(160.0, 120.0))
    assert choose_group(labels, v, 5)[0] is None
