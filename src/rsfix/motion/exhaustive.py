"""Exhaustive SSD search: the paper's accuracy baseline (Section V).

A centred template (120 x 90 at 320 x 240, scaled with the image) of the
previous frame is compared, by the sum of squared differences, with every
position of the current frame where it fits; the best integer position gives
the displacement.  ``engine="opencv"`` computes the same SSD table with
``cv2.matchTemplate`` (``TM_SQDIFF``, exact up to float rounding);
``engine="direct"`` evaluates it term by term as the paper did (slow; kept for
the benchmark and to check the fast engine).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from .windows import PAPER_SIZE

__all__ = ["PAPER_EXHAUSTIVE_TEMPLATE", "exhaustive_template_rect", "exhaustive_search", "ssd_table"]

#: Template size of the paper's exhaustive search at 320 x 240.
PAPER_EXHAUSTIVE_TEMPLATE = (120, 90)


def exhaustive_template_rect(width: int, height: int,
                             template: tuple[int, int] | None = None) -> tuple[int, int, int, int]:
    """``(x, y, w, h)`` of the centred template (scaled from 120 x 90 at 320 x 240)."""
    if template is None:
        s = min(width / PAPER_SIZE[0], height / PAPER_SIZE[1])
        template = (int(round(PAPER_EXHAUSTIVE_TEMPLATE[0] * s)), int(round(PAPER_EXHAUSTIVE_TEMPLATE[1] * s)))
    w, h = template
    if w < 1 or h < 1 or w > width or h > height:
        raise InputError(f"exhaustive template {w}x{h} does not fit in the {width}x{height} image")
    return ((width - w) // 2, (height - h) // 2, w, h)


def ssd_table(curr: np.ndarray, tmpl: np.ndarray) -> np.ndarray:
    """SSD of ``tmpl`` at every position of ``curr``, term by term (the direct engine)."""
    h, w = tmpl.shape
    H, W = curr.shape
    tmpl = tmpl.astype(np.float64)
    curr = curr.astype(np.float64)
    out = np.empty((H - h + 1, W - w + 1))
    windows = np.lib.stride_tricks.sliding_window_view(curr, (h, w))
    for y in range(H - h + 1):
        diff = windows[y] - tmpl  # (W - w + 1, h, w)
        out[y] = np.einsum("kij,kij->k", diff, diff)
    return out


def exhaustive_search(prev: np.ndarray, curr: np.ndarray, *, template: tuple[int, int] | None = None,
                      engine: str = "opencv") -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Integer displacement of the centred template by full SSD search.

    Parameters
    ----------
    prev, curr : ndarray of shape (H, W), float32
        Luma of the two frames.
    template : (w, h), optional
        Template size; default scaled from 120 x 90 at 320 x 240.
    engine : {"opencv", "direct"}

    Returns
    -------
    displacement : ndarray of shape (2,)
        ``(dx, dy)``, integers.
    rect : (x, y, w, h)
        The template rectangle in ``prev``.
    """
    H, W = prev.shape
    x, y, w, h = exhaustive_template_rect(W, H, template)
    tmpl = np.ascontiguousarray(prev[y:y + h, x:x + w], dtype=np.float32)
    if engine == "opencv":
        table = cv2.matchTemplate(np.ascontiguousarray(curr, dtype=np.float32), tmpl, cv2.TM_SQDIFF)
    elif engine == "direct":
        table = ssd_table(curr, tmpl)
    else:
        raise InputError(f"unknown exhaustive engine {engine!r}: use 'opencv' or 'direct'")
    iy, ix = np.unravel_index(int(np.argmin(table)), table.shape)
    return np.array([ix - x, iy - y], dtype=np.float64), (x, y, w, h)
