"""Displacements of bands of rows between two frames: each is the path's increment over one frame
period starting at that band's read instant (``docs/conventions.md``)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..image.luma import luma_u8
from ..motion.coarse import coarse_displacement

__all__ = ["BandMotion", "measure_bands", "reduce_for_bands", "BANDS"]

#: Bands of rows per frame.
BANDS = 8
#: Frames wider than this are measured on a reduced copy.
WORK_WIDTH_PX = 640


@dataclass(frozen=True)
class BandMotion:
    """Per band of one pair: centre row (in the first frame), displacement (dx, dy) in px, and validity."""

    rows: np.ndarray
    displacements: np.ndarray
    valid: np.ndarray


def reduce_for_bands(image: np.ndarray) -> tuple[np.ndarray, float]:
    """The luma halved until at most :data:`WORK_WIDTH_PX` wide, and the factor it was reduced by."""
    y, scale = luma_u8(image), 1.0
    while y.shape[1] > WORK_WIDTH_PX:
        y, scale = cv2.pyrDown(y), scale * 2.0
    return y, scale


def measure_bands(prev: np.ndarray, curr: np.ndarray, bands: int = BANDS, points: int = 12, *,
                  reduced=None) -> BandMotion | None:
    """Each band's median LK displacement over ``points`` points across its centre row (None: no match).

    Rows and displacements are in the frames' pixels; frames wider than :data:`WORK_WIDTH_PX` are
    measured on a half-size copy (or smaller) for speed.  ``reduced``: both frames'
    :func:`reduce_for_bands`, if the caller has them (video reduces each frame once for two pairs).
    """
    (a, scale), (b, _) = reduced if reduced is not None else (reduce_for_bands(prev), reduce_for_bands(curr))
    h, w = a.shape
    coarse = coarse_displacement(a, b)
    if not coarse.matched:
        return None
    win = max(15, (min(h, w) // 24) | 1)
    margin = win + abs(coarse.displacement_px[0]) + 2
    xs = np.linspace(margin, w - 1 - margin, points) if w > 2 * margin + points else np.linspace(win, w - win, points)
    rows = (np.arange(bands) + 0.5) * h / bands
    p0 = np.array([[x, r] for r in rows for x in xs], np.float32).reshape(-1, 1, 2)
    guess = p0 + np.float32(coarse.displacement_px)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 0.01)
    p1, st, err = cv2.calcOpticalFlowPyrLK(a, b, p0, guess.copy(), winSize=(win, win), maxLevel=3, criteria=crit,
                                           flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    d = (p1 - p0).reshape(bands, points, 2).astype(np.float64)
    ok = (st.reshape(bands, points) == 1) & np.isfinite(d).all(axis=2)
    ok &= (p1.reshape(bands, points, 2)[..., 1] >= 0) & (p1.reshape(bands, points, 2)[..., 1] <= h - 1)
    disp = np.full((bands, 2), np.nan)
    valid = np.zeros(bands, bool)
    for k in range(bands):
        dk = d[k][ok[k]]
        if len(dk) >= max(3, points // 3):
            med = np.median(dk, axis=0)
            close = np.hypot(*(dk - med).T) < 1.0 + 0.05 * np.hypot(*med)
            if close.sum() >= max(3, points // 3):
                disp[k], valid[k] = np.median(dk[close], axis=0), True
    # a pyramid level's pixel (x, y) covers the frame's (2x + 0.5, 2y + 0.5)
    return BandMotion((rows + 0.5) * scale - 0.5, disp * scale, valid)
