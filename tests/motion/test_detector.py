"""Motion detection (rsfix.motion.detector, .lk, .exhaustive) against exact rolling-shutter simulation
(tolerances stated per test)."""

import numpy as np
import pytest

from rsfix import MotionOptions, InputError, SensorTiming, estimate_motion, simulate_rolling_shutter
from rsfix.motion.exhaustive import exhaustive_search, ssd_table
from rsfix.motion.lk import pyramid_levels
from rsfix.image.luma import luma_255
from rsfix.rs.scaler import displacement_to_velocity, velocity_to_displacement

T320 = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)


def _pair(scene, d):
    v = displacement_to_velocity(d, T320).as_array()
    frames = simulate_rolling_shutter(scene, v, T320, frames=2)
    return frames, velocity_to_displacement(v, T320)


@pytest.mark.parametrize("scene_name", ["texture", "photo"])
def test_lk_global_error_median_below_0p1px_up_to_15px(scene_name, request):
    """Issue #2 target: median error <= 0.1 px for displacements up to 15 px/frame at 320x240."""
    scene = request.getfixturevalue(scene_name)
    rng = np.random.default_rng(7)
    errors = []
    for k in range(16):
        ang, mag = rng.uniform(0, 2 * np.pi), 15.0 * (k + 1) / 16
        (f0, f1), truth = _pair(scene, (mag * np.cos(ang), mag * np.sin(ang)))
        est = estimate_motion(f0, f1)
        assert est.global_px is not None
        errors.append(np.hypot(*(est.global_px - truth)))
    assert np.median(errors) <= 0.1
    assert max(errors) <= 0.3


def test_lk_local_vectors_and_json(texture):
    (f0, f1), truth = _pair(texture, (4.3, -2.1))
    est = estimate_motion(f0, f1)
    assert est.local_px.shape == (16, 2) and est.valid.sum() >= 12
    assert np.all(np.abs(est.local_px[est.valid] - truth) < 0.3)
    doc = est.to_json()
    assert doc["method"] == "lk" and len(doc["local"]) == len(doc["valid"]) == len(doc["windows"]) == 16


def test_exhaustive_integer_baseline(texture):
    (f0, f1), truth = _pair(texture, (7.0, -3.0))
    est = estimate_motion(f0, f1, MotionOptions("exhaustive"))
    assert est.global_px.tolist() == [7.0, -3.0]
    assert est.windows.tolist() == [[100, 75, 120, 90]]  # centred 120 x 90 at 320 x 240


def test_exhaustive_engines_agree(texture):
    (f0, f1), _ = _pair(texture, (-5.4, 2.2))
    p, c = luma_255(f0)[::2, ::2], luma_255(f1)[::2, ::2]  # small, the direct engine is slow
    d1, _ = exhaustive_search(p, c, engine="opencv")
    d2, _ = exhaustive_search(p, c, engine="direct")
    assert d1.tolist() == d2.tolist()
    t = ssd_table(np.arange(16.0).reshape(4, 4), np.array([[5.0, 6.0], [9.0, 10.0]]))
    assert t[1, 1] == 0 and t[0, 0] == 4 * 25


def test_flat_frames_no_reliable_motion():
    flat = np.full((240, 320, 3), 128, np.uint8)
    est = estimate_motion(flat, flat)
    assert est.global_px is None and not est.valid.any()
    assert "flat" in est.reason
    rng = np.random.default_rng(0)
    a, b = (rng.integers(0, 256, (240, 320), dtype=np.uint8) for _ in range(2))  # unrelated frames
    assert estimate_motion(a, b).coarse_px is None  # the coarse stage did not match: no displacement to report
    assert estimate_motion(flat, flat, MotionOptions("exhaustive")).global_px is None


def test_half_flat_uses_textured_windows(texture):
    (f0, f1), truth = _pair(texture, (3.0, 1.0))
    f0, f1 = f0.copy(), f1.copy()
    f0[:120] = 90
    f1[:120] = 90
    est = estimate_motion(f0, f1)
    assert 0 < est.valid.sum() < 16
    assert np.hypot(*(est.global_px - truth)) < 0.15
    flat = est.windows[:, 1] + est.windows[:, 3] <= 120  # windows wholly in the flat half: not tracked at all
    assert flat.any() and not est.tracked[flat].any() and est.tracked[est.valid].all()


def test_frames_of_different_sizes():
    with pytest.raises(InputError, match="different shapes"):
        estimate_motion(np.zeros((240, 320)), np.zeros((240, 322)))


def test_image_smaller_than_layout():
    with pytest.raises(InputError, match="smaller than one"):
        estimate_motion(np.zeros((40, 60)), np.zeros((40, 60)), MotionOptions(template=(10, 10), search=(80, 80)))


def test_wide_short_frames_keep_their_rows():
    """A 4160 x 40 strip: halving it to the motion width would leave 5 rows, smaller than any window; it is
    measured at full resolution instead (it said the 520x5 copy was too small)."""
    import cv2

    base = cv2.GaussianBlur(np.random.default_rng(0).random((60, 4200)).astype(np.float32), (0, 0), 2)
    a, b = base[5:45, 10:4170], base[4:44, 5:4165]  # the content moves (+5, +1)
    assert np.abs(estimate_motion(a, b).global_px - (5, 1)).max() < 0.05


def test_a_bad_initial_guess_is_an_input_error(texture):
    for bad in ((np.nan, 0.0), (1, 2, 3), ("a", "b"), "ab"):
        with pytest.raises(InputError, match="initial"):
            estimate_motion(texture, texture, initial=bad)


