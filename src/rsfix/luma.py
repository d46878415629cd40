"""RGB to luma, the paper's RGB-to-YUV step (ITU-R BT.601 weights)."""

from __future__ import annotations

import cv2
import numpy as np

from .errors import InputError

__all__ = ["BT601", "to_luma"]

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
