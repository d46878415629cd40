"""The views' weights in strips and their one-pass blend give the whole-frame chain's output (rsfix.dense.views,
rsfix.image.frame.blend_planes)."""

import numpy as np
import pytest

from rsfix import SensorTiming, simulate_rolling_shutter
from rsfix.dense.correct import correct_frame
from rsfix.dense.settings import dense_settings
from rsfix.dense.velocity import finite_vectors, measure_flows
from rsfix.dense.views import STRIP_ROWS, phase_weight
from rsfix.image.frame import RgbFrame, blend_planes, rgb_to_yuv420
from rsfix.image.sampling import mix_images, outside
from rsfix.options import WarpOptions
from rsfix.sim.demo import sample_image

F = 30.0


@pytest.fixture(scope="module")
def corrected():
    """Three rolling-shutter frames of the sample photo (moving (900, 200) px/s, 400 rows: strips and a remainder)
    and the middle one's balanced correction with both neighbours."""
    t = SensorTiming.from_readout_fraction(400, 560, 0.9, F)
    frames = simulate_rolling_shutter(sample_image(), (900.0, 200.0), t, frames=3)
    s = dense_settings("balanced")
    flows = measure_flows(frames[1], [(frames[0], -1 / F), (frames[2], 1 / F)], s)
    return frames, correct_frame(flows, t.row_time_s, (400 - 1) / 2, s, "accelerating"), s


def _chained(fix, frame, neighbours, s, warp):
    """The views blended as before: whole-frame weights (``~outside``, :func:`phase_weight`, the agreement
    ``exp(-(d / levels)**2)``) and the fractions mixed in one after the other, rounded after each."""
    maps = [m() for m in fix.maps.lazy()]
    views = [f.warp_map(*m, interp=warp.interp, border=warp.border) for f, m in zip([frame, *neighbours], maps)]
    inside = [~outside(*m) for m in maps]
    phases = [phase_weight(*m, s.phase_strength) for m in maps]
    total = inside[0].astype(np.float32) * phases[0]
    out, fractions = views[0], []
    for view, view_in, phase in zip(views[1:], inside[1:], phases[1:]):
        d = np.abs(view.luma.astype(np.float32) - views[0].luma.astype(np.float32))
        wk = np.exp(-(d / np.float32(s.agreement_levels)) ** 2).astype(np.float32)
        wk[~inside[0]] = 1.0
        wk *= view_in * phase
        total += wk
        fractions.append(wk / np.maximum(total, np.float32(1e-30)))
    for view, frac in zip(views[1:], fractions):
        out = out.mix(frac, view)
    return out


@pytest.mark.parametrize("yuv", [False, True])
def test_strips_and_one_pass_blend_match_the_chain(corrected, yuv):
    """Within 1 level of 8 bits of the whole-frame chain, on every plane (RGB, and YUV 4:2:0 as video decodes)."""
    frames, fix, s = corrected
    assert s.agreement_levels and s.phase_strength > 0 and frames[0].shape[0] % STRIP_ROWS
    wrap = (lambda im, t: rgb_to_yuv420(RgbFrame(im, t))) if yuv else (lambda im, t: RgbFrame(im, t))
    frame, neighbours = wrap(frames[1], 0.0), [wrap(frames[0], -1 / F), wrap(frames[2], 1 / F)]
    warp = WarpOptions()
    new, old = fix.apply(frame, neighbours, None, warp), _chained(fix, frame, neighbours, s, warp)
    planes = ("y", "u", "v") if yuv else ("image",)
    for p in planes:
        a, b = getattr(new, p).astype(int), getattr(old, p).astype(int)
        assert a.shape == b.shape
        assert np.abs(a - b).max() <= 1, p
        assert np.mean(a != b) < 0.25, p  # rounding once: most pixels exactly as before
    y_old = old.y if yuv else old.luma
    assert outside(*fix.maps.lazy()[0]()).sum() > 1000  # the own view misses some pixels: the neighbours fill them
    assert np.abs(y_old.astype(int) - frame.luma.astype(int)).mean() > 1  # the correction moved the content


def test_blend_planes_is_the_chain_rounded_once():
    rng = np.random.default_rng(3)
    a, b, c = (rng.integers(0, 256, (150, 70, 3), dtype=np.uint8) for _ in range(3))
    f1, f2 = (rng.random((150, 70), dtype=np.float32) for _ in range(2))
    f1[:40] = 0.0  # where no view is mixed in, the plane itself
    f2[:40] = 0.0
    chain = mix_images(mix_images(a, b, f1), c, f2)
    once = blend_planes(a, [b, c], [f1, f2])
    assert once.dtype == np.uint8 and np.abs(once.astype(int) - chain.astype(int)).max() <= 1
    np.testing.assert_array_equal(once[:40], a[:40])
    exact = a + f1[..., None] * (b - a.astype(np.float32))
    exact += f2[..., None] * (c - exact)
    assert np.abs(once - exact).max() <= 0.5 + 1e-3  # one rounding of the exact mix
    g = rng.random((150, 70), dtype=np.float32)
    np.testing.assert_allclose(blend_planes(g, [g * 0 + 1], [f1]), g + f1 * (1 - g), rtol=1e-6)


def test_finite_vectors():
    v = np.zeros((3, 4, 2), np.float32)
    v[0, 1, 0], v[1, 2, 1], v[2, 3] = np.nan, np.inf, -np.inf
    np.testing.assert_array_equal(finite_vectors(v), np.isfinite(v).all(axis=2))
    assert finite_vectors(v).sum() == 9