def test_uint16_and_float_inputs(texture):
    (f0, f1), truth = _pair(texture, (2.5, 1.5))
    for a, b in ((f0.astype(np.uint16) * 257, f1.astype(np.uint16) * 257), (f0 / 255.0, f1 / 255.0)):
        assert np.hypot(*(estimate_motion(a, b).global_px - truth)) < 0.1


def test_pyramid_depth_reaches_search_window():
    assert pyramid_levels((10, 10), 35) == 2   # 5 * (2**3 - 1) = 35
    assert pyramid_levels((10, 10), 36) == 3
    assert pyramid_levels((10, 10), 4) == 0


@pytest.mark.parametrize("scale, sigma", [(2.0, 1.5), (2.0, 2.5), (3.0, 2.5)])
def test_a_clean_pair_of_smooth_content_is_not_refused(scale, sigma):
    """Issue #33: a pair of blurred photo content moving 1.7 px right and 6.7 px down per frame (24 fps, readout
    0.85): every window follows it within 0.5 px, so the windows make a consensus (they were all dropped as
    untextured before the vote).  With the precision test off (the old rule), the same pair is refused."""
    import cv2
    from dataclasses import replace

    from rsfix import MotionOptions, MotionPath, SensorTiming
    from rsfix.options import LKOptions
    from rsfix.sim.demo import sample_image
    from rsfix.sim.simulate import render_clip

    scene = cv2.GaussianBlur(cv2.resize(sample_image(), None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC),
                             (0, 0), sigma)
    t = SensorTiming.from_readout_fraction(240, 320, 0.85, 24.0)
    (a, _), (b, _) = render_clip(scene, MotionPath.constant((1.7 * 24, 6.7 * 24)), t, 2)
    est = estimate_motion(a, b)
    assert est.global_px is not None, est.reason
    tau = t.row_time_s
    truth = np.array([1.7, 6.7]) / (1 - 6.7 * 24 * tau)  # the exact displacement between rolling-shutter frames
    assert np.hypot(*(est.global_px - truth)) < 0.5 and est.valid.sum() >= 5
    old = replace(MotionOptions(), lk=LKOptions(precision_px=0.0))
    assert not estimate_motion(a, b, old).valid.any()  # the rule this replaces dropped every window


def test_smooth_windows_that_agree_join_the_group_not_its_vote():
    """Issue #33: content textured on its left only, smooth (precisely matched) elsewhere.  The textured windows
    make a consensus; the smooth ones that agree with it join the group (a turn's field is then fitted to every
    window that shows it: a blurred photo's 5 textured windows had left the rotation fit without enough), while
    the vote and its motion stay the textured windows' alone, to the bit."""
    from dataclasses import replace

    from helpers import textured
    from rsfix import MotionPath
    from rsfix.options import LKOptions
    from rsfix.sim.simulate import render_frame

    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)
    scene = textured((700, 900), seed=4, sigma=6.0)
    scene[:, :330] = textured((700, 900), seed=5, sigma=1.5)[:, :330]
    v = displacement_to_velocity((3.0, 1.5), t).as_array()
    a, b = (render_frame(scene, MotionPath.constant(v), frame_time_s=i / t.fps, row_time_s=t.row_time_s,
                         size=(320, 240), offset=(250, 200)) for i in (0, 1))
    est = estimate_motion(a, b)
    textured_only = estimate_motion(a, b, replace(MotionOptions(), lk=LKOptions(precision_px=0.0)))
    assert 5 <= textured_only.valid.sum() < 12 and est.valid.sum() == 16
    assert (est.valid >= textured_only.valid).all() and est.tracked[est.valid].all()
    assert np.array_equal(est.global_px, textured_only.global_px) and np.array_equal(est.voted, textured_only.voted)
    assert np.hypot(*(est.global_px - velocity_to_displacement(v, t))) < 0.1


def test_a_frame_too_smooth_for_the_windows_is_measured_whole():
    """Smooth, bright content moving fast (44 px a frame down at 50 fps, readout 0.8): no window is textured enough
    to track, yet the frames match by a translation.  The whole frame's translation (ECC from the coarse stage's
    guess) stands in, to the exact displacement of the middle row; unrelated frames are not aligned, even from a
    guess said to match."""
    import cv2

    from rsfix import MotionPath, SensorTiming
    from rsfix.image.luma import luma_u8
    from rsfix.motion.coarse import CoarseMotion
    from rsfix.motion.whole import whole_frame_translation
    from rsfix.sim.simulate import render_clip

    def smooth(seed):
        noise = cv2.GaussianBlur(np.random.default_rng(seed).normal(0, 1, (900, 900)).astype(np.float32), (0, 0), 6)
        return np.dstack([np.clip(180 + 3 * noise / noise.std(), 0, 255).astype(np.uint8)] * 3)

    t = SensorTiming.from_readout_fraction(240, 320, 0.8, 50.0)
    (a, _), (b, _) = render_clip(smooth(3), MotionPath.constant((300.0, 1900.0)), t, 2)
    est = estimate_motion(a, b)
    assert est.whole_frame and not est.tracked.any() and not est.valid.any() and est.to_json()["whole_frame"]
    tau = t.row_time_s
    dy = 1900.0 / 50.0 / (1 - 1900.0 * tau)  # the exact scaler (docs/conventions.md)
    dx = 300.0 * (1 / 50.0 + dy * tau)
    assert np.allclose(est.global_px, (dx, dy), atol=0.1), (est.global_px, dx, dy)
    ((c, _),) = render_clip(smooth(4), MotionPath.constant((0.0, 0.0)), t, 1)
    assert estimate_motion(a, c).global_px is None
    assert whole_frame_translation(luma_u8(a), luma_u8(c), CoarseMotion(est.coarse_px, 1.0)) is None
