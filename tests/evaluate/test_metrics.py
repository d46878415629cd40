"""Image metrics (rsfix.evaluate.metrics) against reference values."""

import numpy as np
import pytest

from rsfix.evaluate.metrics import psnr, ssim


def test_ssim_known_values():
    rng = np.random.default_rng(42)
    a = (rng.random((64, 80)) * 255).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-40, 41, a.shape), 0, 255).astype(np.uint8)
    # reference: skimage.metrics.structural_similarity(a, b, gaussian_weights=True, sigma=1.5,
    #            use_sample_covariance=False, data_range=255), scikit-image 0.26
    assert ssim(a, b) == pytest.approx(0.9539740057695547, abs=1e-9)
    c = (rng.random((64, 80, 3)) * 255).astype(np.uint8)
    d = np.clip(c.astype(int) + rng.integers(-40, 41, c.shape), 0, 255).astype(np.uint8)
    assert ssim(c, d) == pytest.approx(0.9533070004257048, abs=1e-9)  # same, channel_axis=2
    # constant images: SSIM = (2 a b + C1) / (a^2 + b^2 + C1)
    c1 = (0.01 * 255) ** 2
    assert ssim(np.full((32, 32), 100, np.uint8), np.full((32, 32), 120, np.uint8)) == pytest.approx(
        (2 * 100 * 120 + c1) / (100 ** 2 + 120 ** 2 + c1))
    assert ssim(a, a) == pytest.approx(1.0)
    assert psnr(np.zeros((4, 4), np.uint8), np.full((4, 4), 255, np.uint8)) == pytest.approx(0.0)
