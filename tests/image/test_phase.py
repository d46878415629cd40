"""Phase-compensated sharpening (``--interp cubic-phase``, :mod:`rsfix.image.phase`; issue #36)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from helpers import textured

from rsfix.evaluate.quality import sharpness_kept
from rsfix.image.phase import affine_gains, phase_gain, sharpen_phase
from rsfix.image.sampling import remap_image, warp_affine, warp_strips
from rsfix.sim.demo import sample_image

_BOX3 = np.ones((3, 3), np.uint8)


def _shifted_truths():
    """The sample photograph area-averaged 2x (the input) and the same averaged one full-size pixel to the right,
    below, and both (the input moved by half a pixel: the truth of a half-pixel shift, with nothing interpolated)."""
    gray = cv2.cvtColor(sample_image(), cv2.COLOR_RGB2GRAY)
    h, w = (gray.shape[0] - 2) // 2 * 2, (gray.shape[1] - 2) // 2 * 2

    def down(ix, iy):
        return cv2.resize(gray[iy:iy + h, ix:ix + w], (w // 2, h // 2), interpolation=cv2.INTER_AREA)

    return down(0, 0), {(ix / 2, iy / 2): down(ix, iy) for ix, iy in ((1, 0), (0, 1), (1, 1))}


def _psnr(a, b):
    d = a[8:-8, 8:-8].astype(np.float64) - b[8:-8, 8:-8]
    return 10 * np.log10(255.0 ** 2 / np.mean(d ** 2))


def test_half_pixel_shift_keeps_more_of_the_truth():
    """Half a pixel in x or y: the step keeps >= 0.85 of the truth's Laplacian energy (issue #36's target; the clamped
    cubic alone < 0.75, the gain 0.1 kept 0.81, 0.2 keeps 0.90), and its PSNR against the truth is no lower (x, y
    and both: 0.25 falls under it on the diagonal)."""
    base, truths = _shifted_truths()
    for (fx, fy), truth in truths.items():
        m = np.array([[1.0, 0.0, fx], [0.0, 1.0, fy]])
        plain, sharp = (warp_affine(base, m, interp=i) for i in ("cubic-clamped", "cubic-phase"))
        kept_plain, kept_sharp = sharpness_kept(plain, truth), sharpness_kept(sharp, truth)
        assert kept_sharp > kept_plain + 0.05, (fx, fy, kept_plain, kept_sharp)
        if fx == 0 or fy == 0:
            assert kept_plain < 0.75 and kept_sharp >= 0.85, (fx, fy, kept_plain, kept_sharp)
        assert _psnr(sharp, truth) >= _psnr(plain, truth), (fx, fy)


@pytest.mark.parametrize("shift", [(0.0, 0.0), (3.0, -2.0), (-7.0, 1.0)])
def test_whole_pixel_shift_unchanged(shift):
    img = textured((48, 64), seed=3)
    m = np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]]])
    assert np.array_equal(warp_affine(img, m, interp="cubic-phase"), warp_affine(img, m, interp="cubic-clamped"))
    assert float(phase_gain(np.array([0.0, 5.0, -3.0])).max()) == 0.0


def _inside_3x3(out, ref):
    """Every pixel of ``out`` within the 3 x 3 range of ``ref`` (the unsharpened warp) around it."""
    lo = cv2.erode(ref, _BOX3, borderType=cv2.BORDER_REPLICATE)
    hi = cv2.dilate(ref, _BOX3, borderType=cv2.BORDER_REPLICATE)
    return bool(((out >= lo) & (out <= hi)).all())


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_no_pixel_leaves_its_neighbourhood_range(dtype):
    gray = textured((72, 96), seed=5)[:, :, 1]
    plane = gray.astype(dtype) if dtype == np.uint8 else gray.astype(dtype) * 257 if dtype == np.uint16 \
        else gray.astype(np.float32) / 255
    affines = [np.array([[1.0, 0.03, 0.5], [0.0, 0.98, 0.37]]), np.array([[1.02, -0.01, 0.25], [0.01, 1.0, -0.5]])]
    for m in affines:
        out, ref = (warp_affine(plane, m, interp=i) for i in ("cubic-phase", "cubic-clamped"))
        assert _inside_3x3(out, ref) and not np.array_equal(out, ref)
    gx, gy = np.meshgrid(np.arange(96, dtype=np.float32), np.arange(72, dtype=np.float32))
    mx, my = gx + 0.4 + 0.01 * gy, gy - 0.3 + 0.005 * gx
    out, ref = (remap_image(plane, mx, my, interp=i) for i in ("cubic-phase", "cubic-clamped"))
    assert _inside_3x3(out, ref) and not np.array_equal(out, ref)


def test_bands_take_each_bands_phase():
    """A band-by-band warp is sharpened by each band's own phase: the same as each band's affine warp."""
    plane = textured((64, 80), seed=6)[:, :, 0]
    bands = [(0, 32, np.array([[1.0, 0.01, 0.5], [0.0, 1.0, 0.25]])),
             (32, 64, np.array([[1.0, -0.02, -0.3], [0.0, 1.0, 32.5]]))]
    out = warp_strips(plane, bands, interp="cubic-phase")
    for y0, y1, m in bands:
        band = warp_affine(plane, m, interp="cubic-phase", size=(80, y1 - y0))
        # the band's own warp sharpens its 2 edge rows against its own border, the strips against the next band
        assert np.array_equal(out[y0 + 2:y1 - 2], band[2:-2])


def test_gains_per_row_for_the_translation_model():
    gx, gy = affine_gains(np.array([[1.0, 0.01, 0.5], [0.0, 0.99, 0.5]]), (40, 30))
    assert gx.shape == gy.shape == (30, 1)
    gx, gy = affine_gains(np.array([[1.01, 0.0, 0.5], [0.02, 1.0, 0.5]]), (40, 30))
    assert gx.shape == gy.shape == (30, 40)
    assert np.isclose(phase_gain(np.array([0.5]))[0], phase_gain(np.array([-1.5]))[0])
    assert phase_gain(np.array([0.25]))[0] < phase_gain(np.array([0.5]))[0]


def test_rgb_channels_each_sharpened():
    img = textured((40, 56), seed=7)
    m = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]])
    out = warp_affine(img, m, interp="cubic-phase")
    ref = warp_affine(img, m, interp="cubic-clamped")
    g = affine_gains(m, (56, 40))
    for c in range(3):
        assert np.array_equal(out[:, :, c], sharpen_phase(np.ascontiguousarray(ref[:, :, c]), *g))
