"""The whole frame's translation, where the template windows cannot tell.

Blurred or bright, smooth content can leave fewer than :data:`~rsfix.options.MIN_GROUP` of the 16 windows
textured enough to track, while the frame as a whole matches well: the coarse stage's phase correlation finds
the translation (response 0.2-0.7), only not to the sub-pixel (median error 0.42 px, p95 1.1 px on 200 fresh
harness pairs).  There the middle half of the frame is aligned by ECC (:func:`cv2.findTransformECC`, a
translation) from the coarse guess: on the same pairs median 0.26 px, p95 0.53 px; on the 6 the windows refused
all within 0.63 px.  It is used only where the windows cannot vote, never where they disagree (a moving
object, depth): there the refusal stands.
"""

from __future__ import annotations

import cv2
import numpy as np

from .coarse import CoarseMotion

__all__ = ["MIN_CORRELATION", "whole_frame_translation"]

#: The aligned middle must correlate this well (ECC's coefficient; measured: 0.96-1.0 on the fresh pairs above,
#: where it was right to 1 px on all but 3 of 200).
MIN_CORRELATION = 0.9


def whole_frame_translation(prev: np.ndarray, curr: np.ndarray, coarse: CoarseMotion) -> np.ndarray | None:
    """The translation ``(dx, dy)`` (px) that aligns the middle half of ``prev`` with ``curr`` (uint8 luma of
    the same size), started from ``coarse``; None where the frames do not match by a translation, ECC does not
    converge or the aligned middle correlates less than :data:`MIN_CORRELATION`."""
    if not coarse.matched:
        return None
    h, w = prev.shape[:2]
    x0, y0 = w // 4, h // 4
    template = np.ascontiguousarray(prev[y0:h - y0, x0:w - x0], dtype=np.float32)
    dx, dy = coarse.displacement_px
    warp = np.float32([[1, 0, dx + x0], [0, 1, dy + y0]])
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
    try:
        cc, warp = cv2.findTransformECC(template, curr.astype(np.float32), warp, cv2.MOTION_TRANSLATION,
                                        criteria, None, 5)
    except cv2.error:  # did not converge (flat, or moved out of the frame)
        return None
    if not np.isfinite(cc) or cc < MIN_CORRELATION:
        return None
    return np.array([float(warp[0, 2]) - x0, float(warp[1, 2]) - y0])
