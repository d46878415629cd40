"""Value scales of image dtypes (``docs/conventions.md``): peak values and 8-bit RGB for pictures."""

from __future__ import annotations

import numpy as np

__all__ = ["rescaled", "data_range", "to_rgb8"]


def data_range(dtype: np.dtype) -> float:
    """Peak value: 255 for uint8, 65535 for uint16, 1.0 for floats."""
    dtype = np.dtype(dtype)
    return float(np.iinfo(dtype).max) if np.issubdtype(dtype, np.integer) else 1.0


def rescaled(image: np.ndarray, dtype) -> np.ndarray:
    """``image`` in the integer ``dtype`` (uint8 or uint16), its values scaled from their own dtype's range to
    that one's, rounded and clipped (NaN as 0); unchanged if already of ``dtype``."""
    img, dtype = np.asarray(image), np.dtype(dtype)
    if img.dtype == dtype:
        return img
    top = data_range(dtype)
    out = np.nan_to_num(img.astype(np.float64)) * (top / data_range(img.dtype)) + 0.5
    return np.clip(out, 0, top).astype(dtype)


def to_rgb8(image: np.ndarray) -> np.ndarray:
    """Any gray/RGB/RGBA image as RGB uint8 (alpha dropped, values scaled by their dtype's range)."""
    img = rescaled(image, np.uint8)
    if img.ndim == 2:
        img = np.dstack([img] * 3)
    elif img.shape[2] == 1:
        img = np.dstack([img[:, :, 0]] * 3)
    elif img.shape[2] == 4:
        img = img[:, :, :3]
    return np.ascontiguousarray(img)
