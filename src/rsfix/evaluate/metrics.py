"""Image quality metrics: PSNR and SSIM (Wang et al. 2004, Gaussian window)."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from ..image.dtype import data_range

__all__ = ["psnr", "ssim"]


def _pair(a, b, mask):
    a = np.asarray(a)
    b = np.asarray(b)
    if a.shape != b.shape:
        raise InputError(f"images to compare have different shapes {a.shape} and {b.shape}")
    if mask is not None:
        mask = np.asarray(mask, bool)
        if mask.shape != a.shape[:2]:
            raise InputError(f"mask of shape {mask.shape} does not match image {a.shape[:2]}")
    return a, b, mask


def psnr(a: np.ndarray, b: np.ndarray, *, mask: np.ndarray | None = None, peak: float | None = None) -> float:
    """Peak signal-to-noise ratio in dB over all channels (and the pixels of ``mask``)."""
    a, b, mask = _pair(a, b, mask)
    peak = data_range(a.dtype) if peak is None else peak
    d = a.astype(np.float64) - b.astype(np.float64)
    if mask is not None:
        d = d[mask]
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else 10.0 * np.log10(peak * peak / mse)


def ssim(a: np.ndarray, b: np.ndarray, *, mask: np.ndarray | None = None, peak: float | None = None) -> float:
    """Structural similarity, mean over pixels (of ``mask``) and channels.

    Gaussian window sigma = 1.5, K1 = 0.01, K2 = 0.03, as in Wang et al.
    (2004) and ``skimage.metrics.structural_similarity(...,
    gaussian_weights=True, sigma=1.5, use_sample_covariance=False)``.
    """
    a, b, mask = _pair(a, b, mask)
    peak = data_range(a.dtype) if peak is None else peak
    a = a.astype(np.float64).reshape(a.shape[0], a.shape[1], -1)
    b = b.astype(np.float64).reshape(b.shape[0], b.shape[1], -1)
    c1, c2 = (0.01 * peak) ** 2, (0.03 * peak) ** 2
    blur = lambda x: cv2.GaussianBlur(x, (11, 11), 1.5, borderType=cv2.BORDER_REFLECT)  # noqa: E731
    vals = []
    for c in range(a.shape[2]):
        x, y = a[:, :, c], b[:, :, c]
        mx, my = blur(x), blur(y)
        sxx = blur(x * x) - mx * mx
        syy = blur(y * y) - my * my
        sxy = blur(x * y) - mx * my
        m = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sxx + syy + c2))
        # skimage crops (win_size - 1) / 2 = 5 pixels at each border
        inner = np.zeros(m.shape, bool)
        inner[5:-5, 5:-5] = True
        if mask is not None:
            inner &= mask
        vals.append(m[inner].mean())
    return float(np.mean(vals))
