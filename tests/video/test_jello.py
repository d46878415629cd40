"""Jello (issue #19): rows corrected along the camera's path fitted finer than the frame, against exact truth."""

import numpy as np
import pytest

from rsfix import CorrectionSettings, InputError, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import exact_correction, render_clip

F = 30.0
N = 16


def vibration(freq, amp, seed=1, pan=(120.0, 40.0)) -> MotionPath:
    return MotionPath.shake((freq,), (amp,), N, F, pan_px_s=pan, seed=seed)


def exact(frame, k, path, t):
    return exact_correction(frame, path, k / F, t)


@pytest.fixture(scope="module")
def big_photo(photo):
    import cv2

    return cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)


def scores(tmp_path, scene, path, fraction):
    t = SensorTiming.from_readout_fraction(240, 320, fraction, F)
    pairs = list(render_clip(scene, path, t, N))
    src = tmp_path / "in"
    src.mkdir(exist_ok=True)
    for k, (rs, _) in enumerate(pairs):
        write_image(src / f"{k:03d}.png", rs, replace=True)
    m = np.zeros((240, 320), bool)
    m[16:-16, 16:-16] = True
    out = {"raw": np.mean([psnr(rs, gs, mask=m) for rs, gs in pairs]),
           "exact": np.mean([psnr(exact(rs, k, path, t), gs, mask=m) for k, (rs, gs) in enumerate(pairs)])}
    for traj in ("constant", "path", "auto"):
        dst = tmp_path / traj
        rep = correct_video(src, dst, TimingSpec(readout_fraction=fraction, fps=F),
                            CorrectionSettings(trajectory=traj), force=True)
        assert rep.frames == N
        out[traj] = np.mean([psnr(read_image(dst / f"{k:06d}.png"), gs, mask=m) for k, (_, gs) in enumerate(pairs)])
        if traj == "path":
            out["spread"] = np.median([f.band_spread_px for f in rep.motions if f.band_spread_px is not None])
            out["residual"] = np.median([f.path_residual_px for f in rep.motions if f.path_residual_px is not None])
            assert all(f.band_shift_px is not None and len(f.band_shift_px) == 8 for f in rep.motions if f.valid)
        out[traj + " models"] = rep.frames_corrected_by
    return out


def test_vibration_reaches_the_exact_correction(tmp_path, big_photo):
    """10 Hz vibration at readout 0.6: the per-frame model gets about 20 % of the exact gain, the path
    at least 85 % (benchmarks/bench_jello.py measured 91-100 % over 12 clips)."""
    s = scores(tmp_path, big_photo, vibration(10.0, 2.0), 0.6)
    share = (s["path"] - s["raw"]) / (s["exact"] - s["raw"])
    assert share >= 0.85 and s["path"] > s["constant"] + 3, s
    # the default chooses the path for (nearly) every frame here, and gets its gain
    assert s["auto models"].get("path", 0) >= N - 2, s
    assert (s["auto"] - s["raw"]) / (s["exact"] - s["raw"]) >= 0.85, s
    # the measured criterion: the path explains the bands far better than one motion per pair
    assert s["spread"] > 0.5 and s["residual"] < 0.3 * s["spread"], s


def test_steady_motion_is_not_worse(tmp_path, big_photo):
    s = scores(tmp_path, big_photo, vibration(0.0, 0.0), 0.8)
    assert s["path"] >= s["constant"] - 0.1, s
    assert s["spread"] < 0.2, s  # steady: nothing for a path to explain
    # the default keeps the per-frame model: the same result as constant
    assert s["auto models"] == {"constant": N}, s
    assert abs(s["auto"] - s["constant"]) < 1e-9, s


def test_path_needs_video_and_the_global_model():
    with pytest.raises(InputError, match="global model"):
        CorrectionSettings(model="dense", trajectory="path")
    from rsfix.dense.trajectories import check_both_sides

    with pytest.raises(InputError, match="video"):
        check_both_sides("path", False)


def test_a_moving_object_does_not_turn_into_jello(tmp_path, big_photo):
    """The top third moves at 400 px/s, the rest at 100 px/s, both steady: the bands disagree, but no path
    explains them, so the default keeps the per-frame model on every frame."""
    from rsfix.sim.simulate import render_frame

    t = SensorTiming.from_readout_fraction(240, 320, 0.8, F)
    src = tmp_path / "in"
    src.mkdir()
    for k in range(N):
        regions = [render_frame(big_photo, MotionPath.constant(v), frame_time_s=k / F, row_time_s=t.row_time_s,
                                size=(320, 240)) for v in ((400.0, 0.0), (100.0, 0.0))]
        write_image(src / f"{k:03d}.png", np.where(np.arange(240)[:, None, None] < 80, *regions))
    spec = TimingSpec(readout_fraction=0.8, fps=F)
    auto = correct_video(src, tmp_path / "auto", spec, CorrectionSettings(), force=True)
    assert auto.frames_corrected_by == {"constant": N}, [(m.band_spread_px, m.path_residual_px) for m in auto.motions]
    correct_video(src, tmp_path / "const", spec, CorrectionSettings(trajectory="constant"), force=True)
    for k in range(N):
        assert np.array_equal(read_image(tmp_path / "auto" / f"{k:06d}.png"),
                              read_image(tmp_path / "const" / f"{k:06d}.png"))


