"""The dense model's correction (rsfix.dense.correct) against exact simulation."""

from dataclasses import replace

import numpy as np
import pytest

from helpers import dense as settings
from helpers import interior, two_regions

from rsfix import CorrectionSettings, SensorTiming, correct_still, render_global_shutter, simulate_rolling_shutter
from rsfix.dense import QUALITY, correct_dense
from rsfix.evaluate.metrics import psnr
from rsfix.options import WarpOptions

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
A = 119.5


@pytest.mark.parametrize("quality", list(QUALITY))
def test_dense_agrees_with_affine_on_constant_motion(texture, quality):
    """The two models agree within 0.5 dB through the same bilinear sampling (measured 0.00-0.24 dB).  The default
    kernel (cubic-clamped) raises both by more than 3 dB (measured 3.7-4.4 dB against the exact simulation),
    and the flow's own error then shows: the ``fast`` preset's dense model is 0.87 dB below the exact velocity's
    global model, ``balanced`` and ``best`` 0.13 dB (docs/sharpness.md)."""
    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    m = interior()
    scores = {}
    for interp in ("linear", "cubic-clamped"):
        glob = correct_still(rs1, T, CorrectionSettings(warp=WarpOptions(interp)), velocity=v).image
        dense = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A,
                              replace(settings(quality), warp=WarpOptions(interp)))
        scores[interp] = psnr(glob, truth, mask=m), psnr(dense, truth, mask=m)
    (lin_glob, lin_dense), (glob, dense) = scores["linear"], scores["cubic-clamped"]
    assert abs(lin_glob - lin_dense) <= 0.5, scores
    assert glob > lin_glob + 3.0 and dense > lin_dense + 3.0, scores


def test_two_regions_moving_differently(texture):
    """The paper's Fig. 13 case: one global velocity cannot correct both regions; the dense model does."""
    from rsfix import estimate_motion
    from rsfix.rs.scaler import displacement_to_velocity

    (rs0, rs1), truth = two_regions(texture, (330.0, 0.0), (-270.0, 0.0), T)
    est = estimate_motion(rs0, rs1)
    glob = correct_still(rs1, T, velocity=displacement_to_velocity(est.global_px, T)).image \
        if est.global_px is not None else rs1
    dense = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings())
    regions = {"top": interior(24, 100), "bottom": interior(140, -24)}
    gains_dense = {k: psnr(dense, truth, mask=m) - psnr(rs1, truth, mask=m) for k, m in regions.items()}
    gains_glob = {k: psnr(glob, truth, mask=m) - psnr(rs1, truth, mask=m) for k, m in regions.items()}
    assert min(gains_dense.values()) > 8.0, gains_dense
    assert min(gains_glob.values()) < 3.0, gains_glob


def test_capture_mode_paths(texture):
    """A frame corrected with the one before it is the pair path (views included); a larger capture is
    corrected with the preview's velocity field, resampled (and zoom applies to both)."""
    import cv2

    from rsfix import Preview, TimingSpec, correct_still
    from rsfix.dense import correct_dense_from_preview
    from rsfix.image.sampling import remap_image
    from rsfix.stabilize.framing import zoom_grid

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


def test_correct_frame_is_what_correct_dense_applies(texture):
    """The dense model's one per-frame correction: its maps (and the own one at points) and views."""
    from rsfix.dense import correct_frame, dense_settings, measure_flows
    from rsfix.image.frame import RgbFrame

    rs0, rs1 = simulate_rolling_shutter(texture, (240.0, 90.0), T, frames=2)
    s = dense_settings("balanced")
    fix = correct_frame(measure_flows(rs1, [(rs0, -1 / F)], s), T.row_time_s, A, s, "constant")
    out = fix.apply(RgbFrame(rs1, 0.0), [RgbFrame(rs0, -1 / F)]).image
    assert np.array_equal(out, correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings()))
    mx, my = fix.maps.lazy()[0]()
    y, x = np.array([10, 120, 230]), np.array([5, 160, 300])
    px, py = fix.source_points(x.astype(np.float32), y.astype(np.float32))
    assert np.allclose(px, mx[y, x], atol=1e-3) and np.allclose(py, my[y, x], atol=1e-3)
