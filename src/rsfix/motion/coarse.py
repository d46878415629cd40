"""The coarse stage: the dominant translation on a small copy of the frames, to start the windows from.

Phase correlation (``cv2.phaseCorrelate``, Hanning-windowed) of the two lumas halved (a Gaussian
pyramid, the fastest way to reduce a frame) until at most :data:`COARSE_WIDTH_PX` wide reaches
displacements up to half the frame, costs about a millisecond, and is accurate to a few tenths
of a small pixel: the 16 windows then refine it to sub-pixel (:mod:`rsfix.motion.detector`).
Its ``response`` (the normalised peak, 0..1) is low when the frames do not match by a translation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ..image.pyramid import Pyramid

__all__ = ["COARSE_WIDTH_PX", "MIN_RESPONSE", "CoarseMotion", "small_luma", "coarse_displacement"]

#: Largest width of the small copy the coarse stage works on.
COARSE_WIDTH_PX = 200
#: Below this response the frames do not match by a translation (measured: unrelated photos and noise
#: -0.1..0.09, the shared real pairs 0.31..0.96): the guess is not used.
MIN_RESPONSE = 0.15


@dataclass(frozen=True)
class CoarseMotion:
    """The coarse stage's result: displacement ``(dx, dy)`` in full-resolution pixels and the peak's response."""

    displacement_px: tuple[float, float]
    response: float

    @property
    def matched(self) -> bool:
        """Whether the frames match by a translation (:data:`MIN_RESPONSE`)."""
        return self.response >= MIN_RESPONSE


def small_luma(image, width: int = COARSE_WIDTH_PX) -> tuple[np.ndarray, float]:
    """The luma halved (Gaussian pyramid) until at most ``width`` wide (float32), and the scale; ``image``
    may be a :class:`~rsfix.image.pyramid.Pyramid` (its levels are reused)."""
    pyr = image if isinstance(image, Pyramid) else Pyramid(image)
    y = pyr.level(pyr.halvings(width, min_height=16))
    return y.astype(np.float32), y.shape[1] / pyr.shape[1]


@lru_cache(maxsize=8)
def _hanning(width: int, height: int) -> np.ndarray:
    """The Hanning window of a small copy (cached: video asks for the same size every frame)."""
    return cv2.createHanningWindow((width, height), cv2.CV_32F)


def coarse_displacement(prev: np.ndarray, curr: np.ndarray, *, width: int = COARSE_WIDTH_PX) -> CoarseMotion:
    """The dominant translation from ``prev`` to ``curr`` (content at p in prev is at p + d in curr)."""
    a, scale = small_luma(prev, width)
    b, _ = small_luma(curr, width)
    window = _hanning(a.shape[1], a.shape[0])
    (dx, dy), response = cv2.phaseCorrelate(a, b, window)
    if not np.isfinite([dx, dy, response]).all():
        return CoarseMotion((0.0, 0.0), 0.0)
    return CoarseMotion((float(dx) / scale, float(dy) / scale), float(response))
