"""Neighbours' views blended in (rsfix.dense.views)."""

import numpy as np
import pytest

from helpers import dense as settings
from helpers import interior

from rsfix import SensorTiming, render_global_shutter, simulate_rolling_shutter
from rsfix.dense import QUALITY, correct_dense
from rsfix.evaluate.metrics import psnr

F = 30.0
T = SensorTiming.from_readout_fraction(240, 320, 1.0, F)
A = 119.5



def _noisy_pair(texture, noise: float):
    """An exact pair moving (240, 90) px/s with sensor noise of ``noise`` levels (independent per frame), and the
    truth of its second frame."""
    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    rng = np.random.default_rng(1)
    rs0, rs1 = (np.clip(f + rng.normal(0, noise, f.shape), 0, 255).astype(np.uint8) for f in (rs0, rs1))
    return rs0, rs1, truth

def test_view_fractions_weigh_views_by_agreement():
    from rsfix.dense import view_fractions

    h, w = 4, 6
    inside = (np.zeros((h, w), np.float32), np.zeros((h, w), np.float32))  # every source at pixel (0, 0)
    off = (np.full((h, w), -5.0, np.float32), np.zeros((h, w), np.float32))
    own = np.full((h, w), 100, np.uint8)
    same, differs = own.copy(), own + np.uint8(20)
    (f,) = view_fractions(own, inside, [(same, inside)], 20.0)
    assert np.allclose(f, 0.5)  # two equal views: their mean
    (f,) = view_fractions(own, inside, [(differs, inside)], 20.0)
    assert np.allclose(f, np.exp(-1) / (1 + np.exp(-1)))
    (f,) = view_fractions(own, inside, [(differs, inside)], None)
    assert not f.any()  # no blending: the frame's own view stays
    (f,) = view_fractions(own, off, [(differs, inside)], None)
    assert np.all(f == 1)  # the frame did not see the point: the neighbour's view
    f1, f2 = view_fractions(own, inside, [(same, off), (same, inside)], 20.0)
    assert not f1.any() and np.allclose(f2, 0.5)  # a neighbour that did not see it adds nothing


@pytest.mark.parametrize("noise", [0.0, 4.0])
def test_blending_neighbour_views(texture, noise):
    """Exact frames: the neighbour's view agrees, blending costs nothing.  Sensor noise (sigma 4 levels,
    independent per frame): averaging two views of each point gains (measured 1.9 dB; asserted >= 1)."""
    import dataclasses

    rs0, rs1, truth = _noisy_pair(texture, noise)
    s = QUALITY["balanced"]
    assert s.agreement_levels is not None
    m = interior()
    blended = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(s))
    alone = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(dataclasses.replace(s, agreement_levels=None)))
    gain = psnr(blended, truth, mask=m) - psnr(alone, truth, mask=m)
    assert gain >= (1.0 if noise else -0.1), gain


def test_phase_weight_is_one_on_pixels_and_falls_half_way():
    from rsfix.dense.views import phase_weight

    x = np.array([[0.0, 0.5, 1.0, -0.5, 3.25]], np.float32)
    y = np.zeros_like(x)
    w = phase_weight(x, y, 0.7)
    assert w.dtype == np.float32
    np.testing.assert_allclose(w, [[1.0, 0.3, 1.0, 0.3, 1 - 0.7 * 0.75]], rtol=1e-6)
    np.testing.assert_allclose(phase_weight(x + 0.5, y + 0.5, 0.7)[0, 0], 0.09, rtol=1e-6)  # both axes: 0.3 x 0.3


def test_of_two_views_that_agree_the_one_read_on_its_pixels_counts_more():
    """The frame's own view read half-way between pixels (the most blurred) and a neighbour's read on them: with
    phases, the neighbour's fraction is 1 / (1 + 0.3^2) = 0.92 (without: 0.5)."""
    from rsfix.dense.views import phase_weight, view_fractions

    luma = np.full((4, 4), 100, np.uint8)
    gx, gy = np.meshgrid(np.arange(4, dtype=np.float32), np.arange(4, dtype=np.float32))
    own, other = (gx + 0.5, gy + 0.5), (gx, gy)
    inside = (np.ones((4, 4), bool), [np.ones((4, 4), bool)])
    plain = view_fractions(luma, None, [(luma, None)], 20.0, inside=inside)
    phases = (phase_weight(*own, 0.7), [phase_weight(*other, 0.7)])
    weighted = view_fractions(luma, None, [(luma, None)], 20.0, inside=inside, phases=phases)
    np.testing.assert_allclose(plain[0], 0.5)
    np.testing.assert_allclose(weighted[0], 1 / 1.09, rtol=1e-5)


@pytest.mark.parametrize("noise", [0.0, 4.0])
def test_phase_weighted_blending_against_the_plain_blend(texture, noise):
    """The presets weigh each view by its phase (``phase_strength`` 0.8).  Exact frames: at least the plain blend
    (measured +0.17 dB at 0.8, +0.18 at 0.7); sensor noise (sigma 4): most of the blend's gain over the frame alone
    is kept (measured 2.45 of 2.59 dB at 0.8, 2.51 at 0.7)."""
    import dataclasses

    rs0, rs1, truth = _noisy_pair(texture, noise)
    s = QUALITY["balanced"]
    assert s.phase_strength == 0.8
    m = interior()
    score = {k: psnr(correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(q)), truth, mask=m)
             for k, q in (("phase", s), ("plain", dataclasses.replace(s, phase_strength=0.0)),
                          ("alone", dataclasses.replace(s, agreement_levels=None)))}
    if noise:
        assert score["phase"] - score["alone"] >= 0.8 * (score["plain"] - score["alone"]) > 1.5, score
    else:
        assert score["phase"] >= score["plain"] + 0.05, score