def test_a_wide_lenss_rows_are_not_taken_for_jello():
    """A 116-degree pinhole tilting steadily: its top and bottom bands move twice the centre's (``1 + lever^2 /
    f^2``), which one motion per pair does not explain and the sub-frame path took for a motion changing within the
    frame (issue #33: auto then corrected the clip along the path, which lacks the lens's horizontal growth, at 70 %
    of the exact gain).  With the focal length known, one motion per pair with the pinhole's growth explains them."""
    from rsfix.lens import focal_from_fov
    from rsfix.video.jello import JELLO_SPREAD_PX, _per_pair

    f = focal_from_fov(320, 116.0)
    rows = (np.arange(8) + 0.5) * 240 / 8 - 0.5
    lever = rows - 119.5
    dy = -0.6 * (1 + (lever / f) ** 2)  # px per pair at 24 fps
    bands = np.column_stack([rows, np.zeros(8), np.full(8, 1 / 24), np.full(8, 1.1), dy, np.full(8, np.nan), lever])
    assert np.sqrt(np.mean(_per_pair(bands))) > JELLO_SPREAD_PX
    assert np.sqrt(np.mean(_per_pair(bands, f))) < 1e-9


def test_beside_a_flash_the_path_is_not_held_to_the_bridges_mean(photo):
    """The tracker's motion across a flash is the bridge's mean over its frames; a shaking camera's path need not
    hold it, so path_agrees is not asked there (a fresh case's frame before the flash fell back to one motion and
    lost 18 dB); elsewhere it still keeps a path that disagrees with the windows out."""
    import cv2

    from rsfix.video.jello import PathTracker, path_explains
    from rsfix.video.temporal import FrameMotion

    path = FrameMotion(9, 0.36, (1.0, 50.0), (25.0, 1250.0), True, 2, band_spread_px=2.0, path_residual_px=0.1)
    tracked = FrameMotion(9, 0.36, (-12.0, 48.0), (-300.0, 1200.0), True, 2)
    pair_range = ((0.0, 49.0), (2.0, 52.0))  # the tracked dx -12 is past the range by more than 1 px + 10 %
    assert not path_explains(path, tracked, pair_range)
    assert path_explains(path, tracked, None)
    t = SensorTiming.from_readout_fraction(240, 320, 0.5, 30.0)
    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    frames = [rs for rs, _ in render_clip(scene, MotionPath.shake((6.0,), (3.0,), 12, 30.0, pan_px_s=(200.0, 50.0)),
                                          t, 12)]
    frames[6] = np.clip(frames[6].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8)
    pt = PathTracker(t, 119.5)
    for k, f in enumerate(frames):
        pt.push(k / 30.0, cv2.cvtColor(f, cv2.COLOR_RGB2GRAY))
    assert [k for k in range(12) if pt.beside_flash(k)] == [5, 6, 7]


def test_each_side_of_a_flash_has_its_own_path(photo):
    """The path through a lit frame is not seen: a frame beside a flash is fitted from its own side's pairs, as if
    its shot ended (or began) there (a fresh case's frame before the flash lost 5 dB against its shot alone
    when the bridge's bands, two frame periods of a 10 Hz shake apart, bent its path)."""
    import cv2

    from rsfix.video.jello import PathTracker

    t = SensorTiming.from_readout_fraction(240, 320, 0.5, 25.0)
    scene = cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)
    path = MotionPath.shake((8.0, 4.0), (10.0, 6.0), 14, 25.0, pan_px_s=(150.0, 60.0))
    frames = [cv2.cvtColor(rs, cv2.COLOR_RGB2GRAY) for rs, _ in render_clip(scene, path, t, 14)]
    frames[7] = np.clip(frames[7].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8)

    def paths(clip, first):
        pt = PathTracker(t, 119.5)
        for k, f in enumerate(clip):
            pt.push((first + k) / 25.0, f)
        pt.finish()
        return pt, {first + k: pt.frame(k) for k in range(len(clip))}

    pt, whole = paths(frames, 0)
    assert pt.beside_flash(6) and pt.beside_flash(8)
    _, before = paths(frames[:7], 0)
    _, after = paths(frames[8:], 8)
    rows = np.linspace(0.0, 239.0, 9)
    for k, alone in ((6, before[6]), (8, after[8])):
        assert whole[k] is not None and alone is not None
        np.testing.assert_allclose(whole[k].moved(rows), alone.moved(rows), atol=1e-6)
