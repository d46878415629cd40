"""A frame's luma and its Gaussian-pyramid halvings, each computed once.

Video needs several reduced copies of every frame (the cut detector's and the coarse stage's
small copy, the bands' working copy, the motion windows' working copy), and every frame takes part
in two pairs: a :class:`Pyramid` built once per frame serves them all.
"""

from __future__ import annotations

import cv2
import numpy as np

from .luma import luma_u8

__all__ = ["Pyramid"]


class Pyramid:
    """The 8-bit luma of ``image`` (:func:`rsfix.image.luma.luma_u8`) and its halvings (``cv2.pyrDown``), made
    on demand and kept."""

    def __init__(self, image: np.ndarray | None, *, _levels: list | None = None, _start: int = 0) -> None:
        self._levels = _levels if _levels is not None else [luma_u8(image)]
        self._start = _start

    @property
    def base(self) -> np.ndarray:
        """The luma at this pyramid's own resolution (uint8)."""
        return self._levels[self._start]

    @property
    def shape(self) -> tuple[int, int]:
        return self.base.shape

    def level(self, k: int) -> np.ndarray:
        """The base halved ``k`` times."""
        while len(self._levels) <= self._start + k:
            self._levels.append(cv2.pyrDown(self._levels[-1]))
        return self._levels[self._start + k]

    def halvings(self, width: int, *, min_height: int = 0) -> int:
        """How many halvings bring the base to at most ``width`` wide (stopping below ``min_height`` rows)."""
        k = 0
        while self.level(k).shape[1] > width and self.level(k).shape[0] >= max(min_height, 1) \
                and min(self.level(k).shape) > 1:
            k += 1
        return k

    def reduced(self, width: int, *, min_height: int = 0) -> "Pyramid":
        """The pyramid from the first level at most ``width`` wide, or the last one at least ``min_height`` rows
        high if that comes first (sharing the levels)."""
        k = self.halvings(width)
        while k and self.level(k).shape[0] < min_height:
            k -= 1
        return Pyramid(None, _levels=self._levels, _start=self._start + k)
