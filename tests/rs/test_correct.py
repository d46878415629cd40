"""Correction (rsfix.rs.correct) against exact simulation: PSNR of the corrected frame vs the global-shutter truth."""

import cv2
import numpy as np
import pytest

from rsfix import (CorrectionSettings, SensorTiming, WarpOptions, correct_still, render_global_shutter,
                   simulate_rolling_shutter, velocity_from_preview)
from rsfix.evaluate.metrics import psnr
from rsfix.rs.correct import frame_correction

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
V = np.array([300.0, 180.0])  # about 10 px right and 6 px down per frame


def _interior(h, w, m=24):
    mask = np.zeros((h, w), bool)
    mask[m:-m, m:-m] = True
    return mask


def reference_remap(rs: np.ndarray, v, tau: float, a: float) -> np.ndarray:
    """Independent one-step reference: solve y' = y + v_y tau (y' - a) per pixel by iteration, remap once."""
    h, w = rs.shape[:2]
    x, y = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    yp = y.copy()
    for _ in range(50):
        yp = y + v[1] * tau * (yp - a)
    xp = x + v[0] * tau * (yp - a)
    return cv2.remap(rs, xp.astype(np.float32), yp.astype(np.float32), cv2.INTER_CUBIC,
                     borderMode=cv2.BORDER_REPLICATE)


@pytest.mark.parametrize("anchor", ["middle", "top"])
def test_true_velocity_within_1db_of_reference(texture, anchor):
    rs0, rs1 = simulate_rolling_shutter(texture, V, T, frames=2)
    plan = frame_correction(V, T, anchor=anchor).plan
    fixed = correct_still(rs1, T, CorrectionSettings(anchor=anchor, warp=WarpOptions("cubic")), velocity=V).image
    truth = render_global_shutter(texture, V, 1 / F + plan.anchor_row * T.row_time_s, (320, 240))
    ref = reference_remap(rs1, V, T.row_time_s, plan.anchor_row)
    mask = _interior(240, 320)
    p_fixed, p_ref, p_raw = (psnr(x, truth, mask=mask) for x in (fixed, ref, rs1))
    assert abs(p_fixed - p_ref) <= 1.0
    assert p_fixed >= 35.0 and p_fixed - p_raw >= 15.0


def test_dtype_channels_alpha_kept(texture):
    rgba = np.dstack([texture[:240, :320], np.full((240, 320), 255, np.uint8)])
    for img in (rgba, rgba[:, :, 0], rgba.astype(np.uint16) * 257, rgba.astype(np.float32) / 255):
        out = correct_still(img, T, CorrectionSettings(warp=WarpOptions(border="constant")), velocity=V).image
        assert out.shape == img.shape and out.dtype == img.dtype
    out = correct_still(rgba, T, CorrectionSettings(warp=WarpOptions("nearest")), velocity=(0.0, 0.0)).image
    assert np.array_equal(out, rgba)


def test_size_mismatch_refused(texture):
    with pytest.raises(ValueError, match="timing is for"):
        correct_still(texture, T, velocity=V)


def test_capture_mode_2x(texture):
    """Velocity measured on 320x240 previews, applied to a 640x480 capture with its own timing."""
    big = cv2.resize(texture, (1040, 800), interpolation=cv2.INTER_CUBIC)
    small = texture
    readout_ms = 25.0
    tp = SensorTiming.from_readout_ms(240, 320, readout_ms, fps=F)
    tc = SensorTiming.from_readout_ms(480, 640, readout_ms, fps=F)
    vp = np.array([-240.0, 150.0])
    p0, p1 = simulate_rolling_shutter(small, vp, tp, frames=2)
    vc_true = vp * 2
    capture = simulate_rolling_shutter(big, vc_true, tc, frames=2)[1]
    v, est = velocity_from_preview(p0, p1, tp, (640, 480))
    assert np.allclose(v.as_array(), vc_true, rtol=0.02, atol=2.0)
    fixed = correct_still(capture, tc, CorrectionSettings(warp=WarpOptions("cubic")), velocity=v).image
    truth = render_global_shutter(big, vc_true, 1 / F + 239.5 * tc.row_time_s, (640, 480))
    mask = _interior(480, 640, 40)
    assert psnr(fixed, truth, mask=mask) - psnr(capture, truth, mask=mask) > 10.0


def test_deprecated_aliases_warn_and_match(texture):
    """correct_image, plan_correction and apply_correction stay one release: they warn, naming correct_still, and
    correct as it does."""
    import rsfix

    rs1 = simulate_rolling_shutter(texture, V, T, frames=2)[1]
    warp = WarpOptions("cubic")
    new = correct_still(rs1, T, CorrectionSettings(warp=warp), velocity=V)
    with pytest.warns(DeprecationWarning, match="correct_still"):
        old = rsfix.correct_image(rs1, velocity=V, timing=T, warp=warp)
    assert np.array_equal(old, new.image)
    with pytest.warns(DeprecationWarning, match="correct_still"):
        plan = rsfix.plan_correction(V, T)
    assert np.array_equal(plan.affine, new.correction.affine)
    zoomed = correct_still(rs1, T, CorrectionSettings(warp=warp, zoom=1.2), velocity=V).image
    with pytest.warns(DeprecationWarning, match="correct_still"):
        assert np.array_equal(rsfix.apply_correction(rs1, plan, warp), new.image)
    with pytest.warns(DeprecationWarning, match="correct_still"):
        assert np.array_equal(rsfix.apply_correction(rs1, plan, warp, zoom=1.2), zoomed)
    assert not {"correct_image", "plan_correction", "apply_correction"} & set(rsfix.__all__)


def test_frame_correction_is_the_map_and_its_warp(texture):
    """The global model's one per-frame correction: the affine as its map, its warp the still's."""
    from rsfix import InputError
    from rsfix.image.frame import RgbFrame

    rs1 = simulate_rolling_shutter(texture, V, T, frames=2)[1]
    fix = frame_correction(V, T)
    assert fix.source_points is fix.plan.affine
    assert np.array_equal(fix.apply(RgbFrame(rs1, 0.0)).image, correct_still(rs1, T, velocity=V).image)
    with pytest.raises(InputError, match="needs its velocity"):
        frame_correction(None, T)
