"""RGB to luma, the paper's RGB-to-YUV step (ITU-R BT.601 weights)."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError

__all__ = ["BT601", "to_luma", "luma_255", "luma_u8"]

#: BT.601 luma weights for R, G, B.
BT601 = (0.299, 0.587, 0.114)


def to_luma(image: np.ndarray) -> np.ndarray:
    """Luma Y = 0.299 R + 0.587 G + 0.114 B as float32, in the input's value scale.

    Parameters
    ----------
    image : ndarray of shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4)
        Gray, RGB or RGBA (alpha ignored), uint8, uint16 or float.  Channel
        order is RGB (see ``docs/conventions.md``).

    Returns
    -------
    ndarray of shape (H, W), float32
        Luma, with values on the scale of the input (0..255 for uint8,
        0..65535 for uint16, unchanged for float).

    Examples
    --------
    >>> import numpy as np
    >>> float(to_luma(np.array([[[255, 0, 0]]], dtype=np.uint8))[0, 0])  # doctest: +ELLIPSIS
    76.24...
    """
    image = np.asarray(image)
    if image.dtype == bool or not (np.issubdtype(image.dtype, np.integer)
                                   or np.issubdtype(image.dtype, np.floating)):
        raise InputError(f"image dtype {image.dtype} is not supported: use uint8, uint16 or float")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 2:
        return image.astype(np.float32, copy=False)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(
            f"image of shape {image.shape} is not gray, RGB or RGBA: expected (H, W), (H, W, 3) or (H, W, 4)"
        )
    rgb = np.ascontiguousarray(image[:, :, :3], dtype=np.float32)
    # OpenCV's RGB2GRAY uses exactly the BT.601 weights above (float path, no rounding).
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def luma_255(image: np.ndarray) -> np.ndarray:
    """Luma on a 0..255 scale: uint8 as is, other integers by their full range, floats as 0..1."""
    image = np.asarray(image)
    y = to_luma(image)
    full = float(np.iinfo(image.dtype).max) if np.issubdtype(image.dtype, np.integer) else 1.0
    if full != 255.0:
        y = y * np.float32(255.0 / full)
    return y


def luma_u8(image: np.ndarray) -> np.ndarray:
    """Luma as uint8 on the 0..255 scale (OpenCV's fixed-point BT.601 for uint8 RGB)."""
    image = np.asarray(image)
    if image.dtype == np.uint8:
        if image.ndim == 3 and image.shape[2] in (3, 4):
            return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY if image.shape[2] == 3 else cv2.COLOR_RGBA2GRAY)
        if image.ndim == 2:
            return image
    return np.clip(luma_255(image) + 0.5, 0, 255).astype(np.uint8)
