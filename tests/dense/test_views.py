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

    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, T, frames=2)
    truth = render_global_shutter(texture, v, 1 / F + A * T.row_time_s, (320, 240))
    rng = np.random.default_rng(1)
    rs0, rs1 = (np.clip(f + rng.normal(0, noise, f.shape), 0, 255).astype(np.uint8) for f in (rs0, rs1))
    s = QUALITY["balanced"]
    assert s.agreement_levels is not None
    m = interior()
    blended = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(s))
    alone = correct_dense(rs1, [(rs0, -1 / F)], T.row_time_s, A, settings(dataclasses.replace(s, agreement_levels=None)))
    gain = psnr(blended, truth, mask=m) - psnr(alone, truth, mask=m)
    assert gain >= (1.0 if noise else -0.1), gain
