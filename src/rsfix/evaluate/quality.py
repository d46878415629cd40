"""What a viewer sees beside PSNR: detail kept (sharpness), regions made worse than the input (torn), and
how steady both stay over a clip (flicker).

- *sharpness kept*: the mean squared 3x3 Laplacian of the luma over the frame without a 1/16 margin on
  each side, divided by the same of a reference (the global-shutter truth, or the input frame where there
  is none).  Interpolation lowers it (a half-pixel shift through linear interpolation keeps about 0.4).
- *torn*: the share of 16x16 interior blocks whose mean squared error against the truth is more than twice
  the uncorrected frame's and above 100 (8-bit levels squared).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from ..image.dtype import data_range
from ..image.luma import to_luma

__all__ = ["laplacian_energy", "sharpness_kept", "torn_share", "flicker"]

#: The block side of the torn measure, in pixels.
TORN_BLOCK = 16
#: A torn block's error is more than this many times the uncorrected frame's ...
TORN_RATIO = 2.0
#: ... and above this mean squared error (8-bit levels squared).
TORN_MIN_MSE = 100.0


def _luma8(img: np.ndarray) -> np.ndarray:
    """Luma on the 0..255 scale, float64."""
    img = np.asarray(img)
    y = to_luma(img) if img.ndim == 3 else img
    return np.asarray(y, np.float64) * (255.0 / data_range(img.dtype))


def _interior(a: np.ndarray, margin: float = 1 / 16) -> np.ndarray:
    h, w = a.shape[:2]
    mh, mw = int(round(h * margin)), int(round(w * margin))
    return a[mh:h - mh, mw:w - mw]


def laplacian_energy(img: np.ndarray) -> float:
    """Mean squared 3x3 Laplacian of the luma (0..255 scale) over the frame without a 1/16 margin."""
    lap = cv2.Laplacian(_luma8(img), cv2.CV_64F, ksize=1)
    return float(np.mean(_interior(lap) ** 2))


def sharpness_kept(img: np.ndarray, reference: np.ndarray) -> float:
    """:func:`laplacian_energy` of ``img`` as a share of ``reference``'s (1: as sharp; below 1: softer).

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> a = rng.integers(0, 256, (64, 64), dtype=np.uint8)
    >>> sharpness_kept(a, a)
    1.0
    """
    ref = laplacian_energy(reference)
    if ref <= 0:
        raise InputError("the reference has no detail to measure sharpness against (a flat image)")
    return laplacian_energy(img) / ref


def _block_means(d: np.ndarray) -> np.ndarray:
    """The means of the interior's whole 16 x 16 blocks of a 2-D array."""
    d = _interior(d)
    h, w = (d.shape[0] // TORN_BLOCK) * TORN_BLOCK, (d.shape[1] // TORN_BLOCK) * TORN_BLOCK
    d = d[:h, :w].reshape(h // TORN_BLOCK, TORN_BLOCK, w // TORN_BLOCK, TORN_BLOCK)
    return d.mean(axis=(1, 3))


def _block_mse(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _block_means((_luma8(a) - _luma8(b)) ** 2)


def torn_share(corrected: np.ndarray, truth: np.ndarray, uncorrected: np.ndarray, *,
               mask: np.ndarray | None = None) -> float:
    """The share of interior 16x16 blocks the correction made worse than leaving them: error against ``truth``
    above :data:`TORN_RATIO` times the ``uncorrected`` frame's and above :data:`TORN_MIN_MSE`.  With ``mask``
    (H, W) bool, only the blocks whose pixels it all marks count (a truth's pixels the frame saw)."""
    if not (np.shape(corrected) == np.shape(truth) == np.shape(uncorrected)):
        raise InputError("torn_share compares three images of one shape: corrected, truth, uncorrected")
    out, raw = _block_mse(corrected, truth), _block_mse(uncorrected, truth)
    torn = (out > TORN_RATIO * raw) & (out > TORN_MIN_MSE)
    if mask is None:
        return float(np.mean(torn))
    if np.shape(mask) != np.shape(truth)[:2]:
        raise InputError("torn_share's mask must have the images' (H, W)")
    kept = _block_means(np.asarray(mask, np.float64)) == 1.0  # every pixel marked
    return float(np.mean(torn[kept])) if kept.any() else 0.0


def flicker(values) -> float:
    """max / min of a per-frame measure over a clip (1: steady), e.g. of :func:`sharpness_kept`."""
    v = np.asarray(list(values), np.float64)
    if not len(v) or np.min(v) <= 0:
        raise InputError("flicker needs positive values, one per frame")
    return float(np.max(v) / np.min(v))
